// Meshes that are not ours, rigged with no hint (dlib's landmarks on a frontal render, the kit
// fitted, its expressions carried over) and posed: the lids must close on the character's own
// eyes, the lips part on its own mouth, a smile widen and a frown lower the mouth corners.
// Measured at the portrait points the fit placed on the character (what the portrait and the
// solver see), on MediaPipe's canonical face (a 468-vertex mask) and MakeHuman's base body (a
// whole body in decimetres, quads).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>

#include "helpers.h"
#include "mien/character/rig.h"
#include "mien/database/database.h"
#include "mien/facekit/facekit.h"
#include "mien/fit/check.h"
#include "mien/fit/fit.h"
#include "mien/import/import.h"
#include "mien/import/rig_file.h"
#include "mien/io/obj.h"
#include "mien/io/layout.h"
#include "mien/io/livelink.h"
#include "mien/landmarks/mesh_landmarks.h"
#include "mien/mocap/frames.h"
#include "mien/poser/poser.h"

namespace mien {
namespace {

// Portrait layout pairs (layouts/portrait.csv): eye upper_k over lower_k, inner lip upper_k
// over lower_k, the outer lip corners.
constexpr std::array<std::array<int, 2>, 4> kRightLid{{{17, 25}, {18, 24}, {19, 23}, {20, 22}}};
constexpr std::array<std::array<int, 2>, 4> kLeftLid{{{27, 35}, {28, 34}, {29, 33}, {30, 32}}};
constexpr std::array<std::array<int, 2>, 5> kInnerLip{{{60, 70}, {61, 69}, {62, 68}, {63, 67}, {64, 66}}};
constexpr std::array<std::array<int, 2>, 5> kOuterLip{{{47, 58}, {48, 57}, {49, 56}, {50, 55}, {51, 54}}};
constexpr int kCornerRight = 45, kCornerLeft = 53;  // lip_outer corners

class CharacterFitData : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    if (!test::have_default_data()) return;
    kit_ = std::make_unique<FaceKit>(FaceKit::load(test::data_dir() + "/ICT-FaceKit/FaceXModel"));
  }
  static void TearDownTestSuite() { kit_.reset(); }

  /// mien rig's fit path with no hint: automatic landmarks (each mesh fitted once per run).
  static const Character& rig(const std::string& path) {
    static std::map<std::string, Character> done;
    const auto it = done.find(path);
    return it != done.end() ? it->second : done.emplace(path, fit_file(path)).first->second;
  }
  static Character fit_file(const std::string& path) {
    const SourceMesh src = read_mesh(path);
    const PreparedMesh prep = prepare_mesh(src, FrameOptions{});
    const LandmarkDetector dlib;
    const FitLandmarks L = detect_landmarks(prep.fit_V, prep.fit_F, mesh_landmark_callback(dlib));
    const FitResult fit =
        fit_character(*kit_, test::data_dir() + "/ICT-FaceKit/FaceXModel", read_layout(default_layout_dir() + "/markers.csv"),
                      read_layout(default_layout_dir() + "/portrait.csv"), prep.fit_V, prep.fit_F, &L);
    return character_from_fit(src, prep, fit);
  }

