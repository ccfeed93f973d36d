// Tests on the real default data: face kit, layouts, takes, database, the whole engine.
#include <fstream>

#include "default_data.h"
#include "mien/core/errors.h"
#include "mien/database/database.h"
#include "mien/eval/eval.h"
#include "mien/io/file.h"
#include "mien/poser/poser.h"

using namespace mien;
using namespace mien::test;

TEST(FaceKitTest, LoadsTheIctKit) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = default_kit();
  EXPECT_EQ(kit.num_vertices(), 26719);
  EXPECT_EQ(kit.num_expressions(), 53);
  EXPECT_EQ(kit.num_identities(), 20);
  EXPECT_EQ(kit.neutral().groups.size(), 12u);
  // Evaluating one shape at weight 1 gives that shape's OBJ back.
  Eigen::VectorXd w = Eigen::VectorXd::Zero(53);
  w(kit.expression_index("jawOpen")) = 1;
  const Mesh jaw = read_obj(data_dir() + "/ICT-FaceKit/FaceXModel/jawOpen.obj.gz");
  EXPECT_LT((kit.pose(kit.neutral().V, w) - jaw.V).cwiseAbs().maxCoeff(), 1e-5);
  const Mesh id3 = read_obj(data_dir() + "/ICT-FaceKit/FaceXModel/identity003.obj.gz");
  Eigen::VectorXd c = Eigen::VectorXd::Zero(4);
  c(3) = 1;
  EXPECT_LT((kit.identity_shape(c) - id3.V).cwiseAbs().maxCoeff(), 1e-5);
}

TEST(FaceKitTest, ArkitMapping) {
  MIEN_REQUIRE_DATA();
  const auto& names = default_kit().expression_names();
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(1, 52);
  const auto& an = arkit_names();
  auto col = [&](const std::string& n) { return std::find(an.begin(), an.end(), n) - an.begin(); };
  A(0, col("EyeBlinkLeft")) = 0.7;
  A(0, col("BrowInnerUp")) = 0.4;
  A(0, col("JawLeft")) = 0.2;
  A(0, col("TongueOut")) = 0.9;
  const Eigen::MatrixXd W = ict_from_arkit(A, names);
  auto w = [&](const std::string& n) { return W(0, default_kit().expression_index(n)); };
  EXPECT_EQ(w("eyeBlink_L"), 0.7);
  EXPECT_EQ(w("eyeBlink_R"), 0.0);
  EXPECT_EQ(w("browInnerUp_L"), 0.4);
  EXPECT_EQ(w("browInnerUp_R"), 0.4);
  EXPECT_EQ(w("jawLeft"), 0.2);
  EXPECT_NEAR(W.sum(), 0.7 + 0.8 + 0.2, 1e-12);  // TongueOut has no shape
  const Eigen::MatrixXd back = arkit_from_ict(W, names);
  A(0, col("TongueOut")) = 0;
  EXPECT_TRUE(back.isApprox(A));
}

TEST(LayoutTest, EveryIdInTheFaceRegionAndHalvesMirror) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = default_kit();
  const Layout& P = default_portrait();
  const Layout& M = default_markers();
  EXPECT_EQ(P.size(), 71);
  EXPECT_EQ(M.size(), 90);
  for (const Layout* L : {&P, &M})
    for (const auto& p : L->points) {
      EXPECT_GE(p.vertex, 0);
      EXPECT_LT(p.vertex, kit.face_region_size()) << p.name;
    }
  const std::vector<std::string> leaves{"left_eye", "left_brow", "right_eye", "right_brow", "nose", "upper_lip", "lower_lip"};
  for (const auto& p : P.points) EXPECT_NE(std::find(leaves.begin(), leaves.end(), p.region), leaves.end()) << p.name;
  const Eigen::MatrixXd& V = kit.neutral().V;
  for (const Layout* L : {&P, &M})
    for (const auto& p : L->points) {
      ASSERT_GE(p.mirror, 0) << p.name;
      const auto& q = L->points[p.mirror];
      EXPECT_EQ(L->points[q.mirror].name, p.name);  // an involution
      EXPECT_NEAR(V(q.vertex, 0), -V(p.vertex, 0), 0.05) << p.name;
      EXPECT_NEAR(V(q.vertex, 1), V(p.vertex, 1), 0.05) << p.name;
      // Left-named points sit on the subject's left (+x).
      if (p.region.starts_with("left_")) {
        EXPECT_GT(V(p.vertex, 0), 0) << p.name;
      }
      if (p.region.starts_with("right_")) {
        EXPECT_LT(V(p.vertex, 0), 0) << p.name;
      }
    }
  int stable = 0;
  for (const auto& p : M.points) stable += p.stable;
  EXPECT_GE(stable, 6);
}

