// The refine solver: better than the paper's blend on held-out data, and safe off the manifold.
#include "default_data.h"

#include <functional>
#include <limits>
#include "mien/core/errors.h"
#include "mien/database/database.h"
#include "mien/eval/eval.h"
#include "mien/refine/refine.h"
#include "mien/search/search.h"

#include <algorithm>
#include <random>
#include <thread>
#include <tuple>

using namespace mien;
using namespace mien::test;

namespace {
int point(const std::string& name) {
  if (const auto i = default_portrait().index_of(name)) return *i;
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

namespace {
// Weight by kit name.
double w_of(const Database& db, const Match& m, const std::string& name) {
  for (size_t e = 0; e < db.weight_names.size(); ++e)
    if (db.weight_names[e] == name) return m.expression(static_cast<Eigen::Index>(e));
  ADD_FAILURE() << "no weight " << name;
  return 0;
}
}  // namespace

TEST(RefineTest, DeliberateOneSidedEditsGiveOneSidedLocalExpressions) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const RefineSolver s(db, default_kit());
  const Eigen::RowVectorXd n = db.neutral_portrait;
  // A smirk: the +x (subject's left) corners 4 mm up and 2 mm out, the rest left where it was.
  Eigen::RowVectorXd q = n;
  const std::vector<int> corner = {point("lip_outer_corner_left"), point("lip_inner_corner_left")};
  for (int i : corner) q(2 * i) += 0.2, q(2 * i + 1) += 0.4;
  const Match smirk = s.solve(q, corner);
  expect_plausible(s, smirk, "smirk");
  // ICT's _L is the subject's left (the +x side), as the layout.
  EXPECT_GT(w_of(db, smirk, "mouthSmile_L"), 0.15);
  EXPECT_LT(w_of(db, smirk, "mouthSmile_R"), 0.5 * w_of(db, smirk, "mouthSmile_L"));
  for (const char* u : {"browInnerUp_L", "browOuterUp_L", "eyeBlink_L", "eyeBlink_R", "jawOpen"})
    EXPECT_LT(w_of(db, smirk, u), 0.15) << u;
  // The same portrait as a plain query (no placed points) is pulled to the symmetric data.
  const Match plain = s.solve(q);
  EXPECT_LT(w_of(db, plain, "mouthSmile_L") - w_of(db, plain, "mouthSmile_R"),
            w_of(db, smirk, "mouthSmile_L") - w_of(db, smirk, "mouthSmile_R"));
  // One brow raised 3 mm: that brow, not the other, no eye closing, no smile.
  Eigen::RowVectorXd b = n;
  const std::vector<int> brow = default_portrait().in_region("left_brow");
  for (int i : brow) b(2 * i + 1) += 0.3;
  const Match up = s.solve(b, brow);
  expect_plausible(s, up, "brow");
  const double l = std::max(w_of(db, up, "browInnerUp_L"), w_of(db, up, "browOuterUp_L"));
  const double r = std::max(w_of(db, up, "browInnerUp_R"), w_of(db, up, "browOuterUp_R"));
  EXPECT_GT(l, 0.3);
  EXPECT_LT(r, 0.5 * l);
  for (const char* u : {"eyeBlink_L", "mouthSmile_L", "mouthSmile_R", "jawOpen"}) EXPECT_LT(w_of(db, up, u), 0.15) << u;
}

// The untouched neutral portrait is the kit's rest (its portrait of zero weights, to 0.0000 mm), but
// no captured frame is: the three nearest were one actor's resting face (eyeWide 0.145 and 0.02-0.10
// of 30 other shapes), and the solve took them. With the rest among the prior's candidates
// (RefineOptions::rest_in_prior) the neutral solves to the neutral, and a mouth edit leaves the
// untouched eyes at rest (they took the frames nearest on the eyes: eyeWide 0.24).
TEST(RefineTest, WhatTheUserHasNotTouchedIsWhatThePortraitShows) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  RefineOptions off;
  off.rest_in_prior = false;
  const RefineSolver s(db, default_kit()), data_only(db, default_kit(), off);
  const Eigen::RowVectorXd n = db.neutral_portrait;
  EXPECT_LE(s.solve(n).expression.maxCoeff(), 0.05);
  EXPECT_GT(data_only.solve(n).expression.maxCoeff(), 0.05) << "the data's nearest frames should pull without the rest";
  // The lower lip dragged 4 mm down, placed; the mouth's unchanged points placed too.
  std::vector<int> mouth = default_portrait().in_region("upper_lip"), lower = default_portrait().in_region("lower_lip");
  mouth.insert(mouth.end(), lower.begin(), lower.end());
  std::sort(mouth.begin(), mouth.end());
  Eigen::RowVectorXd q = n;
  for (int i : lower) q(2 * i + 1) -= 0.4;
  for (const auto& [what, portrait, placed] :
       {std::tuple<std::string, Eigen::RowVectorXd, std::vector<int>>{"mouth placed, unchanged", n, mouth},
        {"lower lip down 4 mm", q, lower}}) {
    const Eigen::RowVectorXd w = s.solve(portrait, placed).expression, w_off = data_only.solve(portrait, placed).expression;
    double eyes = 0, eyes_off = 0;
    for (size_t e = 0; e < db.weight_names.size(); ++e)
      if (db.weight_names[e].rfind("eye", 0) == 0) eyes = std::max(eyes, w(e)), eyes_off = std::max(eyes_off, w_off(e));
    EXPECT_LE(eyes, 0.05) << what;
    EXPECT_GT(eyes_off, 0.05) << what << ": without the rest the eyes should take the data's";
    const auto jaw = std::find(db.weight_names.begin(), db.weight_names.end(), "jawOpen") - db.weight_names.begin();
    if (what == "lower lip down 4 mm") {
      EXPECT_GT(w(jaw), 0.15) << "the drag still opens the jaw";
    }
  }
  // One brow drawn as a held-out frame's (its inner point placed), the other at rest: the posed face's
  // own portrait is what was drawn, the untouched brow too (mean 0.03 mm; 0.26 mm without the rest,
  // the untouched brow 0.59 mm off its drawing).
  const std::vector<int> brow = default_portrait().in_region("right_brow");
  const MotionFrames test = default_frames().select_take(3, true);
  double drawn = 0, drawn_data = 0;
  int frames = 0;
  for (int f = 0; f < test.size(); f += 100, ++frames) {
    Eigen::RowVectorXd b = n;
    for (int i : brow) b.segment<2>(2 * i) = test.portraits.row(f).segment<2>(2 * i);
    for (const RefineSolver* r : {&s, &data_only}) {
      const Eigen::RowVectorXd ghost = r->portrait_of_weights(r->solve(b, {point("brow_right_lower_0")}).expression.transpose());
      double e = 0;
      for (int i = 0; i < db.num_points(); ++i) e += 10 * (ghost.segment<2>(2 * i) - b.segment<2>(2 * i)).norm() / db.num_points();
      (r == &s ? drawn : drawn_data) += e;
    }
  }
  EXPECT_LT(drawn / frames, 0.06);
  EXPECT_GT(drawn_data / frames, 0.15);
}

