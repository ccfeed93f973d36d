// Characters: ARKit names, expression deltas, frames of files, welding, and one poser path for
// built-in identities and characters.
#include <gtest/gtest.h>

#include <numeric>
#include <random>

#include "default_data.h"
#include "helpers.h"
#include "mien/character/arkit.h"
#include "mien/character/character.h"
#include "mien/character/source.h"
#include "mien/core/errors.h"
#include "mien/database/database.h"
#include "mien/poser/poser.h"

namespace mien {
namespace {

TEST(ArkitNamesTest, RecognisesTheSpellingsToolsUse) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"jawOpen", "jawOpen"},                      // ARKit, Faceit, Ready Player Me
      {"JawOpen", "jawOpen"},                      // PascalCase (VRoid perfect sync)
      {"blendShape1.eyeBlinkLeft", "eyeBlinkLeft"},  // Maya blendShape node prefix
      {"A14_Eye_Blink_Left", "eyeBlinkLeft"},      // Character Creator
      {"A38_Mouth_Smile_Right", "mouthSmileRight"},
      {"eyeBlink_L", "eyeBlinkLeft"},              // _L/_R
      {"EyeBlink.R", "eyeBlinkRight"},             // Blender .L/.R
      {"mouth_smile_left", "mouthSmileLeft"},
      {"BS_browInnerUp", "browInnerUp"},
      {"Face.M_F00_000_00_Fcl_EYE_Close", ""},     // VRoid's own (non-ARKit) shapes: not ARKit
      {"Basis", ""},
      {"mouthLeft", "mouthLeft"},                  // "Left" is part of the name here
      {"jawLeft", "jawLeft"},
      {"tongueOut", "tongueOut"},
      {"MTH_Smile", ""},
  };
  for (const auto& [in, out] : cases) EXPECT_EQ(arkit_camel_name(in), out) << in;
}

std::vector<std::string> kit_names_for_test() {
  // The kit's 53: ARKit's 52 without tongueOut, browInnerUp and cheekPuff split into _L/_R.
  std::vector<std::string> out;
  for (std::string n : arkit_names()) {
    n[0] = static_cast<char>(std::tolower(n[0]));
    if (n == "tongueOut") continue;
    if (n == "browInnerUp" || n == "cheekPuff") {
      out.push_back(n + "_L"), out.push_back(n + "_R");
      continue;
    }
    for (const char* side : {"Left", "Right"})
      if (n.ends_with(side) && n != "mouthLeft" && n != "mouthRight" && n != "jawLeft" && n != "jawRight") {
        n = n.substr(0, n.size() - strlen(side)) + (side[0] == 'L' ? "_L" : "_R");
        break;
      }
    out.push_back(n);
  }
  return out;
}

TEST(ArkitNamesTest, MatchesAWholeArkitRigOntoTheKit) {
  const auto kit = kit_names_for_test();
  ASSERT_EQ(kit.size(), 53u);
  std::vector<std::string> morphs = {"Basis"};
  for (const auto& n : arkit_names()) morphs.push_back("A00_" + n);  // a prefix on every name
  const BlendshapeMatch m = match_blendshapes(morphs, kit);
  EXPECT_TRUE(m.is_arkit_rig());
  EXPECT_EQ(m.covered, 53);
  // browInnerUp drives both kit halves at half each; eyeBlinkLeft drives eyeBlink_L whole.
  const int l = static_cast<int>(std::find(kit.begin(), kit.end(), "browInnerUp_L") - kit.begin());
  const int r = static_cast<int>(std::find(kit.begin(), kit.end(), "browInnerUp_R") - kit.begin());
  const int b = static_cast<int>(std::find(kit.begin(), kit.end(), "eyeBlink_L") - kit.begin());
  EXPECT_EQ(m.morph[l], m.morph[r]);
  EXPECT_EQ(m.share[l], 0.5);
  EXPECT_EQ(morphs[m.morph[b]], "A00_EyeBlinkLeft");
  EXPECT_EQ(m.share[b], 1.0);
  EXPECT_NE(std::find(m.ignored.begin(), m.ignored.end(), "Basis"), m.ignored.end());
  // A few unrelated shape keys are not an ARKit rig.
  EXPECT_FALSE(match_blendshapes({"Basis", "smile", "jawOpen", "eyeBlinkLeft"}, kit).is_arkit_rig());
}