TEST(TakesTest, ReadsEveryDefaultTake) {
  MIEN_REQUIRE_DATA();
  const Take apfel = read_livelink(take_path("apfel"));
  EXPECT_EQ(apfel.weights.rows(), 1891);
  EXPECT_EQ(apfel.dropouts, 35);
  EXPECT_EQ(default_frames().size(), 11758);
  EXPECT_GE(default_frames().weights.minCoeff(), 0.0);
  EXPECT_LE(default_frames().weights.maxCoeff(), 1.0);
}

TEST(DatabaseTest, SaveLoadRoundTripAndCorruption) {
  MIEN_REQUIRE_DATA();
  const MotionFrames f = default_frames().select_take(0, true);
  const Database db = build_database(default_kit(), default_markers(), default_portrait(), f);
  const std::string dir = temp_dir("db");
  const std::string path = dir + "/a.db";
  save_database(path, db);
  const Database r = load_database(path);
  EXPECT_EQ(r.size(), db.size());
  EXPECT_TRUE(r.frames.markers.isApprox(db.frames.markers));
  EXPECT_TRUE(r.pca.basis.isApprox(db.pca.basis));
  EXPECT_EQ(r.portrait_layout.size(), 71);
  EXPECT_EQ(r.frames.take_names, db.frames.take_names);
  // The same query gives the same answer from the loaded file.
  const Match a = match_portrait(db, f.portraits.row(100)), b = match_portrait(r, f.portraits.row(100));
  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(a.frames[0], 100);  // an exact portrait finds its own frame
  EXPECT_EQ(a.weights[0], 1.0);

  std::string bytes = read_file(path);
  auto expect_bad = [&](const std::string& content, const std::string& what) {
    write_file_atomic(dir + "/bad.db", content);
    try {
      load_database(dir + "/bad.db");
      ADD_FAILURE() << "accepted a " << what << " database";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find("bad.db"), std::string::npos) << e.what();
    }
  };
  expect_bad(bytes.substr(0, bytes.size() / 2), "truncated");
  std::string flipped = bytes;
  flipped[bytes.size() / 3] ^= 0x5a;
  expect_bad(flipped, "corrupt");
  std::string magic = bytes;
  magic[0] = 'X';
  expect_bad(magic, "wrong-magic");
  std::string version = bytes;
  version[8] = 99;
  expect_bad(version, "future-version");
  expect_bad("MIEN", "tiny");
}

TEST(PoserTest, ExactPortraitReproducesItsFrameOnEveryFace) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = default_kit();
  const MotionFrames f = default_frames().select_take(0, true);
  const Database db = build_database(kit, default_markers(), default_portrait(), f);
  Poser poser(db, kit);
  poser.add_face("default");
  poser.add_face("other", random_identity(kit.num_identities(), 5));
  const int row = 500;
  const Match m = match_portrait(db, f.portraits.row(row));
  poser.pose(m, DeformerKind::Blendshapes);
  const Eigen::MatrixXd truth = kit.pose(kit.neutral().V, f.weights.row(row).transpose());
  EXPECT_LT((poser.faces()[0].posed - truth).cwiseAbs().maxCoeff(), 1e-4);
  // The marker route reproduces the markers exactly on the default face.
  poser.pose(m, DeformerKind::Markers);
  const Eigen::RowVectorXd mk = markers_of(poser.faces()[0].posed, db.marker_layout);
  EXPECT_LT((mk - f.markers.row(row)).cwiseAbs().maxCoeff(), 1e-4);
  // The other identity moves by the same expression, from its own rest shape.
  const Eigen::MatrixXd d0 = poser.faces()[0].posed - poser.faces()[0].rest;
  const Eigen::MatrixXd d1 = poser.faces()[1].posed - poser.faces()[1].rest;
  EXPECT_GT(d1.norm(), 0.5 * d0.norm());
  EXPECT_GT((poser.faces()[1].rest - poser.faces()[0].rest).norm(), 1.0);
}

// Build from three takes, solve the fourth: far below the neutral-face baseline.
TEST(IntegrationTest, HeldOutTakeErrorWellBelowNeutral) {
  MIEN_REQUIRE_DATA();
  EvalOptions o;
  o.methods = {"neutral", "knn"};
  o.stride = 5;
  const auto r = evaluate_loo(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].method, "neutral");
  const double neutral = r[0].face.mean(), knn = r[1].face.mean();
  EXPECT_GT(neutral, 1.0);    // the takes really move the face (mm)
  EXPECT_LT(knn, 0.5 * neutral);
  EXPECT_LT(r[1].face.quantile(0.95), 0.5 * r[0].face.quantile(0.95));
}