TEST(RefineTest, ALidDraggedOntoTheLowerLidClosesThatEye) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  RefineOptions free_gaze;
  free_gaze.gaze_conjugate = 0;
  const RefineSolver s(db, default_kit()), loose(db, default_kit(), free_gaze);
  for (const std::string side : {"left", "right"}) {
    const std::string L = side == "left" ? "_L" : "_R", R = side == "left" ? "_R" : "_L";
    Eigen::RowVectorXd q = db.neutral_portrait;
    std::vector<int> lid;
    for (int k = 1; k <= 4; ++k) {
      const int u = point("eye_" + side + "_upper_" + std::to_string(k)), l = point("eye_" + side + "_lower_" + std::to_string(k));
      q(2 * u + 1) = q(2 * l + 1);
      lid.push_back(u);
    }
    const Match m = s.solve(q, lid);
    expect_plausible(s, m, side + " lid");
    EXPECT_GT(w_of(db, m, "eyeBlink" + L), 0.85) << side;
    EXPECT_LT(w_of(db, m, "eyeBlink" + R), 0.15) << side;
    // The eyes look down together (or not at all): a closed lid is not one eye looking down.
    EXPECT_LT(std::abs(w_of(db, m, "eyeLookDown_L") - w_of(db, m, "eyeLookDown_R")), 0.05) << side;
    // Without the tie the solve explains part of the lid with that eye alone looking down.
    const Match f = loose.solve(q, lid);
    EXPECT_LT(w_of(db, f, "eyeBlink" + L), w_of(db, m, "eyeBlink" + L)) << side;
  }
}

