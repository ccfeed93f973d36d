// The refine solver: better than the paper's blend on held-out data, and safe off the manifold.
#include "default_data.h"
#include "mien/database/database.h"
#include "mien/eval/eval.h"
#include "mien/refine/refine.h"

using namespace mien;
using namespace mien::test;

namespace {
const Database& db_without_apfel() {
  static const Database db = build_database(default_kit(), default_markers(), default_portrait(),
                                            default_frames().select_take(3, false));
  return db;
}
int point(const std::string& name) {
  const auto& P = default_portrait().points;
  for (size_t i = 0; i < P.size(); ++i)
    if (P[i].name == name) return static_cast<int>(i);
  ADD_FAILURE() << "no portrait point " << name;
  return 0;
}
void expect_plausible(const RefineSolver& s, const Match& m, const std::string& what) {
  ASSERT_TRUE(m.expression.allFinite()) << what;
  ASSERT_TRUE(m.markers.allFinite()) << what;
  EXPECT_GE(m.expression.minCoeff(), 0.0) << what;
  EXPECT_LE(m.expression.maxCoeff(), 1.0) << what;
  // Eyelids and lips of the result cross no more than real faces do (to within 0.1 mm).
  EXPECT_LE(s.crossing(s.portrait_of_weights(m.expression.transpose())), 0.01) << what;
}
}  // namespace

TEST(RefineTest, ExactPortraitOfARealFrameIsFitClosely) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const RefineSolver s(db, default_kit());
  const MotionFrames test = default_frames().select_take(3, true);
  double err_refine = 0, err_knn = 0;
  for (int i = 0; i < test.size(); i += 50) {
    const Match knn = match_portrait(db, test.portraits.row(i));
    const Match r = s.solve(test.portraits.row(i));
    err_refine += (s.portrait_of_weights(r.expression.transpose()) - test.portraits.row(i)).norm();
    err_knn += (s.portrait_of_weights(knn.expression.transpose()) - test.portraits.row(i)).norm();
  }
  EXPECT_LT(err_refine, 0.7 * err_knn);  // it uses the portrait, not only its neighbours
}

TEST(RefineTest, OffManifoldPortraitsStayBoundedAndUncrossed) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const RefineSolver s(db, default_kit());
  const Eigen::RowVectorXd n = db.neutral_portrait;
  auto moved = [&](std::vector<std::pair<std::string, Eigen::Vector2d>> moves) {
    Eigen::RowVectorXd p = n;
    for (auto& [name, d] : moves) p.segment<2>(2 * point(name)) += d.transpose();
    return p;
  };
  const std::vector<std::pair<std::string, Eigen::RowVectorXd>> cases = {
      {"exaggerated smile", moved({{"lip_outer_corner_left", {1.5, 2.0}}, {"lip_outer_corner_right", {-1.5, 2.0}},
                                   {"lip_inner_corner_left", {1.5, 2.0}}, {"lip_inner_corner_right", {-1.5, 2.0}}})},
      {"asymmetric brows", moved({{"brow_left_upper_1", {0, 1.5}}, {"brow_left_upper_2", {0, 1.5}},
                                  {"brow_left_lower_1", {0, 1.5}}, {"brow_right_upper_1", {0, -1.0}},
                                  {"brow_right_lower_1", {0, -1.0}}})},
      {"upper lip through the lower", moved({{"lip_inner_upper_3", {0, -2.5}}, {"lip_outer_upper_4", {0, -2.5}},
                                             {"lip_inner_upper_2", {0, -2.5}}})},
      {"upper lid below the lower", moved({{"eye_left_upper_2", {0, -1.5}}, {"eye_left_upper_3", {0, -1.5}}})},
  };
  for (const auto& [what, p] : cases) {
    const Match m = s.solve(p);
    expect_plausible(s, m, what);
    EXPECT_TRUE(match_portrait(db, p).far || what == "asymmetric brows") << what << " should warn";
  }
  // Wild input: far outside the face.
  Eigen::RowVectorXd wild = n;
  wild.setConstant(40.0);
  const Match m = s.solve(wild);
  expect_plausible(s, m, "wild");
  EXPECT_TRUE(m.far);
}

TEST(RefineTest, BeatsThePaperBlendOnHeldOutNoisyTakes) {
  MIEN_REQUIRE_DATA();
  EvalOptions o;
  o.methods = {"knn", "refine"};
  o.noise_sigmas = {0.05};
  o.stride = 20;
  const auto r = evaluate_loo(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_LT(r[1].face.mean(), 0.7 * r[0].face.mean());
}

TEST(RefineTest, LocalRidgeHelpsMarkerDatabases) {
  MIEN_REQUIRE_DATA();
  EvalOptions o;
  o.methods = {"knn", "local-ridge"};
  o.deformer = DeformerKind::Markers;
  o.stride = 20;
  const auto r = evaluate_loo(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_LT(r[1].markers.mean(), r[0].markers.mean());
}