TEST(ExpressionDeltasTest, AddMatchesDenseSumAndRemapsVertices) {
  const int V = 30, E = 4;
  std::vector<Eigen::MatrixXd> D;
  for (int e = 0; e < E; ++e) {
    Eigen::MatrixXd d = test::gaussian(V, 3, 10 + e);
    d.topRows(10).setZero();  // vertices 0..9 never move
    D.push_back(d);
  }
  const ExpressionDeltas x({"a", "b", "c", "d"}, D);
  EXPECT_EQ(x.active().size(), 20u);
  EXPECT_EQ(x.active().front(), 10);
  const Eigen::MatrixXd rest = test::gaussian(V, 3, 1);
  Eigen::VectorXd w(E);
  w << 0.5, 0, -0.25, 1;
  Eigen::MatrixXd brute = rest;
  for (int e = 0; e < E; ++e) brute += w(e) * D[e];
  Eigen::MatrixXd got = rest;
  x.add_to(got, w);
  EXPECT_LT((got - brute).cwiseAbs().maxCoeff(), x.sum_error_bound(w) + 1e-5);
  EXPECT_LT((x.delta(2) - D[2]).cwiseAbs().maxCoeff(), 1e-6);
  // Remapped: vertex i of the new set is vertex map[i] of the old one.
  std::vector<int> map = {29, 0, 15, 15, 3};
  const ExpressionDeltas y = x.remapped(map);
  ASSERT_EQ(y.num_vertices(), 5);
  for (size_t i = 0; i < map.size(); ++i)
    EXPECT_LT((y.delta(3).row(i) - D[3].row(map[i])).cwiseAbs().maxCoeff(), 1e-6);
  Eigen::MatrixXd bad = Eigen::MatrixXd::Zero(V, 3);
  EXPECT_THROW(x.add_to(bad, Eigen::VectorXd::Zero(3)), InvalidInput);
}

// A head-like point cloud: an ellipsoid 16 wide, 23 tall, 20 deep (cm) with a nose at +z.
Eigen::MatrixXd head_points() {
  Eigen::MatrixXd S = test::sphere_points(24, 32, 1.0);
  Eigen::MatrixXd V(S.rows() + 1, 3);
  for (Eigen::Index i = 0; i < S.rows(); ++i) V.row(i) << 8 * S(i, 0), 11.5 * S(i, 1), 10 * S(i, 2);
  V.row(S.rows()) << 0, 0, 13;  // the nose tip
  return V;
}