// The points' fit weights come from the command line (mien probes --placed-weight, --stale-weight,
// --predicted-weight): a negative or non-finite one is refused, naming it, not solved with (a NaN
// gave NaN weights, a negative one an indefinite fit).
TEST(RefineTest, BadPointWeightsAreRefusedNamingThem) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  for (const char* name : {"placed_weight", "stale_weight", "predicted_weight"})
    for (const double bad : {-0.5, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
      RefineOptions o;
      (std::string(name) == "placed_weight" ? o.placed_weight : std::string(name) == "stale_weight" ? o.stale_weight
                                                                                                     : o.predicted_weight) = bad;
      try {
        const RefineSolver s(db, default_kit(), o);
        ADD_FAILURE() << name << " = " << bad << " was taken";
      } catch (const InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
      }
    }
  RefineOptions zero;
  zero.stale_weight = zero.predicted_weight = 0;  // 0: those points do not count, a valid choice
  EXPECT_NO_THROW(RefineSolver(db, default_kit(), zero));
  // The edit terms too: a negative penalty would reward, a zero placed_prior loses definiteness.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<std::pair<std::string, std::function<void(RefineOptions&)>>> bad_terms = {
      {"prior_weight", [](RefineOptions& o) { o.prior_weight = -1; }},
      {"ridge", [&](RefineOptions& o) { o.ridge = nan; }},
      {"reach_gain", [](RefineOptions& o) { o.reach_gain = -4; }},
      {"gaze_conjugate", [&](RefineOptions& o) { o.gaze_conjugate = nan; }},
      {"antagonist_weight", [](RefineOptions& o) { o.antagonist_weight = -3; }},
      {"unseen_weight", [&](RefineOptions& o) { o.unseen_weight = nan; }},
      {"unseen_jaw_predicted", [&](RefineOptions& o) { o.unseen_jaw_predicted = -1; }},
      {"unreached_floor", [](RefineOptions& o) { o.unreached_floor = -1; }},
      {"unreached_floor", [&](RefineOptions& o) { o.unreached_floor = nan; }},
      {"placed_prior", [](RefineOptions& o) { o.placed_prior = 0; }},
      {"placed_prior", [&](RefineOptions& o) { o.placed_prior = nan; }},
  };
  for (const auto& [name, set] : bad_terms) {
    RefineOptions o;
    set(o);
    try {
      const RefineSolver s(db, default_kit(), o);
      ADD_FAILURE() << name << " out of range was taken";
    } catch (const InvalidInput& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  RefineOptions edge;
  edge.antagonist_weight = edge.gaze_conjugate = edge.reach_gain = edge.unseen_weight = edge.unreached_floor = 0;  // 0: the term off, a valid choice
  edge.unseen_jaw_predicted = 0;  // 0: only placed points free the jaw's pair
  edge.placed_prior = 1;
  EXPECT_NO_THROW(RefineSolver(db, default_kit(), edge));
}

TEST(RefineTest, PlainQueriesAreUnchangedByTheEditOptions) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  RefineOptions old;
  old.placed_weight = 1;
  old.placed_prior = 1;
  old.local_prior = false;
  old.follow_past_data = false;
  old.unreached_floor = 0;
  old.unreached_local_prior = false;
  RefineOptions light;
  light.predicted_weight = 0.1;  // edits only: a plain query is no edit, far or not
  const RefineSolver a(db, default_kit()), b(db, default_kit(), old), c(db, default_kit(), light);
  const MotionFrames test = default_frames().select_take(3, true);
  for (int i = 0; i < test.size(); i += 400) {
    const Match ma = a.solve(test.portraits.row(i)), mb = b.solve(test.portraits.row(i));
    EXPECT_EQ(ma.expression, c.solve(test.portraits.row(i)).expression) << i;
    // Predicted points with nothing placed are no edit either (their weight acts on edits only).
    EXPECT_EQ(ma.expression, c.solve(test.portraits.row(i), {}, {}, {0, 5, 40}).expression) << i;
    if (ma.far) continue;  // past the data the default follows the portrait (tested below)
    EXPECT_LT((ma.expression - mb.expression).cwiseAbs().maxCoeff(), 1e-12) << i;
  }
}

// The stale points of a drag with propagation off: the rest of each dragged point's region, nothing
// else; and they change a solve only through their weight (at weight 1 they count as any point).
TEST(RefineTest, StalePointsAreTheRestOfTheEditedRegionsAndOnlyReweighTheFit) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const Layout& L = db.portrait_layout;
  const std::vector<int> upper = L.in_region("upper_lip"), brow = L.in_region("left_brow");
  const std::vector<int> placed = {upper[2], brow[0], brow[3]};
  const std::vector<int> stale = stale_points(L, placed);
  EXPECT_EQ(stale.size(), upper.size() + brow.size() - placed.size());
  EXPECT_TRUE(std::is_sorted(stale.begin(), stale.end()));
  for (int i = 0; i < L.size(); ++i) {
    const bool is_placed = std::find(placed.begin(), placed.end(), i) != placed.end();
    const bool edited = L.points[i].region == "upper_lip" || L.points[i].region == "left_brow";
    EXPECT_EQ(std::binary_search(stale.begin(), stale.end(), i), edited && !is_placed) << L.points[i].name;
  }
  EXPECT_TRUE(stale_points(L, {}).empty());
  EXPECT_THROW(stale_points(L, {L.size()}), InvalidInput);

  // In the fit they only reweigh it; they also mark the edit as made with propagation off, where the weights
  // the drag does not reach keep a prior of their own (unreached_floor, unreached_local_prior), off here.
  RefineOptions one;
  one.stale_weight = 1.0;
  one.unreached_floor = 0;
  one.unreached_local_prior = false;
  RefineOptions one_unreached;
  one_unreached.stale_weight = 1.0;
  const RefineSolver a(db, default_kit()), b(db, default_kit(), one), c(db, default_kit(), one_unreached);
  const Eigen::RowVectorXd q = default_frames().select_take(3, true).portraits.row(500);
  const Eigen::VectorXd plain = b.solve(q, placed).expression.transpose();
  EXPECT_LT((Eigen::VectorXd(b.solve(q, placed, stale).expression.transpose()) - plain).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((Eigen::VectorXd(c.solve(q, placed).expression.transpose()) - plain).cwiseAbs().maxCoeff(), 1e-12)
      << "without stale points the unreached options do nothing";
  EXPECT_GT((Eigen::VectorXd(c.solve(q, placed, stale).expression.transpose()) - plain).cwiseAbs().maxCoeff(), 1e-6)
      << "with them they hold the weights the drag does not reach";
  // At the default weight they do reweigh it.
  EXPECT_GT((Eigen::VectorXd(a.solve(q, placed, stale).expression.transpose()) - plain).cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_THROW(a.solve(q, placed, {L.size()}), InvalidInput);
  // Out-of-range points are refused before anything indexes by them (the local prior did).
  EXPECT_THROW(a.solve(q, {-1}), InvalidInput);
  EXPECT_THROW(a.solve(q, {L.size()}), InvalidInput);
  EXPECT_THROW(a.solve(q, {}, {}, {L.size()}), InvalidInput) << "predicted, even with nothing placed";
}

TEST(RefineTest, PastTheDataTheSolveFollowsThePortraitWithinBounds) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  RefineOptions snap;
  snap.follow_past_data = false;
  const RefineSolver follow(db, default_kit()), back(db, default_kit(), snap);
  // The lower lip dragged 4.5 cm down: past anything in the takes (and the kit's jawOpen).
  Eigen::RowVectorXd q = db.neutral_portrait;
  const std::vector<int> lip = default_portrait().in_region("lower_lip");
  for (int i : lip) q(2 * i + 1) -= 4.5;
  const Match f = follow.solve(q, lip), k = back.solve(q, lip);
  ASSERT_TRUE(f.far);
  expect_plausible(follow, f, "follow");
  auto err = [&](const RefineSolver& s, const Match& m) {
    return (s.portrait_of_weights(m.expression.transpose()) - q).norm();
  };
  EXPECT_LE(err(follow, f), err(back, k) + 1e-9);
  EXPECT_GE(w_of(db, f, "jawOpen"), w_of(db, k, "jawOpen") - 1e-9);
}