  static Eigen::MatrixXd pose(const Character& c, const std::vector<std::pair<const char*, double>>& w) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(kit_->num_expressions());
    for (const auto& [name, value] : w) {
      const int e = kit_->expression_index(name);
      EXPECT_GE(e, 0) << name;
      if (e >= 0) x(e) = value;
    }
    Eigen::MatrixXd V = c.rig.rest();
    c.rig.expressions->add_to(V, x);
    return V;
  }

  /// Mean vertical gap (cm) between the upper and lower portrait points of each pair on a rig:
  /// the opening as the portrait shows it (upper point above lower, frontal y).
  template <std::size_t N>
  static double gap_on(const FaceRig& r, const Eigen::MatrixXd& V, const std::array<std::array<int, 2>, N>& pairs) {
    double g = 0;
    for (const auto& p : pairs) g += r.portrait[p[0]].on(V).y() - r.portrait[p[1]].on(V).y();
    return g / N;
  }

  /// Mean vertical gap (cm) between the upper and lower points of each pair.
  template <std::size_t N>
  static double gap(const Character& c, const Eigen::MatrixXd& V, const std::array<std::array<int, 2>, N>& pairs) {
    return gap_on(c.rig, V, pairs);
  }

  /// Every check, each with its figures in the message.
  static void check_character(const std::string& path) {
    const Character& c = rig(path);
    ASSERT_EQ(c.rig.portrait.size(), 71u);
    const Eigen::MatrixXd rest = c.rig.rest();
    const Eigen::MatrixXd blink = pose(c, {{"eyeBlink_L", 1}, {"eyeBlink_R", 1}});
    const Eigen::MatrixXd jaw = pose(c, {{"jawOpen", 1}});
    const Eigen::MatrixXd smile = pose(c, {{"mouthSmile_L", 1}, {"mouthSmile_R", 1}});
    const Eigen::MatrixXd frown = pose(c, {{"mouthFrown_L", 1}, {"mouthFrown_R", 1}});

    std::printf("%s\n  lid gap open -> blink (cm): right %.3f -> %.3f, left %.3f -> %.3f\n", path.c_str(),
                gap(c, rest, kRightLid), gap(c, blink, kRightLid), gap(c, rest, kLeftLid), gap(c, blink, kLeftLid));
    for (const auto* lid : {&kRightLid, &kLeftLid}) {
      const double open = gap(c, rest, *lid), shut = gap(c, blink, *lid);
      EXPECT_GT(open, 0.2) << path << ": the eye is open at rest (lid gap " << open << " cm)";
      EXPECT_LT(std::abs(shut), 0.25 * open) << path << ": lids close on blink (gap " << open << " -> " << shut << " cm)";
    }
    const double lips = gap(c, rest, kInnerLip), parted = gap(c, jaw, kInnerLip);
    std::printf("  inner-lip gap neutral -> jaw open (cm): %.3f -> %.3f\n", lips, parted);
    EXPECT_GT(parted, lips + 1.0) << path << ": lips part on jaw open (inner gap " << lips << " -> " << parted << " cm)";
    const auto width = [&](const Eigen::MatrixXd& V) {
      return (c.rig.portrait[kCornerLeft].on(V) - c.rig.portrait[kCornerRight].on(V)).norm();
    };
    std::printf("  mouth width neutral -> smile (cm): %.3f -> %.3f\n", width(rest), width(smile));
    EXPECT_GT(width(smile), 1.1 * width(rest)) << path << ": a smile widens the mouth (" << width(rest) << " -> "
                                               << width(smile) << " cm)";
    const auto corners_y = [&](const Eigen::MatrixXd& V) {
      return 0.5 * (c.rig.portrait[kCornerLeft].on(V).y() + c.rig.portrait[kCornerRight].on(V).y());
    };
    std::printf("  mouth corners' height neutral -> frown (cm): %.3f -> %.3f\n", corners_y(rest), corners_y(frown));
    EXPECT_LT(corners_y(frown), corners_y(rest) - 0.1) << path << ": a frown lowers the corners (" << corners_y(rest)
                                                      << " -> " << corners_y(frown) << " cm)";
  }

  static std::unique_ptr<FaceKit> kit_;
};
std::unique_ptr<FaceKit> CharacterFitData::kit_;

TEST_F(CharacterFitData, MediaPipeFaceRiggedWithNoHintBlinksOpensAndSmiles) {
  MIEN_REQUIRE_DATA();
  check_character(test::data_dir() + "/mediapipe-face-geometry/canonical_face_model.obj");
}

TEST_F(CharacterFitData, MakeHumanBodyRiggedWithNoHintBlinksOpensAndSmiles) {
  MIEN_REQUIRE_DATA();
  check_character(test::data_dir() + "/makehuman/makehuman_base_body.obj.gz");
}