TEST(SourceFrameTest, DetectsUnitsUpAndFacingAndMapsBack) {
  const Eigen::MatrixXd H = head_points();
  // Metres, Z up, facing −y (Blender's front): kit (x, y, z) = file (x, z, −y).
  Eigen::MatrixXd F(H.rows(), 3);
  F.col(0) = 0.01 * H.col(0);
  F.col(1) = -0.01 * H.col(2);
  F.col(2) = 0.01 * H.col(1);
  F.col(2).array() += 1.6;  // standing height
  FrameOptions o;
  o.up = "z";
  const SourceFrame f = detect_frame(F, o);
  EXPECT_EQ(f.units, "m");
  EXPECT_EQ(f.facing, "+z");
  EXPECT_FALSE(f.full_body);
  const Eigen::MatrixXd K = f.to_kit(F);
  // Up to translation, the kit frame is the original cm head.
  const Eigen::RowVector3d off = K.row(0) - H.row(0);
  EXPECT_LT(((K.rowwise() - off) - H).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((f.to_source(K) - F).cwiseAbs().maxCoeff(), 1e-12);
  // Millimetres, Y up, facing +x.
  Eigen::MatrixXd G(H.rows(), 3);
  G.col(0) = 10 * H.col(2);
  G.col(1) = 10 * H.col(1);
  G.col(2) = -10 * H.col(0);
  const SourceFrame g = detect_frame(G, {"auto", "auto", "auto"});
  EXPECT_EQ(g.units, "mm");
  EXPECT_EQ(g.up, "y");
  EXPECT_EQ(g.facing, "+x");
  const Eigen::MatrixXd KG = g.to_kit(G);
  const Eigen::RowVector3d off2 = KG.row(0) - H.row(0);
  EXPECT_LT(((KG.rowwise() - off2) - H).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_THROW(detect_frame(G, {"furlongs", "auto", "auto"}), InvalidInput);
  // The file's units, when they make a head (the cm head H, a file saying metres: 100 cm/unit, as
  // Blender exports an OBJ in cm it imported as metres) tens of metres tall: overruled, said so.
  const SourceFrame h = detect_frame(H, {"auto", "auto", "auto"}, "y", 100);
  EXPECT_EQ(h.units, "cm");
  EXPECT_EQ(h.scale, 1);
  EXPECT_NE(h.reason.find("the file's 100"), std::string::npos) << h.reason;
  // Plausible ones are kept: the head in metres, the file saying metres.
  const SourceFrame hm = detect_frame(0.01 * H, {"auto", "auto", "auto"}, "y", 100);
  EXPECT_EQ(hm.units, "file");
  EXPECT_EQ(hm.scale, 100);
  // Blender's FBX of that head: vertices written in cm (1 cm/unit) of the metres it read, so
  // 100× the head; and the head modelled in mm, 1000×. No named unit makes either a head
  // (mm leaves them 10× and 100× too big); a power of ten of the file's unit does.
  for (const double times : {100.0, 1000.0}) {
    const SourceFrame fb = detect_frame(times * H, {"auto", "auto", "auto"}, "y", 1);
    EXPECT_EQ(fb.units, "file");
    EXPECT_NEAR(fb.scale, 1 / times, 1e-12 / times);
    const Eigen::MatrixXd KB = fb.to_kit(times * H);
    const Eigen::RowVector3d off3 = KB.row(0) - H.row(0);
    EXPECT_LT(((KB.rowwise() - off3) - H).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_NE(fb.reason.find("a power of ten of the file's"), std::string::npos) << fb.reason;
  }
  // The reason line is made of parts a caller changes without editing the text (rig_mesh's
  // search for the face): each says how it was decided.
  EXPECT_EQ(f.up_how, "given");
  EXPECT_EQ(f.facing_how, "default");
  EXPECT_EQ(g.up_how, "default");
  EXPECT_EQ(g.facing_how, "the nose's side");
  EXPECT_EQ(g.reason, frame_reason(g));
  EXPECT_NE(g.reason.find("up y (default), units mm (height"), std::string::npos) << g.reason;
  EXPECT_NE(g.reason.find(", facing +x (the nose's side)"), std::string::npos) << g.reason;
  SourceFrame searched = g;
  searched.facing_how = "where a face was found";
  searched.note = "no face with up y, facing -z";
  const std::string line = frame_reason(searched);
  EXPECT_NE(line.find(", facing +x (where a face was found); no face with up y, facing -z"), std::string::npos) << line;
  EXPECT_EQ(line.find("nose"), std::string::npos) << line;
}

TEST(SourceFrameTest, FindsTheHeadOfAFullBodyInDecimetres) {
  // A standing body 170 cm tall in dm: a thin column (the body) with the head on top.
  Eigen::MatrixXd H = head_points();
  std::vector<Eigen::RowVector3d> pts;
  for (Eigen::Index i = 0; i < H.rows(); ++i) pts.push_back(H.row(i) + Eigen::RowVector3d(0, 158.5, 0));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 2000; ++i) pts.push_back({18 * u(rng), 73 + 73 * u(rng), 10 * u(rng)});
  Eigen::MatrixXd B(pts.size(), 3);
  for (size_t i = 0; i < pts.size(); ++i) B.row(i) = 0.1 * pts[i];
  const SourceFrame f = detect_frame(B, {"auto", "auto", "auto"});
  EXPECT_TRUE(f.full_body);
  EXPECT_EQ(f.units, "dm");
  EXPECT_EQ(f.facing, "+z");
  // The info line (mien rig, mien apply, the studio) says so once: it said it twice.
  const std::string body = "a full body (head cut from its top)";
  const size_t at = f.reason.find(body);
  EXPECT_NE(at, std::string::npos) << f.reason;
  EXPECT_EQ(f.reason.find(body, at + 1), std::string::npos) << f.reason;
  const std::vector<int> head = head_region(f.to_kit(B), true);
  // Every head point is in the region, and little of the body.
  int heads = 0;
  for (int i : head) heads += i < H.rows();
  EXPECT_EQ(heads, H.rows());
  EXPECT_LT(head.size(), H.rows() + 300u);
}

TEST(WeldTest, JoinsSeamDuplicatesAndKeepsTheFirst) {
  Eigen::MatrixXd V(5, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 0, 0, 1, 1e-9, 0, 2, 0, 0;
  const Weld w = weld_vertices(V, 1e-6);
  EXPECT_EQ(w.size(), 3);
  EXPECT_EQ(w.of, (std::vector<int>{0, 1, 0, 1, 2}));
  EXPECT_EQ(w.first, (std::vector<int>{0, 1, 4}));
}

// The database of the first take, built once for the poser tests (~1 min under ASan).
const Database& take0_database() {
  static const Database db = build_database(test::default_kit(), test::default_markers(), test::default_portrait(),
                                            test::default_frames().select_take(0, true));
  return db;
}

// One path: a built-in identity rebuilt as a "character" with its vertices shuffled poses exactly
// as the built-in face does, on both deformers (nothing in the poser depends on ICT's order).
TEST(PoserTest, ShuffledIdentityAsCharacterPosesLikeTheBuiltInFace) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = test::default_kit();
  const MotionFrames f = test::default_frames().select_take(0, true);
  const Database& db = take0_database();
  Poser poser(db, kit);
  const Eigen::VectorXd c = random_identity(kit.num_identities(), 7);
  poser.add_face("builtin", c);
  const FaceRig& base = *poser.faces()[0].rig;
  // perm[i] = old vertex at new position i.
  std::vector<int> perm(kit.num_vertices()), inv(kit.num_vertices());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), std::mt19937(11));
  for (size_t i = 0; i < perm.size(); ++i) inv[perm[i]] = static_cast<int>(i);
  auto rig = std::make_shared<FaceRig>();
  rig->name = "shuffled";
  rig->mesh = base.mesh;
  for (size_t i = 0; i < perm.size(); ++i) rig->mesh.V.row(i) = base.mesh.V.row(perm[i]);
  for (int& v : rig->mesh.corner_v) v = inv[v];
  rig->expressions = std::make_shared<ExpressionDeltas>(base.expressions->remapped(perm));
  for (const auto& p : base.markers) rig->markers.push_back(MeshPoint::at_vertex(inv[p.v[0]]));
  for (const auto& p : base.portrait) rig->portrait.push_back(MeshPoint::at_vertex(inv[p.v[0]]));
  for (int a : base.anchors) rig->anchors.push_back(inv[a]);
  poser.add_rig(rig);
  const Match m = match_portrait(db, f.portraits.row(700));
  for (DeformerKind k : {DeformerKind::Blendshapes, DeformerKind::Markers}) {
    poser.pose(m, k);
    const Eigen::MatrixXd& a = poser.faces()[0].posed;
    const Eigen::MatrixXd& b = poser.faces()[1].posed;
    double worst = 0;
    for (size_t i = 0; i < perm.size(); ++i) worst = std::max(worst, (b.row(i) - a.row(perm[i])).cwiseAbs().maxCoeff());
    EXPECT_LT(worst, 1e-4) << (k == DeformerKind::Markers ? "markers" : "blendshapes");
    EXPECT_GT((a - poser.faces()[0].rest).norm(), 0.1);  // it did move
  }
  // The portrait points on the character are the built-in face's.
  EXPECT_LT((rig->portrait_row(poser.faces()[1].posed) - base.portrait_row(poser.faces()[0].posed)).cwiseAbs().maxCoeff(), 1e-4);
  // A rig that does not fit the layouts is refused with its name.
  auto bad = std::make_shared<FaceRig>(*rig);
  bad->markers.pop_back();
  try {
    poser.add_rig(bad);
    ADD_FAILURE() << "accepted a rig with 89 markers";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("shuffled"), std::string::npos) << e.what();
  }
}