TEST(RefineTest, LibraryClickGivesAFaceWhosePortraitIsTheAssembledOne) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const RefineSolver s(db, default_kit());
  const Layout& L = default_portrait();
  const Eigen::RowVectorXd n = db.neutral_portrait;
  double worst = 0;
  for (int c = 0; c < static_cast<int>(db.library.categories.size()); ++c) {
    const auto& cat = db.library.categories[c];
    for (int j = 0; j < cat.centres.rows(); ++j) {
      const Eigen::RowVectorXd p = db.library.place(n, c, j, n, L);
      // Parts stay apart: the mouth's top is below the nose base's bottom; an eye's corners are
      // where the portrait's were.
      if (cat.name == "mouth") {
        // The upper lip's centre stays below the nose base's centre (by half the neutral gap at
        // least), and the corners' midpoint sits under it.
        const int lip = point("lip_outer_upper_4"), base = point("nose_base_2");
        const int cl = point("lip_outer_corner_left"), cr = point("lip_outer_corner_right");
        const double gap = n(2 * base + 1) - n(2 * lip + 1);
        EXPECT_LE(p(2 * lip + 1), p(2 * base + 1) - 0.5 * gap + 1e-9) << "mouth " << j;
        EXPECT_LT(std::abs(0.5 * (p(2 * cl) + p(2 * cr)) - p(2 * base)), 0.05) << "mouth " << j;
      } else {
        for (int i : cat.points)
          if (L.points[i].name.find("corner") != std::string::npos) {
            EXPECT_LT((p.segment<2>(2 * i) - n.segment<2>(2 * i)).norm(), 0.05) << cat.name << " " << j;
          }
      }
      // The click pins the part: the posed face's own portrait is within 1 mm (mean) of it.
      const Match m = s.solve(p, cat.points);
      const Eigen::RowVectorXd own = s.portrait_of_weights(m.expression.transpose());
      double mean = 0;
      for (int i = 0; i < L.size(); ++i) mean += (own.segment<2>(2 * i) - p.segment<2>(2 * i)).norm();
      mean = 10.0 * mean / L.size();
      worst = std::max(worst, mean);
      EXPECT_LT(mean, 1.0) << cat.name << " " << j;
    }
  }
  std::cout << "library click: worst mean distance of the posed face's portrait " << worst << " mm\n";
}

TEST(RefineTest, TheLocalPriorsIndexAnswersAsTheBruteForceScanOnRealData) {
  // The local prior asks for the frames nearest on a region's coordinates (or the part of them
  // the user did not place); its KD-tree index must give the scan's frames and distances exactly.
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const ColumnSubsetKnn index(db.frames.portraits);
  const MotionFrames held = default_frames().select_take(3, true);
  const Layout& P = default_portrait();
  std::vector<std::vector<int>> groups;
  for (const std::string& r : P.regions()) groups.push_back(P.in_region(r));
  std::vector<int> lips = P.in_region("upper_lip");
  for (int i : P.in_region("lower_lip")) lips.push_back(i);
  groups.push_back(lips);
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 0.05);
  int checked = 0;
  for (int f = 0; f < held.size(); f += held.size() / 12) {
    for (const auto& pts : groups) {
      for (int variant = 0; variant < 4; ++variant) {
        Eigen::RowVectorXd q = held.portraits.row(f);
        if (variant == 1) q(2 * pts[0] + 1) += 0.4;                      // one point dragged 4 mm
        if (variant == 2) for (Eigen::Index c = 0; c < q.size(); ++c) q(c) += g(rng);  // noisy
        std::vector<int> cols;
        for (size_t k = 0; k < pts.size(); ++k)
          if (variant != 3 || k % 3 != 0) cols.insert(cols.end(), {2 * pts[k], 2 * pts[k] + 1});  // unplaced part
        const Neighbors a = index.query(q, cols, 3), b = knn_columns_brute_force(db.frames.portraits, q, cols, 3);
        ASSERT_EQ(a.index, b.index) << "frame " << f << " variant " << variant;
        ASSERT_EQ(a.distance, b.distance) << "frame " << f << " variant " << variant;
        ++checked;
      }
    }
  }
  EXPECT_GE(checked, 12 * 8 * 4);
}