// The marker route on a coarse mesh: on MediaPipe's 468 vertices several of the 90 markers sit
// near one vertex, so the deformer takes them where they lie on the surface. Driven by the
// default face's markers at jawOpen (what the database blends for an open jaw), it must part the
// lips as the character's own jawOpen blendshape does, moving the face the same way.
TEST_F(CharacterFitData, MediaPipeFaceOnTheMarkerRouteOpensTheJawLikeItsBlendshapes) {
  MIEN_REQUIRE_DATA();
  const Character& c = rig(test::data_dir() + "/mediapipe-face-geometry/canonical_face_model.obj");
  const Layout markers = read_layout(default_layout_dir() + "/markers.csv");
  const Layout portrait = read_layout(default_layout_dir() + "/portrait.csv");
  const MotionFrames frames =
      frames_from_take(*kit_, markers, portrait, read_livelink(test::data_dir() + "/LiveLinkFace-takes/apfel.csv.gz"));
  const Database db = build_database(*kit_, markers, portrait, frames);
  Poser poser(db, *kit_);
  const int i = poser.add_rig(std::make_shared<FaceRig>(c.rig));
  ASSERT_TRUE(poser.faces()[i].deformer) << "no marker deformer built";

  const int jaw = kit_->expression_index("jawOpen");
  const Eigen::MatrixXd D = kit_expressions(*kit_)->delta(jaw);
  Match m;
  m.expression = Eigen::RowVectorXd::Zero(kit_->num_expressions());
  m.expression(jaw) = 1;
  m.markers = db.neutral_markers;
  for (size_t k = 0; k < markers.points.size(); ++k) m.markers.segment<3>(3 * k) += D.row(markers.points[k].vertex);
  const Eigen::MatrixXd rest = c.rig.rest();
  const Eigen::MatrixXd by_markers = poser.posed(i, m, DeformerKind::Markers);
  const Eigen::MatrixXd by_shapes = poser.posed(i, m, DeformerKind::Blendshapes);
  ASSERT_TRUE(by_markers.allFinite());

  // The mouth opens (outer lips) nearly as far as by the blendshape, as on the built-in face
  // (whose marker route is the reference: a Euclidean RBF spreads the lower lip's motion to the
  // upper lip nearby, so on every face it parts the inner lips much less than the blendshape).
  const int builtin = poser.add_face("default");
  const auto opening = [&](int face, DeformerKind k, const auto& pairs) {
    const FaceRig& r = *poser.faces()[face].rig;
    return gap_on(r, poser.posed(face, m, k), pairs) - gap_on(r, r.rest(), pairs);
  };
  const double outer = opening(i, DeformerKind::Markers, kOuterLip),
               outer_shapes = opening(i, DeformerKind::Blendshapes, kOuterLip),
               inner = opening(i, DeformerKind::Markers, kInnerLip),
               inner_shapes = opening(i, DeformerKind::Blendshapes, kInnerLip);
  const double ref = opening(builtin, DeformerKind::Markers, kOuterLip),
               ref_shapes = opening(builtin, DeformerKind::Blendshapes, kOuterLip),
               ref_inner = opening(builtin, DeformerKind::Markers, kInnerLip),
               ref_inner_shapes = opening(builtin, DeformerKind::Blendshapes, kInnerLip);
  std::printf("jaw open, lips opening by markers / blendshapes (cm): MediaPipe outer %.3f / %.3f, inner %.3f / %.3f; "
              "default face outer %.3f / %.3f, inner %.3f / %.3f\n",
              outer, outer_shapes, inner, inner_shapes, ref, ref_shapes, ref_inner, ref_inner_shapes);
  EXPECT_GT(outer, 1.0) << "the mouth opens on the marker route";
  EXPECT_GT(outer / outer_shapes, 0.8 * ref / ref_shapes) << "as far, against its blendshape, as the built-in face's";
  EXPECT_GT(inner, 0.2) << "the inner lips part";
  EXPECT_GT(inner / inner_shapes, 0.8 * ref_inner / ref_inner_shapes);
  // Direction: where the blendshape moves a vertex by more than 2 mm, the marker route moves it
  // the same way (cosine) and by a similar amount.
  double cos_sum = 0, len_marker = 0, len_shape = 0;
  int n = 0, opposed = 0;
  for (Eigen::Index v = 0; v < rest.rows(); ++v) {
    const Eigen::RowVector3d dm = by_markers.row(v) - rest.row(v), ds = by_shapes.row(v) - rest.row(v);
    if (ds.norm() < 0.2) continue;
    const double cosine = dm.dot(ds) / (dm.norm() * ds.norm() + 1e-12);
    cos_sum += cosine, len_marker += dm.norm(), len_shape += ds.norm(), ++n;
    opposed += cosine < 0;
  }
  ASSERT_GT(n, 20) << "jawOpen moves the mesh";
  std::printf("  %d vertices moved > 2 mm by the blendshape: mean cosine %.3f, length ratio %.2f, %d opposed\n", n,
              cos_sum / n, len_marker / len_shape, opposed);
  EXPECT_GT(cos_sum / n, 0.8);
  EXPECT_GT(len_marker / len_shape, 0.6);
  EXPECT_LT(len_marker / len_shape, 1.6);
  EXPECT_LT(opposed, n / 20);
}