// pose() sums the kit's shapes once for all built-in faces: each face must come out exactly as
// posing it alone does, whatever its identity and wherever a face with other deltas sits.
TEST(PoserTest, FacesSharingTheKitsDeltasPoseExactlyAsEachAlone) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = test::default_kit();
  const MotionFrames f = test::default_frames().select_take(0, true);
  const Database& db = take0_database();
  Poser poser(db, kit);
  poser.add_face("a", random_identity(kit.num_identities(), 3));
  // A face with its own deltas between the built-in ones: the kit's shapes scaled by 2.
  auto rig = std::make_shared<FaceRig>(*poser.faces()[0].rig);
  rig->name = "own deltas";
  std::vector<Eigen::MatrixXd> doubled;
  for (int e = 0; e < rig->expressions->num_expressions(); ++e) doubled.push_back(2 * rig->expressions->delta(e));
  rig->expressions = std::make_shared<ExpressionDeltas>(rig->expressions->names(), doubled);
  poser.add_rig(rig);
  poser.add_face("b", random_identity(kit.num_identities(), 4));
  poser.add_face("c");
  for (int frame : {120, 700}) {
    const Match m = match_portrait(db, f.portraits.row(frame));
    poser.pose(m, DeformerKind::Blendshapes);
    for (int i = 0; i < 4; ++i)
      EXPECT_EQ(poser.faces()[i].posed, poser.posed(i, m, DeformerKind::Blendshapes)) << "face " << i << ", frame " << frame;
    const Eigen::MatrixXd d0 = poser.faces()[0].posed - poser.faces()[0].rest;
    const Eigen::MatrixXd d1 = poser.faces()[1].posed - poser.faces()[1].rest;
    EXPECT_LT((d1 - 2 * d0).cwiseAbs().maxCoeff(), 1e-4) << "the face with its own deltas used them";
    EXPECT_GT(d0.norm(), 0.1);
  }
}

}  // namespace
}  // namespace mien