// Issue 9 (the study's regions protocol with the studio's predicted points): once both eyes are
// placed or predicted, none of their points is left to take the gaze's local prior from. The
// whole face's prior took over, whose nearest frames change with the mouth, so editing the lips
// afterwards moved a finished eye's gaze (and its lids with it: 0.156 mm in the posed face's
// portrait). The gaze now comes from frames like the eye's own points, whatever the mouth does.
TEST(RefineTest, WithBothEyesPlacedOrPredictedTheMouthDoesNotMoveTheGaze) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const Layout& L = db.portrait_layout;
  const RefineSolver s(db, default_kit());
  std::vector<int> placed, predicted, lips;
  for (const char* r : {"left_eye", "right_eye"})
    for (int i : L.in_region(r)) (L.points[i].name.find("upper") != std::string::npos ? placed : predicted).push_back(i);
  for (const char* r : {"upper_lip", "lower_lip"})
    for (int i : L.in_region(r)) lips.push_back(i);
  ASSERT_FALSE(placed.empty());
  ASSERT_FALSE(predicted.empty());
  std::vector<int> placed_lips = placed;
  placed_lips.insert(placed_lips.end(), lips.begin(), lips.end());
  std::sort(placed_lips.begin(), placed_lips.end());
  const MotionFrames test = default_frames().select_take(3, true);
  std::vector<std::string> gaze;
  for (const auto& n : db.weight_names)
    if (n.rfind("eyeLook", 0) == 0) gaze.push_back(n);
  ASSERT_EQ(gaze.size(), 8u);
  double worst = 0;
  int tried = 0;
  for (int i = 0; i < test.size(); i += 300)
    for (int j = i + 150; j < test.size() && j < i + 300; j += 150) {
      // The eyes of frame i; the mouth of frame i, then frame j's mouth dragged in (lips placed).
      const Eigen::RowVectorXd q = test.portraits.row(i);
      Eigen::RowVectorXd q2 = q;
      for (int p : lips) q2.segment<2>(2 * p) = test.portraits.row(j).segment<2>(2 * p);
      const Match a = s.solve(q, placed_lips, {}, predicted), b = s.solve(q2, placed_lips, {}, predicted);
      double d = 0;
      for (const auto& g : gaze) d = std::max(d, std::abs(w_of(db, a, g) - w_of(db, b, g)));
      worst = std::max(worst, d);
      ++tried;
    }
  std::printf("gaze change from another frame's mouth, both eyes placed or predicted: %.3f at most (%d pairs)\n", worst, tried);
  ASSERT_GE(tried, 5);
  EXPECT_LT(worst, 0.05);
}

// The unseen pair (jawOpen with mouthClose, RefineOptions::unseen_pairs) co-activates freely once the
// edit's points see its joint motion: a real frame's lips-closed jaw drop, every point placed (or the
// corners placed and the rest of the lips predicted), solves exactly as with the penalty off, while
// four placed mouth corners alone are held apart.
TEST(RefineTest, TheUnseenPairIsFreeWhereThePlacedPointsSeeIt) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  RefineOptions off;
  off.unseen_weight = 0;
  const RefineSolver s(db, default_kit()), free_pair(db, default_kit(), off);
  const auto& nm = db.weight_names;
  const int jo = static_cast<int>(std::find(nm.begin(), nm.end(), "jawOpen") - nm.begin());
  const int mc = static_cast<int>(std::find(nm.begin(), nm.end(), "mouthClose") - nm.begin());
  ASSERT_LT(mc, static_cast<int>(nm.size()));
  int f = -1;
  for (int i = 0; i < db.size() && f < 0; ++i)
    if (db.frames.weights(i, jo) > 0.25 && db.frames.weights(i, mc) > 0.2) f = i;
  ASSERT_GE(f, 0) << "no frame with the lips closed and the jaw down";
  const Eigen::RowVectorXd q = db.frames.portraits.row(f);
  std::vector<int> all(db.num_points());
  for (int i = 0; i < db.num_points(); ++i) all[i] = i;
  const Eigen::RowVectorXd a = s.solve(q, all).expression, b = free_pair.solve(q, all).expression;
  EXPECT_EQ((a - b).cwiseAbs().maxCoeff(), 0.0);
  EXPECT_GT(std::min(a(jo), a(mc)), 0.1) << "the frame's pair is solved as the data has it";
  // The mouth corners alone see little of it: there the pair is held apart.
  std::vector<int> corners;
  for (const char* n : {"lip_outer_corner_left", "lip_outer_corner_right", "lip_inner_corner_left", "lip_inner_corner_right"})
    corners.push_back(point(n));
  const Eigen::RowVectorXd c = s.solve(q, corners).expression, d = free_pair.solve(q, corners).expression;
  EXPECT_LT(c(jo) * c(mc), d(jo) * d(mc));
  // The rest of the lips predicted by propagation (not left stale): seen, and free again.
  std::vector<int> lips;
  for (const char* r : {"upper_lip", "lower_lip"})
    for (int i : default_portrait().in_region(r))
      if (std::find(corners.begin(), corners.end(), i) == corners.end()) lips.push_back(i);
  std::sort(lips.begin(), lips.end());
  EXPECT_EQ((s.solve(q, corners, {}, lips).expression - free_pair.solve(q, corners, {}, lips).expression).cwiseAbs().maxCoeff(), 0.0);
}