// The test character (an ICT person remeshed, with the exact displacement of every expression)
// rigged with dlib's landmarks instead of hand-placed ones: the target, ≤ 0.10 overall.
TEST_F(CharacterFitData, TestCharacterWithAutomaticLandmarksWithinTarget) {
  MIEN_REQUIRE_DATA();
  const std::string prefix = test::data_dir() + "/test-characters/ict_person_remeshed";
  if (!std::filesystem::exists(prefix + ".obj.gz")) GTEST_SKIP() << "test character missing: run scripts/fetch-data";
  const TestCharacter ch = read_test_character(prefix);
  const LandmarkDetector dlib;
  const FitLandmarks L = detect_landmarks(ch.V, ch.F, mesh_landmark_callback(dlib));
  ASSERT_EQ(L.source, "automatic");
  const FitResult fit = fit_character(*kit_, test::data_dir() + "/ICT-FaceKit/FaceXModel",
                                      read_layout(default_layout_dir() + "/markers.csv"),
                                      read_layout(default_layout_dir() + "/portrait.csv"), ch.V, ch.F, &L);
  const TransferError e = transfer_error(fit, ch);
  std::printf("automatic landmarks: overall relative %.3f, %.3f mm\n", e.overall_relative, e.overall_mm);
  EXPECT_LE(e.overall_relative, 0.10);
}