// A one-sided edit (placed points on one side of the midline): the untouched side's weights keep
// their own prior instead of following the edit through the prior's mostly symmetric coupling
// (RefineOptions::split_sides), and the edited brow follows what was drawn. The traced case
// (docs/ACCURACY.md, the study's tenth round): the right brow drawn as a held-out frame's, its inner
// point placed and the rest where propagation put it; the other brow at rest held the solve's right
// brow near rest, 0.13 mm from the drawing, until the other brow was edited too.
TEST(RefineTest, AOneSidedEditLeavesTheUntouchedSidesPriorAlone) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  RefineOptions coupled;
  coupled.split_sides = false;
  const RefineSolver split(db, default_kit()), joined(db, default_kit(), coupled);
  const Layout& P = default_portrait();
  const std::vector<int> brow = P.in_region("right_brow");
  const int inner = point("brow_right_lower_0");
  ASSERT_LT(db.neutral_portrait(2 * inner), -0.1) << "the subject's right is the -x side";
  const MotionFrames test = default_frames().select_take(3, true);
  const auto& names = db.weight_names;
  double drift_split = 0, drift_joined = 0, off_split = 0, off_joined = 0;
  int n = 0;
  for (int f = 0; f < test.size(); f += 100, ++n) {
    Eigen::RowVectorXd q = db.neutral_portrait;
    for (int i : brow) q.segment<2>(2 * i) = test.portraits.row(f).segment<2>(2 * i);
    // The same placed point left at rest: what the untouched side is without the edit.
    Eigen::RowVectorXd rest = db.neutral_portrait;
    for (const RefineSolver* s : {&split, &joined}) {
      const Eigen::VectorXd w = s->solve(q, {inner}).expression.transpose();
      const Eigen::VectorXd w0 = s->solve(rest, {inner}).expression.transpose();
      double drift = 0;
      for (size_t e = 0; e < names.size(); ++e)
        if (names[e].size() > 2 && names[e].compare(names[e].size() - 2, 2, "_L") == 0 && names[e].rfind("eyeLook", 0) != 0)
          drift = std::max(drift, std::abs(w(e) - w0(e)));
      const Eigen::RowVectorXd ghost = s->portrait_of_weights(w);
      double off = 0;
      for (int i : brow) off += 10.0 * (ghost.segment<2>(2 * i) - q.segment<2>(2 * i)).norm() / brow.size();
      (s == &split ? drift_split : drift_joined) = std::max(s == &split ? drift_split : drift_joined, drift);
      (s == &split ? off_split : off_joined) += off;
    }
  }
  ASSERT_GT(n, 10);
  // Measured: the untouched side's largest change 0.004 split, 0.051 coupled; the edited brow's
  // solved points from the drawing 0.062 mm split, 0.139 mm coupled (mean over the frames). With the
  // rest pose among the untouched groups' prior (RefineOptions::rest_in_prior, probes9i) the edited
  // brow is 0.104 mm split and 0.063 coupled, while the other brow, drawn at rest, comes to its
  // drawing (0.59 -> 0.04 mm; the whole portrait 0.26 -> 0.03 mm): the coupling no longer holds the
  // edited brow at the other's rest, and the split now buys the untouched side's stillness (above).
  EXPECT_LT(drift_split, 0.01);
  EXPECT_LT(drift_split, drift_joined / 3) << drift_joined;
  EXPECT_LT(off_split / n, 0.11);
}

// A pinned region's face is held in depth (FaceHold): the brows, eyes and nose placed on a held-out frame,
// then the mouth placed too (later regions edited); the upper face's face area (the face-region vertices
// its points hold) moves in depth by what the later solve changes in the weights the portrait barely
// sees. Held where the first solve put it, it moves less, and the mouth is drawn as closely (the hold
// costs the portrait fit nothing the drawing shows).
TEST(RefineTest, APinnedRegionsFaceIsHeldInDepthWhenALaterRegionIsEdited) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const FaceKit& kit = default_kit();
  RefineOptions strong;  // a strong hold, to see its effect clearly (the study's 0.3 is the default)
  strong.hold_weight = 10;
  const RefineSolver s(db, kit, strong);
  const Layout& P = default_portrait();
  std::vector<int> first, mouth, all;
  for (int i = 0; i < P.size(); ++i) {
    all.push_back(i);
    (P.points[i].region == "lower_lip" || P.points[i].region == "upper_lip" ? mouth : first).push_back(i);
  }
  std::vector<int> area;
  for (int i : first) area.insert(area.end(), s.hold_area(i).begin(), s.hold_area(i).end());
  ASSERT_GT(area.size(), 50u);
  const Eigen::MatrixXd B = kit.expression_basis(area);
  auto depth_mm = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const Eigen::VectorXd d = B * (a - b);
    double m = 0;
    for (size_t v = 0; v < area.size(); ++v) m += 10.0 * std::abs(d(3 * v + 2));
    return m / area.size();
  };
  const MotionFrames test = default_frames().select_take(3, true);
  double moved_free = 0, moved_held = 0, fit_free = 0, fit_held = 0, worst_excess = -1;
  int n = 0;
  for (int f = 0; f < test.size(); f += 100, ++n) {
    const Eigen::RowVectorXd target = test.portraits.row(f);
    Eigen::RowVectorXd q1 = db.neutral_portrait;
    for (int i : first) q1.segment<2>(2 * i) = target.segment<2>(2 * i);
    const Eigen::VectorXd w1 = s.solve(q1, first).expression.transpose();
    const Eigen::VectorXd free = s.solve(target, all).expression.transpose();
    const Eigen::VectorXd held = s.solve(target, all, {}, {}, FaceHold{first, {w1}}).expression.transpose();
    const double mf = depth_mm(free, w1), mh = depth_mm(held, w1);
    moved_free += mf, moved_held += mh;
    worst_excess = std::max(worst_excess, mh - mf);
    for (const auto& [w, out] : {std::pair{&free, &fit_free}, std::pair{&held, &fit_held}}) {
      const Eigen::RowVectorXd ghost = s.portrait_of_weights(*w);
      for (int i : mouth) *out += 10.0 * (ghost.segment<2>(2 * i) - target.segment<2>(2 * i)).norm() / mouth.size();
    }
  }
  ASSERT_GT(n, 10);
  std::printf("the upper face in depth after the mouth: %.3f mm free, %.3f held (held - free %.4f at most); the mouth "
              "drawn %.3f / %.3f mm\n", moved_free / n, moved_held / n, worst_excess, fit_free / n, fit_held / n);
  EXPECT_LT(moved_held, 0.6 * moved_free);
  EXPECT_LT(worst_excess, 0.005);
  EXPECT_LT(fit_held / n, 0.05);
  // No hold, or a hold of nothing, is the solve without one, bit for bit.
  const Eigen::RowVectorXd q = test.portraits.row(0);
  EXPECT_EQ(s.solve(q, first).expression, s.solve(q, first, {}, {}, FaceHold{}).expression);
  RefineOptions off;
  off.hold_weight = 0;
  const RefineSolver s0(db, kit, off);
  const Eigen::VectorXd w0 = Eigen::VectorXd::Zero(db.weight_names.size());
  EXPECT_EQ(s0.solve(q, first).expression, s0.solve(q, first, {}, {}, FaceHold{mouth, {w0}}).expression);
  // Bad holds are refused, naming what is wrong.
  EXPECT_THROW(s.solve(q, first, {}, {}, FaceHold{{P.size()}, {w0}}), InvalidInput);
  EXPECT_THROW(s.solve(q, first, {}, {}, FaceHold{mouth, {w0, w0}}), InvalidInput);
  EXPECT_THROW(s.solve(q, first, {}, {}, FaceHold{mouth, {Eigen::VectorXd::Zero(3)}}), InvalidInput);
  Eigen::VectorXd nan = w0;
  nan(0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(s.solve(q, first, {}, {}, FaceHold{mouth, {nan}}), InvalidInput);
}

// FaceHold's areas are built on the first solve that holds (most solvers never do): a solver shared by
// threads that all hold at once builds them once and gives each thread the solve a solver that built
// them beforehand gives, bit for bit.
TEST(RefineTest, TheHoldsAreasAreBuiltOnceOnFirstUseAcrossThreads) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const FaceKit& kit = default_kit();
  const Layout& P = default_portrait();
  std::vector<int> first, all;
  for (int i = 0; i < P.size(); ++i) {
    all.push_back(i);
    if (P.points[i].region != "lower_lip" && P.points[i].region != "upper_lip") first.push_back(i);
  }
  const MotionFrames test = default_frames().select_take(3, true);
  const Eigen::VectorXd w1 = Eigen::VectorXd::Constant(db.weight_names.size(), 0.1);
  const RefineSolver ready(db, kit);
  (void)ready.hold_area(0);  // built before any solve
  const RefineSolver fresh(db, kit);
  constexpr int kThreads = 4;
  std::vector<Eigen::RowVectorXd> got(kThreads);
  std::vector<std::thread> pool;
  for (int t = 0; t < kThreads; ++t)
    pool.emplace_back([&, t] { got[t] = fresh.solve(test.portraits.row(50 * t), all, {}, {}, FaceHold{first, {w1}}).expression; });
  for (auto& th : pool) th.join();
  for (int t = 0; t < kThreads; ++t)
    EXPECT_EQ(got[t], ready.solve(test.portraits.row(50 * t), all, {}, {}, FaceHold{first, {w1}}).expression) << t;
  for (int i : first) EXPECT_EQ(fresh.hold_area(i), ready.hold_area(i));
  // The hold moves the solve (the areas are not empty): the unheld solve differs.
  EXPECT_NE(got[0], fresh.solve(test.portraits.row(0), all).expression);
}