// A head lying in its file (another tool's OBJ says nothing of its frame): the test character
// written face up (turned -90° about x: the face looks along +y, the crown along -z) and upside
// down (180° about x: the crown along -y, the face along -z) is found in one of the 24 axis-aligned
// orientations (the usual 8 found neither), its turn undone exactly by the rig's frame, and its
// transferred expressions as good as the same file upright (the measure of `mien fit-eval`:
// Σ‖error‖ / Σ‖truth‖ over the face region). A box, face in no orientation, is one line naming it.
TEST_F(CharacterFitData, TestCharacterLyingFaceUpOrUpsideDownIsFittedAsUpright) {
  MIEN_REQUIRE_DATA();
  const std::string prefix = test::data_dir() + "/test-characters/ict_person_remeshed";
  if (!std::filesystem::exists(prefix + ".obj.gz")) GTEST_SKIP() << "test character missing: run scripts/fetch-data";
  const TestCharacter ch = read_test_character(prefix);
  const Mesh obj = read_obj(prefix + ".obj.gz");
  const std::string dir = test::temp_dir("character_lying");
  const LandmarkDetector dlib;
  RigFileOptions opt;
  opt.try_orientations = true;  // as the studio, and mien rig given no --up / --facing
  const Layout markers = read_layout(default_layout_dir() + "/markers.csv");
  const Layout portrait = read_layout(default_layout_dir() + "/portrait.csv");
  const std::string kdir = test::data_dir() + "/ICT-FaceKit/FaceXModel";
  // The character's deltas (kit frame, the file's vertex order) against the truth.
  const auto relative_error = [&](const Character& c) {
    double se = 0, st = 0;
    const auto& names = c.rig.expressions->names();
    for (size_t e = 0; e < ch.expressions.size(); ++e) {
      const auto it = std::find(names.begin(), names.end(), ch.expressions[e]);
      if (it == names.end()) ADD_FAILURE() << "no " << ch.expressions[e];
      if (it == names.end()) continue;
      const Eigen::MatrixXd D = c.rig.expressions->delta(static_cast<int>(it - names.begin()));
      for (int v : ch.face_region) se += (D.row(v) - ch.truth[e].row(v)).norm(), st += ch.truth[e].row(v).norm();
    }
    return se / st;
  };
  // Q turns the upright head into the file's (each vertex row v → v·Qᵀ).
  const auto rig_turned = [&](const std::string& name, const Eigen::Matrix3d& Q) {
    const std::string path = dir + "/" + name + ".obj";
    write_obj(path, obj, obj.V * Q.transpose());
    RiggedFile r = rig_mesh_file(path, *kit_, kdir, markers, portrait, mesh_landmark_callback(dlib), opt);
    EXPECT_EQ(r.character.frame.R * Q, Eigen::Matrix3d::Identity()) << name << ": " << r.character.frame.reason;
    EXPECT_EQ(r.character.rig.num_vertices(), ch.V.rows());
    std::printf("%s: %s\n", name.c_str(), r.character.frame.reason.c_str());
    return r.character;
  };
  Eigen::Matrix3d up = Eigen::Matrix3d::Identity(), face_up, upside_down;
  face_up << 1, 0, 0, 0, 0, 1, 0, -1, 0;       // (x, y, z) → (x, z, −y): the face looks up (+y)
  upside_down << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // (x, −y, −z)
  const double upright = relative_error(rig_turned("upright", up));
  const Character lying = rig_turned("face_up", face_up);
  EXPECT_NE(lying.frame.reason.find("up -z (where a face was found)"), std::string::npos) << lying.frame.reason;
  const double on_back = relative_error(lying), inverted = relative_error(rig_turned("upside_down", upside_down));
  std::printf("transferred expressions, relative error: upright %.4f, face up %.4f, upside down %.4f\n", upright, on_back,
              inverted);
  EXPECT_LE(upright, 0.10);
  EXPECT_NEAR(on_back, upright, 0.005);
  EXPECT_NEAR(inverted, upright, 0.005);

  // No face in any orientation: one line naming the file (24 renders), nothing fitted.
  Mesh box;
  box.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) box.V.row(i) << (i & 1) * 0.2 - 0.1, ((i >> 1) & 1) * 0.25 - 0.125, ((i >> 2) & 1) * 0.2 - 0.1;
  for (const auto& f : std::vector<std::array<int, 4>>{{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}}) {
    for (int v : f) box.corner_v.push_back(v), box.corner_uv.push_back(-1);
    box.face_start.push_back(static_cast<int>(box.corner_v.size()));
  }
  write_obj(dir + "/box.obj", box);
  try {
    rig_mesh_file(dir + "/box.obj", *kit_, kdir, markers, portrait, mesh_landmark_callback(dlib), opt);
    ADD_FAILURE() << "a box was rigged";
  } catch (const NoFaceFound& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(dir + "/box.obj: ", 0), 0u) << what;
    EXPECT_NE(what.find("24 axis-aligned orientations"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

}  // namespace
}  // namespace mien