// The lips held with the jaw's skin free (RefineOptions::hold_free_shape): the upper lip placed on a
// held-out frame with the lower lip at rest, then the lower lip placed too (the regions protocol's last
// drag). Held where the first solve put it, the upper lip's own skin (what the jaw does not carry) moves
// less in depth than unheld; the skin the jaw carries is left to the lower lip's drag, so the lower lip's
// face comes as close to the frame as unheld, where holding all of the upper lip's face holds the jaw.
TEST(RefineTest, AHeldUpperLipLeavesTheJawsSkinToALowerLipDrag) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const FaceKit& kit = default_kit();
  RefineOptions freed, whole;  // the default hold (the study's --hold-pinned 0.3, --hold-lips 1)
  whole.hold_free_mm = 0;      // all of the face under a held point held
  const RefineSolver s(db, kit, freed), sw(db, kit, whole);
  const Layout& P = default_portrait();
  std::vector<int> first, upper, lower, all;
  for (int i = 0; i < P.size(); ++i) {
    all.push_back(i);
    (P.points[i].region == "lower_lip" ? lower : first).push_back(i);
    if (P.points[i].region == "upper_lip") upper.push_back(i);
  }
  const auto& nm = kit.expression_names();
  const int jaw = static_cast<int>(std::find(nm.begin(), nm.end(), freed.hold_free_shape) - nm.begin());
  ASSERT_LT(jaw, static_cast<int>(nm.size()));
  std::vector<int> own, lower_area;  // the upper lip's held skin; the lower lip's face
  for (int i : upper)
    for (int v : s.hold_area(i))
      if (10.0 * kit.expression_basis({v}).col(jaw).norm() <= freed.hold_free_mm) own.push_back(v);
  for (int i : lower) lower_area.insert(lower_area.end(), s.hold_area(i).begin(), s.hold_area(i).end());
  ASSERT_GT(own.size(), 50u);
  ASSERT_GT(lower_area.size(), 50u);
  const Eigen::MatrixXd Bo = kit.expression_basis(own), Bl = kit.expression_basis(lower_area);
  auto depth_mm = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const Eigen::VectorXd d = Bo * (a - b);
    double m = 0;
    for (size_t v = 0; v < own.size(); ++v) m += 10.0 * std::abs(d(3 * v + 2));
    return m / own.size();
  };
  auto lower_mm = [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    const Eigen::VectorXd d = Bl * (a - b);
    double m = 0;
    for (size_t v = 0; v < lower_area.size(); ++v) m += 10.0 * d.segment<3>(3 * v).norm();
    return m / lower_area.size();
  };
  const MotionFrames test = default_frames().select_take(3, true);
  double moved_free = 0, moved_held = 0, lower_free = 0, lower_held = 0, lower_whole = 0;
  int n = 0;
  for (int f = 0; f < test.size(); f += 100, ++n) {
    const Eigen::VectorXd truth = test.weights.row(f).transpose();
    const Eigen::RowVectorXd target = test.portraits.row(f);
    Eigen::RowVectorXd q1 = db.neutral_portrait;
    for (int i : first) q1.segment<2>(2 * i) = target.segment<2>(2 * i);
    const Eigen::VectorXd w1 = s.solve(q1, first).expression.transpose();
    const FaceHold hold{first, {w1}};
    const Eigen::VectorXd free = s.solve(target, all).expression.transpose();
    const Eigen::VectorXd held = s.solve(target, all, {}, {}, hold).expression.transpose();
    const Eigen::VectorXd held_whole = sw.solve(target, all, {}, {}, hold).expression.transpose();
    moved_free += depth_mm(free, w1), moved_held += depth_mm(held, w1);
    lower_free += lower_mm(free, truth), lower_held += lower_mm(held, truth), lower_whole += lower_mm(held_whole, truth);
  }
  ASSERT_GT(n, 10);
  std::printf("the upper lip's own skin in depth after the lower lip: %.3f mm free, %.3f held; the lower lip's face from "
              "the frame %.3f free, %.3f held (jaw free), %.3f held whole\n",
              moved_free / n, moved_held / n, lower_free / n, lower_held / n, lower_whole / n);
  EXPECT_LT(moved_held, 0.75 * moved_free);
  // Without the jaw's skin freed (held whole) the lower lip's face is held off the frame.
  EXPECT_LT(lower_held - lower_free, 0.3 * (lower_whole - lower_free));
  // A bad hold_free_mm or a shape the kit lacks is refused; no shape frees nothing (the whole area held).
  RefineOptions bad;
  bad.hold_free_mm = -1;
  EXPECT_THROW(RefineSolver(db, kit, bad), InvalidInput);
  RefineOptions misspelt;
  misspelt.hold_free_shape = "jawOpn";
  EXPECT_THROW(RefineSolver(db, kit, misspelt), InvalidInput);
  RefineOptions none;
  none.hold_free_shape = "";
  const RefineSolver sn(db, kit, none);
  const Eigen::RowVectorXd q = test.portraits.row(0);
  const Eigen::VectorXd w0 = Eigen::VectorXd::Constant(db.weight_names.size(), 0.1);
  EXPECT_EQ(sn.solve(q, all, {}, {}, FaceHold{first, {w0}}).expression, sw.solve(q, all, {}, {}, FaceHold{first, {w0}}).expression);
  // FaceHold::scale: 1 for every point is no scale; 0 for every point is no hold; a bad one is refused.
  const std::vector<double> ones(first.size(), 1.0), zeros(first.size(), 0.0);
  EXPECT_EQ(s.solve(q, all, {}, {}, FaceHold{first, {w0}, ones}).expression, s.solve(q, all, {}, {}, FaceHold{first, {w0}}).expression);
  EXPECT_EQ(s.solve(q, all, {}, {}, FaceHold{first, {w0}, zeros}).expression, s.solve(q, all).expression);
  EXPECT_THROW(s.solve(q, all, {}, {}, FaceHold{first, {w0}, {1.0}}), InvalidInput);
  std::vector<double> neg = ones;
  neg[0] = -1;
  EXPECT_THROW(s.solve(q, all, {}, {}, FaceHold{first, {w0}, neg}), InvalidInput);
}
