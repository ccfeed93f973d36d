// Probes: deliberate one-region edits from the neutral do what a user means (docs/ACCURACY.md).
#include <algorithm>

#include "default_data.h"

#include <Eigen/QR>
#include "mien/core/errors.h"
#include "mien/database/database.h"
#include "mien/eval/probes.h"
#include "mien/poser/handles.h"
#include "mien/propagation/propagation.h"
#include "mien/refine/refine.h"

using namespace mien;
using namespace mien::test;

namespace {
// The right eye's upper and lower lid points, inner to outer (eye_right_upper_1..4, lower_1..4).
void right_lid_points(const Layout& L, std::vector<int>& upper, std::vector<int>& lower) {
  upper.clear(), lower.clear();
  for (int k = 1; k <= 4; ++k)
    for (int i = 0; i < L.size(); ++i) {
      if (L.points[i].name == "eye_right_upper_" + std::to_string(k)) upper.push_back(i);
      if (L.points[i].name == "eye_right_lower_" + std::to_string(k)) lower.push_back(i);
    }
}

// The layout's point of that name; -1 (and a test failure) if there is none.
int point_named(const Layout& L, const std::string& name) {
  const auto i = L.index_of(name);
  if (!i) ADD_FAILURE() << "no point " << name;
  return i.value_or(-1);
}

}  // namespace

// The probes' shared setup: the database without apfel, a default probe by name, and a trial run as
// `mien probes` runs it (propagation or the dragged points alone, then the refine solver).
class ProbesTest : public ::testing::Test {
 protected:
  static const Database& db() { return db_without_apfel(); }
  /// The default probe of that name; a test failure (and an unnamed probe) if there is none.
  static Probe probe(const std::string& name) {
    for (const Probe& p : default_probes(db().portrait_layout, default_kit()))
      if (p.name == name) return p;
    ADD_FAILURE() << "no probe " << name;
    return {};
  }
  /// A trial's edit: `prop` when it has propagation on, else the dragged points alone.
  static ProbeEdit edit(const PropagationModel& prop) {
    return [&prop](const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to, const std::vector<int>& moved, bool on) {
      return on ? prop.propagate(from, to, moved) : move_points(from, to, moved);
    };
  }
  /// A trial's solve; without pass_predicted the points propagation moved are not passed on.
  static ProbeSolve solve(const RefineSolver& solver, bool pass_predicted = true) {
    return [&solver, pass_predicted](const Eigen::RowVectorXd& q, const std::vector<int>& placed,
                                     const std::vector<int>& stale, const std::vector<int>& predicted) {
      return Eigen::VectorXd(
          solver.solve(q, placed, stale, pass_predicted ? predicted : std::vector<int>{}).expression.transpose());
    };
  }
  /// One probe from the neutral portrait.
  static ProbeTrial from_neutral(const std::string& name, const PropagationModel& prop, bool propagation,
                                 const RefineOptions& ro = {}, bool pass_predicted = true) {
    const Probe p = probe(name);
    if (p.name.empty()) return {};
    const RefineSolver solver(db(), default_kit(), ro);
    return run_probe(p, db(), solver.portrait_basis(), db().neutral_portrait, db().neutral_portrait,
                     Eigen::VectorXd::Zero(solver.portrait_basis().cols()), propagation, edit(prop),
                     solve(solver, pass_predicted));
  }
  /// One probe, propagation off, from a start posed by the kit (the rest portrait plus the weights `pose`).
  static ProbeTrial from_pose(const std::string& name, const std::vector<std::pair<std::string, double>>& pose,
                              const RefineOptions& ro = {}) {
    const Probe p = probe(name);
    if (p.name.empty()) return {};
    const RefineSolver solver(db(), default_kit(), ro);
    const auto& names = db().weight_names;
    Eigen::VectorXd w0 = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
    for (const auto& [n, v] : pose) {
      const auto it = std::find(names.begin(), names.end(), n);
      if (it == names.end()) ADD_FAILURE() << "no shape " << n;
      else w0(it - names.begin()) = v;
    }
    return run_probe(p, db(), solver.portrait_basis(), db().neutral_portrait, solver.portrait_of_weights(w0), w0, false,
                     edit(db().propagation), solve(solver));
  }
};

// With 3 components per leaf (the paper's), the lip leaf turned corners pulled in into the data's
// "O" (jawOpen 0.74), and lips pressed into a frown with the corners moved (mouthPress 0.30 of
// 0.42); the right corner's lift came out at 0.21 of 0.27. With kLeafComponents each does what
// was meant: the intended shape at least 0.9 of the linear model's share, the other side at most
// half of it, unrelated regions at most 0.15.
TEST_F(ProbesTest, WithPropagationPuckerPressAndACornerLiftDoWhatWasMeant) {
  MIEN_REQUIRE_DATA();
  const PropagationModel& prop = db_without_apfel().propagation;
  // (lips_pressed passed here until its drag followed the kit's rolls; with propagation on that press
  // fell short unless the prediction weighed less, until Session 16's relative lower lip:
  // WithPropagationLipsPressedAlongTheRollsArePressed.)
  for (const char* name : {"pucker", "corner_up_R", "corner_up_L", "lid_down_L", "jaw_open"}) {
    const ProbeTrial t = from_neutral(name, prop, true);
    EXPECT_TRUE(t.ok) << name << ": share " << t.share << ", moved " << t.moved << ", other " << t.other
                      << ", unrelated " << t.unrelated << " " << t.unrelated_name;
  }
}

// A pucker with propagation off: the four corners pulled 6 mm in, the rest of the lips left. The kit's
// mouthPucker at its bound reaches 4.6–5.2 mm and lifts the corners 2.2 mm; the rest was met with
// jawOpen + mouthClose (0.28 beside 0.24), which cancel on the lips, draw the corners 0.6 mm in and
// drop the chin the portrait does not draw. Held apart where the placed points do not see the pair
// (RefineOptions::unseen_pairs), the pucker is a pucker with the jaw shut.
TEST_F(ProbesTest, WithPropagationOffAPuckerDoesNotDropTheJawBehindClosedLips) {
  MIEN_REQUIRE_DATA();
  const PropagationModel& prop = db().propagation;
  const ProbeTrial t = from_neutral("pucker", prop, false);
  EXPECT_TRUE(t.ok) << "share " << t.share << ", moved " << t.moved << ", unrelated " << t.unrelated << " "
                    << t.unrelated_name;
  RefineOptions free_pair;
  free_pair.unseen_weight = 0;
  const ProbeTrial before = from_neutral("pucker", prop, false, free_pair);
  EXPECT_GT(before.unrelated, 0.15) << "without the term the jaw should drop (" << before.unrelated_name << ")";
  EXPECT_EQ(before.unrelated_name, "jawOpen");
  EXPECT_LT(t.unrelated, before.unrelated - 0.05);
}

// A mouth corner pulled 4 mm down with propagation on (the hierarchy): the lip leaf guesses the upper lip
// beside the corner 1-3 mm lower, and that guess saw the jaw's pair (jawOpen with mouthClose: the lips
// closing over a dropped jaw, a little motion on every lip point) by its share and freed it, so the
// guess's residuals were met by dropping the jaw behind closed lips (jawOpen +0.15-0.21 on 4 of 20
// held-out frames each side). Predicted points now count a quarter toward seeing that pair
// (RefineOptions::unseen_jaw_predicted; docs/ACCURACY.md, probes' twenty-fourth round): on the same 20
// frames no corner pulled down drops the jaw, and each still frowns as far as the kit needs.
TEST_F(ProbesTest, WithPropagationACornerPulledDownDoesNotDropTheJaw) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  RefineOptions full;
  full.unseen_jaw_predicted = 1;  // Session 20's rule: a predicted point sees the pair as a placed one does
  const RefineSolver now(db, default_kit()), before(db, default_kit(), full);
  const std::vector<Probe> probes = {probe("corner_down_L"), probe("corner_down_R")};
  ProbeOptions po;
  po.frames = 20;
  const MotionFrames held = default_frames().select_take(3, true);
  const auto rows_now = run_probes(probes, db, default_kit(), held, po, edit(db.propagation), solve(now));
  const auto rows_before = run_probes(probes, db, default_kit(), held, po, edit(db.propagation), solve(before));
  int leaks_now = 0, leaks_before = 0, ok_now = 0, ok_before = 0;
  for (size_t k = 0; k < rows_now.size(); ++k) {
    if (!rows_now[k].propagation) continue;
    leaks_now += rows_now[k].failed_leak, leaks_before += rows_before[k].failed_leak;
    ok_now += rows_now[k].frames_ok, ok_before += rows_before[k].frames_ok;
    for (const auto& [g, n] : rows_now[k].leak_groups) EXPECT_NE(g, "jaw") << rows_now[k].probe << ": " << n << " trials";
  }
  std::printf("corner_down on, held out: jaw-pair leaks %d -> %d, trials passing %d -> %d\n", leaks_before, leaks_now,
              ok_before, ok_now);
  EXPECT_GT(leaks_before, 0) << "with predicted points seeing the pair in full the jaw drops (docs/ACCURACY.md)";
  EXPECT_EQ(leaks_now, 0);
  EXPECT_GT(ok_now, ok_before);
}

// With propagation on, the lip leaf predicts the rest of the mouth from the pressed outer lines (the
// inner corners 1.5 mm up, the inner upper line down), a mouth the kit's rolls do not draw with the
// press; fitted in full (the default), that guess is read as a puffed, wider mouth (cheekPuff +0.22,
// mouthStretch +0.14, jawOpen + mouthClose) beside too little roll (0.26 of a 0.35 share). Weighed
// as a guess (RefineOptions::predicted_weight 0.1, not the default: docs/ACCURACY.md, probes' tenth
// round) the press is a press.
// Lips pressed along the kit's rolls, propagation on (the hierarchy): with the lower lip's rest predicted
// from the data's mean (its open mouths) and that prediction fitted in full, the press fell short (0.28 of
// 0.35); predicted as a displacement from the start (PropagationOptions::relative_leaves, Session 16) it is
// met in full, as it was with the prediction weighing less.
TEST_F(ProbesTest, WithPropagationLipsPressedAlongTheRollsArePressed) {
  MIEN_REQUIRE_DATA();
  const PropagationModel& prop = db().propagation;
  const ProbeTrial full = from_neutral("lips_pressed", prop, true);
  EXPECT_TRUE(full.ok) << "share " << full.share << ", moved " << full.moved << ", other " << full.other
                       << ", unrelated " << full.unrelated << " " << full.unrelated_name;
  PropagationModel absolute = prop;
  absolute.options.relative_leaves.clear();
  const ProbeTrial before = from_neutral("lips_pressed", absolute, true);
  EXPECT_LT(before.moved, 0.9 * before.share) << "predicted from the data's mean, the press falls short";
  EXPECT_GT(full.moved, before.moved + 0.03);
  RefineOptions guess;
  guess.predicted_weight = 0.1;
  const ProbeTrial t = from_neutral("lips_pressed", absolute, true, guess);
  EXPECT_TRUE(t.ok) << "with the prediction weighing less: share " << t.share << ", moved " << t.moved;
}

// With propagation off a corner dragged 4 mm up leaves the rest of its lip where it was. Counted
// as evidence (weight 1), those points made the solve meet the drag by trading frown, stretch and
// dimple (mouthSmile 0.22 of a 0.27 share, 0.245 with the frown it released); weighed as stale
// (RefineOptions::stale_weight) the corner lift is a one-sided smile, on either side.
TEST_F(ProbesTest, WithPropagationOffACornerLiftIsASmileOnThatSide) {
  MIEN_REQUIRE_DATA();
  const PropagationModel& prop = db_without_apfel().propagation;
  RefineOptions counted;
  counted.stale_weight = 1.0;
  for (const char* name : {"corner_up_L", "corner_up_R"}) {
    const ProbeTrial t = from_neutral(name, prop, false);
    EXPECT_TRUE(t.ok) << name << ": share " << t.share << ", moved " << t.moved << ", other " << t.other
                      << ", unrelated " << t.unrelated << " " << t.unrelated_name;
    const ProbeTrial before = from_neutral(name, prop, false, counted);
    EXPECT_GT(t.moved, before.moved + 0.01) << name;
    // (Counted with the frown it released (ProbeTrial::moved) that trade lifts the corner nearly as far,
    // but the smile itself falls short.)
    EXPECT_GT(t.moved_own, before.moved_own + 0.01) << name;
    EXPECT_LT(before.moved_own, 0.9 * before.share)
        << name << ": the stale points counted in full should leave the smile short (" << before.moved_own << ")";
  }
}

// With propagation on, a lid dragged onto the lower lid moves the eye's corners down as the data's
// blinks do; taken as evidence for the gaze's local prior, those predicted corners found frames
// looking down (eyeLookDown 0.29), and the right eye closed only to eyeBlink 0.82. The predicted
// points say nothing the dragged ones do not: left out, the gaze prior comes from the other eye
// (gaze is conjugate) and each lid closes its own eye.
TEST_F(ProbesTest, WithPropagationALidDraggedShutClosesThatEye) {
  MIEN_REQUIRE_DATA();
  const PropagationModel& prop = db_without_apfel().propagation;
  for (const char* name : {"lid_down_L", "lid_down_R"}) {
    const ProbeTrial t = from_neutral(name, prop, true);
    EXPECT_TRUE(t.ok) << name << ": share " << t.share << ", moved " << t.moved << ", other " << t.other
                      << ", unrelated " << t.unrelated << " " << t.unrelated_name;
    const ProbeTrial before = from_neutral(name, prop, true, {}, false);
    EXPECT_GT(t.moved, before.moved) << name;
  }
  const ProbeTrial r = from_neutral("lid_down_R", prop, true, {}, false);
  EXPECT_FALSE(r.ok) << "with the predicted corners as evidence the right lid should fall short (moved " << r.moved << ")";
}

TEST_F(ProbesTest, PropagatedPointsAreThoseMovedButNotPlaced) {
  Eigen::RowVectorXd a = Eigen::RowVectorXd::Zero(8), b = a;
  b(2) = 0.1;   // point 1 moved
  b(5) = -0.2;  // point 2 moved
  b(7) = 1e-12; // point 3: not measurably
  EXPECT_EQ(propagated_points(a, b, {2}), std::vector<int>({1}));
  EXPECT_EQ(propagated_points(a, b, {}), std::vector<int>({1, 2}));
  EXPECT_THROW(propagated_points(a, Eigen::RowVectorXd::Zero(6), {}), InvalidInput);
}

TEST_F(ProbesTest, EarlierPredictionsStayUntilMovedOrPlaced) {
  Eigen::RowVectorXd a = Eigen::RowVectorXd::Zero(10), b = a;
  b(2) = 0.1;  // point 1 moved by this drag's propagation
  b(6) = 0.3;  // point 3: the drag's own point (placed)
  b(8) = 0.2;  // point 4: predicted before, moved again now (still predicted, where it is now)
  // Point 0 was predicted by an earlier drag and left alone: still predicted. Point 2 was
  // predicted and is now placed: no longer. Point 3 placed: never.
  EXPECT_EQ(predicted_after_drag(a, b, {2, 3}, {0, 2, 4}), std::vector<int>({0, 1, 4}));
  // An earlier prediction this drag moved by 1e-12 (not measurably, yet not where it was put) is dropped.
  b(1) = 1e-12;
  EXPECT_EQ(predicted_after_drag(a, b, {3}, {0}), std::vector<int>({1, 4}));
  EXPECT_EQ(predicted_after_drag(a, b, {3}, {}), std::vector<int>({1, 4}));
  EXPECT_THROW(predicted_after_drag(a, b, {}, {5}), InvalidInput);
}

// Issue 9: a user closing the right eye point by point with propagation on (Symmetric off): each
// upper-lid point dragged, one after another, onto the lower lid's neutral height below it, the
// placed points pinned and what propagation moved kept as predicted (predicted_after_drag), as
// the studio does. Without the captured extent the eye leaf met the pinned lid with coefficients
// far past the data and raised the unpinned lower lid 4–5 mm, and the eye closed less
// (eyeBlinkRight 0.92 in the studio).
TEST_F(ProbesTest, WithPropagationAnEyeClosedPointByPointClosesThatEye) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const RefineSolver solver(db, default_kit());
  const Layout& L = db.portrait_layout;
  const std::vector<std::string>& names = db.weight_names;
  const Probe lid = probe("lid_down_R");
  ASSERT_EQ(lid.points.size(), 4u);
  auto index = [&](const std::string& n) { return static_cast<int>(std::find(names.begin(), names.end(), n) - names.begin()); };
  const int blink = index(lid.intended[0]), blink_other = index(lid.other[0]);
  ASSERT_LT(blink, static_cast<int>(names.size()));
  ASSERT_LT(blink_other, static_cast<int>(names.size()));
  std::vector<int> upper, lower;
  right_lid_points(L, upper, lower);
  ASSERT_EQ(upper.size(), 4u);
  ASSERT_EQ(lower.size(), 4u);
  const Eigen::RowVectorXd& neutral = db.neutral_portrait;
  struct Outcome {
    double blink = 0, other = 0, rise_mm = 0;
  };
  auto close_point_by_point = [&](bool bounded) {
    PropagationModel prop = db.propagation;
    prop.options.bounded = bounded;
    Eigen::RowVectorXd cur = neutral;
    std::vector<int> placed, predicted;
    for (int k = 0; k < 4; ++k) {
      Eigen::RowVectorXd to = cur;
      to(2 * upper[k] + 1) = neutral(2 * lower[k] + 1);
      const Eigen::RowVectorXd before = cur;
      cur = prop.propagate(cur, to, {upper[k]}, placed);
      placed.push_back(upper[k]);
      std::sort(placed.begin(), placed.end());
      predicted = predicted_after_drag(before, cur, placed, predicted);
    }
    EXPECT_EQ(predicted.size(), 6u) << "the lower lid and the corners";
    const Eigen::VectorXd w = solver.solve(cur, placed, {}, predicted).expression.transpose();
    Outcome o{w(blink), w(blink_other), 0};
    for (int p : lower) o.rise_mm = std::max(o.rise_mm, 10 * (cur(2 * p + 1) - neutral(2 * p + 1)));
    return o;
  };
  const Outcome b = close_point_by_point(true), u = close_point_by_point(false);
  std::printf("eye closed point by point: %s %.3f (other %.3f), lower lid up %.2f mm; unbounded %.3f (%.3f), %.2f mm\n",
              lid.intended[0].c_str(), b.blink, b.other, b.rise_mm, u.blink, u.other, u.rise_mm);
  EXPECT_GE(b.blink, 0.95) << "the lid dragged onto the lower lid closes the eye";
  EXPECT_LT(b.other, 0.15) << "the other eye stays open";
  EXPECT_LT(b.rise_mm, 2.0);
  EXPECT_GT(u.rise_mm, b.rise_mm + 1.0) << "unbounded, the lower lid rose (the test can fail)";
}

// A corner pulled 4 mm straight out: the kit's mouthStretch moves it out and 3 mm down per 6.6 mm,
// and the corner raiser and depressor of one side (mouthSmile 7 mm out + 10.5 up, mouthFrown
// 1.9 out + 4.6 down) together move it out with no vertical motion. Free to co-activate, the solve
// met the drag by smiling and frowning at once beside too little stretch (0.41/0.38 of a 0.52 share
// with propagation on). Antagonists that do not work together in an edit (RefineOptions::antagonists)
// give a stretch on either side, propagation on or off; without them propagation on falls short.
TEST_F(ProbesTest, ACornerPulledOutStretchesWithoutSmilingAndFrowningAtOnce) {
  MIEN_REQUIRE_DATA();
  const PropagationModel& prop = db_without_apfel().propagation;
  RefineOptions free_antagonists;
  free_antagonists.antagonist_weight = 0;
  for (const char* name : {"corner_out_L", "corner_out_R"}) {
    for (bool on : {false, true}) {
      const ProbeTrial t = from_neutral(name, prop, on);
      EXPECT_TRUE(t.ok) << name << (on ? " on" : " off") << ": share " << t.share << ", moved " << t.moved << ", other "
                        << t.other << ", unrelated " << t.unrelated << " " << t.unrelated_name;
    }
    const ProbeTrial before = from_neutral(name, prop, true, free_antagonists);
    EXPECT_FALSE(before.ok) << name << ": with smile and frown free to co-activate the stretch should fall short (moved "
                            << before.moved << " of " << before.share << ")";
  }
}

// The same mechanism on the solved weights: with propagation off, the corners pulled out (one side)
// or in (pucker, both) were met by antagonists working together (mouthSmile with mouthFrown on the
// pulled side, mouthLeft with mouthRight: a shift both ways is a narrowing). With the antagonists
// held apart the smaller of each pair is at most 0.08 and at most half the largest co-activation
// without them (weight 0), where some pair co-activates by more than 0.1.
TEST_F(ProbesTest, AnEditDoesNotCoActivateAntagonists) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const Layout& L = db.portrait_layout;
  const std::vector<std::string>& names = db.weight_names;
  auto at = [&](const std::string& n) { return static_cast<int>(std::find(names.begin(), names.end(), n) - names.begin()); };
  RefineOptions free_antagonists;
  free_antagonists.antagonist_weight = 0;
  const RefineSolver held(db, default_kit()), unheld(db, default_kit(), free_antagonists);
  const std::vector<std::pair<std::string, std::string>> pairs = {
      {"mouthSmile_L", "mouthFrown_L"}, {"mouthSmile_R", "mouthFrown_R"}, {"mouthLeft", "mouthRight"}};
  for (const char* name : {"corner_out_L", "corner_out_R", "pucker"}) {
    const Probe p = probe(name);
    const Eigen::RowVectorXd target = probe_target(p, L, db.neutral_portrait);
    const Eigen::RowVectorXd edited = move_points(db.neutral_portrait, target, p.points);
    const std::vector<int> stale = stale_points(L, p.points);
    const Eigen::VectorXd wh = held.solve(edited, p.points, stale).expression.transpose();
    const Eigen::VectorXd wf = unheld.solve(edited, p.points, stale).expression.transpose();
    double most_held = 0, most_free = 0;
    for (const auto& [a, b] : pairs) {
      ASSERT_LT(at(a), static_cast<int>(names.size()));
      ASSERT_LT(at(b), static_cast<int>(names.size()));
      EXPECT_LE(std::min(wh(at(a)), wh(at(b))), 0.08) << p.name << ": " << a << " " << wh(at(a)) << ", " << b << " " << wh(at(b));
      most_held = std::max(most_held, std::min(wh(at(a)), wh(at(b))));
      most_free = std::max(most_free, std::min(wf(at(a)), wf(at(b))));
    }
    std::printf("%s: largest antagonist co-activation %.3f (free %.3f)\n", p.name.c_str(), most_held, most_free);
    EXPECT_GT(most_free, 0.1) << p.name << ": free, some antagonist pair should co-activate (the test can fail)";
    EXPECT_LE(most_held, 0.5 * most_free) << p.name;
  }
}

// Symmetric on, propagation on: both upper lids dragged onto the lower lids, point by point (each
// right-lid point and its mirror moved together, as the studio's Symmetric moves them) or in one
// drag. The placed upper lids and what propagation moved (predicted_after_drag, as the studio
// keeps it) leave neither eye with a point to take the gaze's local prior from, nor the mirror
// eye: the fallback must not find frames looking down, as the predicted corners of a lid dragged
// shut did (WithPropagationALidDraggedShutClosesThatEye). A symmetric blink closes both eyes and
// looks straight ahead.
TEST_F(ProbesTest, WithSymmetricAndPropagationBothLidsDraggedShutBlinkWithoutLookingDown) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const RefineSolver solver(db, default_kit());
  const Layout& L = db.portrait_layout;
  const std::vector<std::string>& names = db.weight_names;
  auto index = [&](const std::string& n) {
    const int i = static_cast<int>(std::find(names.begin(), names.end(), n) - names.begin());
    EXPECT_LT(i, static_cast<int>(names.size())) << n;
    return i;
  };
  const int blink_l = index("eyeBlink_L"), blink_r = index("eyeBlink_R");
  const int down_l = index("eyeLookDown_L"), down_r = index("eyeLookDown_R");
  if (::testing::Test::HasFailure()) return;
  std::vector<int> upper, lower;
  right_lid_points(L, upper, lower);
  ASSERT_EQ(upper.size(), 4u);
  ASSERT_EQ(lower.size(), 4u);
  for (int i : upper) ASSERT_GE(L.points[i].mirror, 0);
  for (int i : lower) ASSERT_GE(L.points[i].mirror, 0);
  const Eigen::RowVectorXd& neutral = db.neutral_portrait;
  const PropagationModel& prop = db.propagation;
  std::vector<char> eye(L.size(), 0);
  for (const char* r : {"left_eye", "right_eye"})
    for (int i : L.in_region(r)) eye[i] = 1;
  for (bool one_drag : {false, true}) {
    Eigen::RowVectorXd cur = neutral;
    std::vector<int> placed, predicted;
    auto drag = [&](const std::vector<int>& ks) {
      Eigen::RowVectorXd to = cur;
      std::vector<int> moved;
      for (int k : ks) {
        // The right lid's point onto the lower lid's neutral height below it; Symmetric moves its
        // mirror by the same vertical delta.
        const double dy = neutral(2 * lower[k] + 1) - cur(2 * upper[k] + 1);
        const int m = L.points[upper[k]].mirror;
        to(2 * upper[k] + 1) += dy;
        to(2 * m + 1) += dy;
        moved.push_back(upper[k]);
        moved.push_back(m);
      }
      std::sort(moved.begin(), moved.end());
      std::vector<int> pinned;
      for (int p : placed)
        if (!std::binary_search(moved.begin(), moved.end(), p)) pinned.push_back(p);
      const Eigen::RowVectorXd before = cur;
      cur = prop.propagate(cur, to, moved, pinned);
      placed.insert(placed.end(), moved.begin(), moved.end());
      std::sort(placed.begin(), placed.end());
      placed.erase(std::unique(placed.begin(), placed.end()), placed.end());
      predicted = predicted_after_drag(before, cur, placed, predicted);
    };
    if (one_drag)
      drag({0, 1, 2, 3});
    else
      for (int k = 0; k < 4; ++k) drag({k});
    // Both eyes are placed or predicted: the case the gaze's fallback handles.
    int eye_free = 0, eye_total = 0;
    for (int i = 0; i < L.size(); ++i)
      if (eye[i]) {
        ++eye_total;
        if (!std::binary_search(placed.begin(), placed.end(), i) && !std::binary_search(predicted.begin(), predicted.end(), i))
          ++eye_free;
      }
    const Eigen::VectorXd w = solver.solve(cur, placed, {}, predicted).expression.transpose();
    std::printf("both lids shut (%s): %zu placed, %zu predicted, %d of %d eye points free; eyeBlink L %.3f R %.3f, "
                "eyeLookDown L %.3f R %.3f\n",
                one_drag ? "one drag" : "point by point", placed.size(), predicted.size(), eye_free, eye_total,
                w(blink_l), w(blink_r), w(down_l), w(down_r));
    EXPECT_LT(eye_free, 4) << "the case under test: too few eye points left for the gaze's prior";
    EXPECT_GT(w(blink_l), 0.85);
    EXPECT_GT(w(blink_r), 0.85);
    EXPECT_LT(w(down_l), 0.1);
    EXPECT_LT(w(down_r), 0.1);
  }
}

// The eighth round's lips_pressed moved every outer lip point 2 mm toward the contact line, which no
// combination of the kit's press and roll shapes draws (the lines meet at the corners: the rolls close
// the centre twice as far as the ends), so the solve fell short of a share it could not fit (0.29 of
// 0.42) however well it did. The probe now drags along the kit's rolls, 2 mm at each lip's centre:
// the intended shapes fit it to 0.05 mm, the uniform drag leaves over 0.5 mm, and with propagation off
// the solve does what was meant.
TEST_F(ProbesTest, LipsPressedAsksForWhatTheKitsRollsDraw) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const Layout& L = db.portrait_layout;
  const RefineSolver solver(db, default_kit());
  const Eigen::MatrixXd& Bp = solver.portrait_basis();
  const Probe press = probe("lips_pressed");
  ASSERT_EQ(press.name, "lips_pressed");
  const Eigen::RowVectorXd t = probe_target(press, L, db.neutral_portrait);
  // Least squares of the intended shapes on the moved points (unbounded: a lower bound on the
  // share's own residual).
  const auto& names = db.weight_names;
  auto residual_mm = [&](const Eigen::RowVectorXd& target) {
    Eigen::MatrixXd A(2 * press.points.size(), press.intended.size());
    Eigen::VectorXd b(A.rows());
    for (size_t k = 0; k < press.points.size(); ++k)
      for (int c = 0; c < 2; ++c) {
        const int row = 2 * press.points[k] + c;
        b(2 * k + c) = target(row) - db.neutral_portrait(row);
        for (size_t j = 0; j < press.intended.size(); ++j)
          A(2 * k + c, j) = Bp(row, std::find(names.begin(), names.end(), press.intended[j]) - names.begin());
      }
    const Eigen::VectorXd x = A.colPivHouseholderQr().solve(b);
    return 10 * (A * x - b).cwiseAbs().maxCoeff();
  };
  double centre = 0;
  for (size_t k = 0; k < press.points.size(); ++k) {
    const int i = press.points[k];
    const double dy = t(2 * i + 1) - db.neutral_portrait(2 * i + 1);
    EXPECT_LT(dy * (L.points[i].region == "upper_lip" ? 1 : -1), 0) << L.points[i].name << ": toward the contact line";
    centre = std::max(centre, std::abs(dy));
  }
  EXPECT_NEAR(centre, 0.2, 1e-9);
  // (not 0: each roll also moves the other lip's line a little)
  EXPECT_LT(residual_mm(t), 0.05);
  Eigen::RowVectorXd uniform = db.neutral_portrait;
  for (int i : press.points) uniform(2 * i + 1) += L.points[i].region == "upper_lip" ? -0.2 : 0.2;
  EXPECT_GT(residual_mm(uniform), 0.5);
  const ProbeTrial off = from_neutral("lips_pressed", db.propagation, false);
  EXPECT_TRUE(off.ok) << "share " << off.share << ", moved " << off.moved << ", other " << off.other << ", unrelated "
                      << off.unrelated << " " << off.unrelated_name;
}

// The failure table counts every failing held-out trial under at least one kind, each kind at most
// once per trial, and the leaks by group add up to the leaking trials.
TEST_F(ProbesTest, FailingTrialsAreCountedByKind) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const RefineSolver solver(db, default_kit());
  const std::vector<Probe> probes = {probe("brow_down_L"), probe("pucker")};
  ProbeOptions po;
  po.frames = 6;
  const auto rows =
      run_probes(probes, db, default_kit(), default_frames().select_take(3, true), po, edit(db.propagation), solve(solver));
  ASSERT_EQ(rows.size(), 4u) << "two probes, propagation on and off";
  int failing = 0;
  for (const ProbeRow& r : rows) {
    const int f = r.frames - r.frames_ok;
    failing += f;
    EXPECT_LE(std::max({r.failed_weak, r.failed_other, r.failed_leak}), f) << r.probe;
    EXPECT_GE(r.failed_weak + r.failed_other + r.failed_leak, f) << r.probe;
    int g = 0, s = 0;
    for (const auto& [name, n] : r.leak_groups) g += n;
    for (const auto& [name, n] : r.leak_shapes) s += n;
    EXPECT_EQ(g, r.failed_leak) << r.probe;
    EXPECT_EQ(s, r.failed_leak) << r.probe;
    // The failing trials themselves (mien probes --failures): one per failing trial, none that passes.
    EXPECT_EQ(static_cast<int>(r.failed.size()), f) << r.probe;
    for (const auto& [frame, t] : r.failed) EXPECT_FALSE(t.ok) << r.probe << " frame " << frame;
  }
  EXPECT_GT(failing, 0) << "brow_down_L fails on most held-out frames (docs/ACCURACY.md): nothing was counted";
  const std::string trials = probe_failed_trials_markdown(rows);
  EXPECT_EQ(std::count(trials.begin(), trials.end(), '\n'), failing + 2) << "a header, a rule and a line per failing trial\n"
                                                                         << trials;
  const std::string md = probe_failures_markdown(rows);
  EXPECT_NE(md.find("| **all** | | " + std::to_string(rows[0].frames + rows[1].frames + rows[2].frames + rows[3].frames) +
                    " | " + std::to_string(failing) + " |"),
            std::string::npos)
      << md;
}


// The share (linear_share) holds every shape but the intended ones at the start's weights, so from a
// smiling corner or a raised brow it asks the depressor to work against a raiser still on. A drag
// down from there is met by releasing the raiser as well (mouthSmile_L 0.15 → 0, browInnerUp_L and
// browOuterUp_L let go): scored by the depressor's own rise it fell short (the held-out frames'
// corner_down and brow_down failures, docs/ACCURACY.md, probes' ninth round, later); counted with the
// release, in the depressor's units on the moved points, it does what was meant.
TEST_F(ProbesTest, ADragDownFromARaisedPartCountsTheRaiseReleased) {
  MIEN_REQUIRE_DATA();
  const std::vector<std::pair<std::string, std::vector<std::pair<std::string, double>>>> cases = {
      {"corner_down_L", {{"mouthSmile_L", 0.15}, {"mouthSmile_R", 0.15}}},
      {"brow_down_L", {{"browInnerUp_L", 0.2}, {"browInnerUp_R", 0.2}, {"browOuterUp_L", 0.1}, {"browOuterUp_R", 0.1}}}};
  for (const auto& [name, pose] : cases) {
    const ProbeTrial t = from_pose(name, pose);
    std::printf("%s from a raised pose: share %.3f, moved %.3f (own %.3f), other %.3f\n", name.c_str(), t.share, t.moved,
                t.moved_own, t.other);
    EXPECT_LT(t.moved_own, 0.9 * t.share) << name << ": the depressor alone should fall short (" << t.moved_own << " of "
                                          << t.share << "), or the release is not what this tests";
    EXPECT_GT(t.moved, t.moved_own + 0.03) << name;
    EXPECT_TRUE(t.ok) << name << ": share " << t.share << ", moved " << t.moved << " (own " << t.moved_own << "), other "
                      << t.other << ", unrelated " << t.unrelated << " " << t.unrelated_name;
  }
  // From the neutral there is nothing to release: the score is the intended shape's own rise.
  const ProbeTrial n = from_pose("corner_down_L", {});
  EXPECT_NEAR(n.moved, n.moved_own, 0.01);
}

// A lid dragged down from a wide eye is met by letting the lid's raiser go (eyeWide, the levator) beside
// the blink: both lids' middle points dragged 85% of the way onto the lower lids with propagation off,
// from the neutral (whose placed eyes the solve reads wide-eyed from the data's frames nearest on them,
// eyeWide 0.31 / 0.27) and from a kit pose with eyeWide 0.3, are met by the blink with the raise let go
// (from the neutral blink +0.72 / +0.76, eyeWide to 0.00 / 0.07, the dragged points 1.6 mm from where they
// were put, of an 8.3 mm drag). Scored by the blink's own rise they fell short (0.76 of the share 0.91
// from the neutral, 1 of 20 held-out frames); counted with the release, in the blink's units on the
// dragged points (Probe::released, as brow_down counts a raise let go), the drag closes the eye, and the
// gaze stays (docs/ACCURACY.md, probes' nineteenth round).
TEST_F(ProbesTest, ALidDraggedDownFromAWideEyeCountsTheRaiseLetGo) {
  MIEN_REQUIRE_DATA();
  const std::vector<std::pair<std::string, std::vector<std::pair<std::string, double>>>> cases = {
      {"lids_85_sym", {}},
      {"lids_85_sym", {{"eyeWide_L", 0.3}, {"eyeWide_R", 0.3}}},
      {"lid_down_L", {{"eyeWide_L", 0.3}, {"eyeWide_R", 0.3}}}};
  for (const auto& [name, pose] : cases) {
    const ProbeTrial t = from_pose(name, pose);
    std::printf("%s from %s: share %.3f, moved %.3f (own %.3f), other %.3f, unrelated %.3f %s\n", name.c_str(),
                pose.empty() ? "the neutral" : "eyeWide 0.3", t.share, t.moved, t.moved_own, t.other, t.unrelated,
                t.unrelated_name.c_str());
    // Only where the release is the point (lids_85_sym); lid_down_L's blink alone is 0.893 of 0.9·share,
    // and a better blink there must not fail this test (review17).
    if (name == "lids_85_sym") {
      EXPECT_LT(t.moved_own, 0.9 * t.share) << name << ": the blink alone should fall short, or the release is not what this tests";
    }
    EXPECT_GT(t.moved, t.moved_own + 0.03) << name;
    EXPECT_LE(t.unrelated, 0.05) << name << ": the gaze stays (" << t.unrelated_name << ")";
    EXPECT_TRUE(t.ok) << name << ": share " << t.share << ", moved " << t.moved << " (own " << t.moved_own << "), other "
                      << t.other << ", unrelated " << t.unrelated << " " << t.unrelated_name;
  }
}

// The count goes both ways: an antagonist raised beside the intended shapes works against the drag and
// counts against it. A brow dragged up from the neutral was met by browDown_L +0.20 beside the raise
// (the fit uses its inward pull); browDown against browOuterUp as an antagonist
// (RefineOptions::antagonists) keeps most of it out, and the brow's net raise is higher.
TEST_F(ProbesTest, ABrowRaisedDoesNotLowerItWithBrowDown) {
  MIEN_REQUIRE_DATA();
  RefineOptions mouth_only;
  mouth_only.antagonists = {{"mouthSmile", "mouthFrown"}, {"mouthLeft", "mouthRight"}};
  for (const char* name : {"brow_up_L", "brow_up_R"}) {
    const ProbeTrial held = from_pose(name, {}), free = from_pose(name, {}, mouth_only);
    std::printf("%s: moved %.3f (own %.3f); without the brow pairs %.3f (own %.3f)\n", name, held.moved, held.moved_own,
                free.moved, free.moved_own);
    EXPECT_LT(free.moved, free.moved_own - 0.01) << name << ": browDown should co-activate without the brow pairs";
    // browDown is paired with browOuterUp only (browInnerUp works with it in the worried brow,
    // refine.h), so a trace of it stays beside the inner raise: 0.006 here, 0.023 unpaired.
    EXPECT_NEAR(held.moved, held.moved_own, 0.01) << name;
    EXPECT_GT(held.moved, free.moved + 0.005) << name;
  }
}

// Lips pressed from a funnelled mouth (lips turned out, the jaw open: the held-out frames where the press
// fell short carry jawOpen 0.4-0.9 with mouthFunnel 0.15-0.25). The rolls turn the lips in, the funnel and
// the pucker push them out, and the portrait tells those two apart poorly (a kit-posed funnel 0.3 solves
// to a pucker): the solve presses partly by letting them go (pucker -0.2 beside the rolls' +0.18). Scored
// by the rolls' own rise that fell short; the release moves the dragged lines toward the contact line as
// the rolls do, and counted in their units (Probe::released) the press is a press.
TEST_F(ProbesTest, LipsPressedFromAFunnelledMouthCountsTheLipsLetIn) {
  MIEN_REQUIRE_DATA();
  for (const auto& pose : std::vector<std::vector<std::pair<std::string, double>>>{
           {{"mouthFunnel", 0.3}, {"jawOpen", 0.6}}, {{"mouthFunnel", 0.3}, {"jawOpen", 0.8}}}) {
    const ProbeTrial t = from_pose("lips_pressed", pose);
    std::printf("lips_pressed from funnel %.2f, jawOpen %.2f: share %.3f, moved %.3f (own %.3f), unrelated %.3f %s\n",
                pose[0].second, pose[1].second, t.share, t.moved, t.moved_own, t.unrelated, t.unrelated_name.c_str());
    EXPECT_LT(t.moved_own, 0.9 * t.share) << "the rolls alone should fall short, or the release is not what this tests";
    EXPECT_GT(t.moved, t.moved_own + 0.1);
    EXPECT_TRUE(t.ok) << "share " << t.share << ", moved " << t.moved << " (own " << t.moved_own << "), unrelated "
                      << t.unrelated << " " << t.unrelated_name;
  }
}

// The studio's user drags one point at a time (issue 9), and `mien probes` scores those drags too: one
// brow point and one outer mouth corner on each side, and with Symmetric on both outer corners and
// both upper lids' middle points. Each target moves exactly the probe's points, as the studio moves
// them: the Symmetric pairs mirrored (x negated), the lids 85% of their gap, the brow point along the two
// raisers' joint motion there, so that the raisers at one equal weight draw it exactly (its linear
// share is that weight; a straight-up drag asked 0.56, the whole brow's 0.43, with one raiser below 0).
TEST_F(ProbesTest, TheStudiosOnePointDragsAreProbes) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const Layout& L = db.portrait_layout;
  const Eigen::RowVectorXd& p0 = db.neutral_portrait;
  const RefineSolver solver(db, default_kit());
  const Eigen::MatrixXd& Bp = solver.portrait_basis();
  const auto& names = db.weight_names;
  auto index = [&](const std::string& n) { return static_cast<int>(std::find(names.begin(), names.end(), n) - names.begin()); };
  const Eigen::VectorXd w0 = Eigen::VectorXd::Zero(Bp.cols());
  // The points a target moves (by more than 1e-9 cm: propagated_points).
  auto moved = [&](const Probe& p) { return propagated_points(p0, probe_target(p, L, p0), {}); };

  const Probe smile = probe("smile_sym");
  const int cl = point_named(L, "lip_outer_corner_left"), cr = point_named(L, "lip_outer_corner_right");
  ASSERT_EQ(moved(smile), (std::vector<int>{std::min(cl, cr), std::max(cl, cr)}));
  const Eigen::RowVectorXd ts = probe_target(smile, L, p0) - p0;
  EXPECT_NEAR(ts(2 * cl), 0.4, 1e-12);
  EXPECT_NEAR(ts(2 * cr), -ts(2 * cl), 1e-12) << "mirrored";
  EXPECT_NEAR(ts(2 * cr + 1), ts(2 * cl + 1), 1e-12);
  EXPECT_EQ(smile.unwanted, std::vector<std::string>{"mouthPucker"});

  const Probe lids = probe("lids_85_sym");
  const Eigen::RowVectorXd tl = probe_target(lids, L, p0);
  ASSERT_EQ(moved(lids).size(), 2u);
  for (const char* side : {"left", "right"}) {
    const int u = point_named(L, std::string("eye_") + side + "_upper_2"), l = point_named(L, std::string("eye_") + side + "_lower_2");
    EXPECT_NEAR(tl(2 * u + 1) - p0(2 * u + 1), 0.85 * (p0(2 * l + 1) - p0(2 * u + 1)), 1e-12) << side;
    EXPECT_EQ(tl(2 * u), p0(2 * u)) << side;
  }

  for (const char* side : {"L", "R"}) {
    const Probe b = probe(std::string("brow_point_up_") + side);
    ASSERT_EQ(b.points.size(), 1u);
    ASSERT_EQ(moved(b), b.points);
    const Eigen::RowVectorXd tb = probe_target(b, L, p0);
    EXPECT_NEAR(tb(2 * b.points[0] + 1) - p0(2 * b.points[0] + 1), 0.3, 1e-12) << "3 mm up";
    const double share = linear_share(b, Bp, p0, names, w0, tb);
    // The raisers at `share` each put the point on its target.
    Eigen::VectorXd w = w0;
    for (const auto& n : b.intended) w(index(n)) = share;
    const Eigen::RowVectorXd drawn = solver.portrait_of_weights(w);
    EXPECT_LT((drawn.segment<2>(2 * b.points[0]) - tb.segment<2>(2 * b.points[0])).norm(), 1e-4) << side << ": within 0.001 mm";
    EXPECT_GT(share, 0.2) << side;
    EXPECT_LT(share, 0.43) << side << ": no more than the whole brow's 3 mm asks";

    const Probe s = probe(std::string("smirk_") + side);
    ASSERT_EQ(s.points.size(), 1u) << "the outer corner only";
    EXPECT_EQ(L.points[s.points[0]].name, std::string("lip_outer_corner_") + (side[0] == 'L' ? "left" : "right"));
    EXPECT_EQ(moved(s), s.points);
  }
}

// One brow point dragged 3 mm up with propagation off (the other seven points left where they were) is
// that brow raised as far as the kit's raisers need, the other brow still: the edited weights are held
// by their own prior, not by their prior given the other brow's (RefineOptions::split_sides). Before,
// 0.19 / 0.17 of the share 0.28 (docs/ACCURACY.md, probes' eighteenth round).
TEST_F(ProbesTest, WithPropagationOffOneBrowPointDraggedUpRaisesThatBrowAlone) {
  MIEN_REQUIRE_DATA();
  const RefineSolver solver(db(), default_kit());
  const Eigen::RowVectorXd& p0 = db().neutral_portrait;
  const Eigen::VectorXd w0 = Eigen::VectorXd::Zero(solver.portrait_basis().cols());
  for (const char* side : {"L", "R"}) {
    const ProbeTrial t = run_probe(probe(std::string("brow_point_up_") + side), db(), solver.portrait_basis(), p0, p0, w0,
                                   false, edit(db().propagation), solve(solver));
    EXPECT_GE(t.moved, 0.9 * t.share) << side << ": share " << t.share;
    EXPECT_LT(t.other, 0.05) << side;
    EXPECT_LE(t.unrelated, 0.05) << side << ": " << t.unrelated_name;
    EXPECT_TRUE(t.ok) << side;
  }
}

// A user's report (docs/ACCURACY.md, probes' sixteenth round): the lower lip's middle point dragged 19.2 mm
// down. With propagation off the rest of the lower lip is stale and the corners and upper lip untouched;
// the jaw drops the corners 13 mm per unit, and the solve held them up with each side's smile beside the
// pucker, which together cancel sideways (mouthSmile 0.36 on each side). Held apart where the placed and
// predicted points do not see their joint motion (RefineOptions::unseen_pairs, with the smile and funnel's
// pairs), the drag opens the jaw and lowers the lip without a smile; with the pairs free (main's pairs
// before the nineteenth round) it smiles. (The corners are then held by the dimple beside the pucker,
// which the probe now counts, and fails on: docs/ACCURACY.md, probes' nineteenth round.)
TEST_F(ProbesTest, WithPropagationOffALowerLipPointDraggedDownDoesNotSmile) {
  MIEN_REQUIRE_DATA();
  // The pairs as they were measured: without the weights the drag does not reach held to a prior of their
  // own (RefineOptions::unreached_floor, unreached_local_prior), which since the twentieth round keeps the
  // smile out as well (the next test).
  RefineOptions pairs;
  pairs.unreached_floor = 0;
  pairs.unreached_local_prior = false;
  RefineOptions jaw_pair_only = pairs;
  jaw_pair_only.unseen_pairs = {{"jawOpen", "mouthClose"}};
  // Scored on the smiles alone: the probe itself also counts the pucker and the dimples, which held the
  // untouched corners up in the smile's place (0.40-0.47 from the neutral); what this tests is that the
  // pairs take the smile out (docs/ACCURACY.md, probes' nineteenth round).
  Probe p = probe("lip_point_down");
  p.unwanted = {"mouthSmile_L", "mouthSmile_R"};
  auto trial = [&](const RefineOptions& ro) {
    const RefineSolver solver(db(), default_kit(), ro);
    return run_probe(p, db(), solver.portrait_basis(), db().neutral_portrait, db().neutral_portrait,
                     Eigen::VectorXd::Zero(solver.portrait_basis().cols()), false, edit(db().propagation), solve(solver));
  };
  const ProbeTrial t = trial(pairs);
  const ProbeTrial before = trial(jaw_pair_only);
  std::printf("lip_point_down off: share %.3f, moved %.3f, unrelated %.3f %s; with the smile's pairs free: moved %.3f, "
              "unrelated %.3f %s\n",
              t.share, t.moved, t.unrelated, t.unrelated_name.c_str(), before.moved, before.unrelated,
              before.unrelated_name.c_str());
  EXPECT_GT(before.unrelated, 0.3) << "the smile this tests is not there with the pair free (" << before.unrelated_name << ")";
  EXPECT_LE(t.unrelated, 0.15) << t.unrelated_name;
  EXPECT_GE(t.moved, 0.9 * t.share);
  EXPECT_TRUE(t.ok) << "scored on the smiles alone";
  EXPECT_FALSE(from_neutral("lip_point_down", db().propagation, false, pairs).ok)
      << "with the pairs alone the probe's own score (pucker and dimples counted) passes: restate this test";
}

// With propagation off, one lower-lip point dragged 19 mm down (the rest of the lower lip stale, the corners
// and upper lip untouched) opened the jaw, and the untouched corners were held up against it by mouthDimple
// 0.40 / 0.46 beside mouthPucker 0.47: the dimple by the fit, cheaply, since the data guesses the lip's lateral
// shapes poorly and their prior is loose (mouthPucker's precision 0.025 of the mean 1); the pucker by the
// prior, found on a lip with one point far below the rest (0.40 against 0.14 before the drag). Held apart,
// each lifter's place was taken by the next (the smile, the stretch). A weight the drag does not reach now
// keeps at least the mean precision and takes its local prior from its region's untouched points
// (RefineOptions::unreached_floor, unreached_local_prior; docs/ACCURACY.md, probes' twentieth round).
TEST_F(ProbesTest, WithPropagationOffALowerLipPointDraggedDownOpensTheJawWithoutADimpleOrAPucker) {
  MIEN_REQUIRE_DATA();
  RefineOptions no_floor, no_untouched_prior;
  no_floor.unreached_floor = 0;
  no_untouched_prior.unreached_local_prior = false;
  const ProbeTrial t = from_neutral("lip_point_down", db().propagation, false);
  const ProbeTrial a = from_neutral("lip_point_down", db().propagation, false, no_floor);
  const ProbeTrial b = from_neutral("lip_point_down", db().propagation, false, no_untouched_prior);
  std::printf("lip_point_down off: share %.3f, moved %.3f, unrelated %.3f %s; without the floor %.3f %s; without "
              "the untouched-points prior %.3f %s\n",
              t.share, t.moved, t.unrelated, t.unrelated_name.c_str(), a.unrelated, a.unrelated_name.c_str(),
              b.unrelated, b.unrelated_name.c_str());
  EXPECT_TRUE(t.ok) << "moved " << t.moved << " of " << t.share << ", " << t.unrelated_name << " " << t.unrelated;
  EXPECT_LE(t.unrelated, 0.15) << t.unrelated_name;
  EXPECT_GT(a.unrelated, 0.3) << "without the floor the dimples hold the corners (" << a.unrelated_name << ")";
  EXPECT_GT(b.unrelated, 0.2) << "without the untouched-points prior the pucker does (" << b.unrelated_name << ")";
  // From held-out frames (the probes' 20, spread over apfel): most pass, none did before.
  const Probe p = probe("lip_point_down");
  const MotionFrames held = default_frames().select_take(3, true);
  auto passing = [&](const RefineOptions& ro) {
    const RefineSolver solver(db(), default_kit(), ro);
    int ok = 0;
    for (int j = 0; j < 20; ++j) {
      const int f = static_cast<int>((static_cast<long>(j) * held.size() + held.size() / 2) / 20);
      ok += run_probe(p, db(), solver.portrait_basis(), db().neutral_portrait, held.portraits.row(f),
                      held.weights.row(f).transpose(), false, edit(db().propagation), solve(solver))
                .ok;
    }
    return ok;
  };
  RefineOptions neither = no_floor;
  neither.unreached_local_prior = false;
  const int now = passing({}), before = passing(neither);
  std::printf("held out: %d of 20 pass (%d with neither)\n", now, before);
  EXPECT_GE(now, 15);
  EXPECT_LE(before, 5);
  // With propagation on (no stale points) nothing changes.
  const ProbeTrial on = from_neutral("lip_point_down", db().propagation, true);
  const ProbeTrial on_neither = from_neutral("lip_point_down", db().propagation, true, neither);
  EXPECT_EQ(on.moved, on_neither.moved);
  EXPECT_EQ(on.unrelated, on_neither.unrelated);
}

// A probe's unwanted shapes (Probe::unwanted) are scored as an unrelated region's: a smile drag met with
// mouthPucker 0.3 beside the smiles is no smile (the thirteenth round's symmetric corners), though the
// pucker is in the smile's own group. Scored with made-up solves, so only the scoring is under test.
TEST_F(ProbesTest, AnUnwantedShapeFailsTheProbeAsALeakDoes) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const RefineSolver solver(db, default_kit());
  const auto& names = db.weight_names;
  auto index = [&](const std::string& n) { return static_cast<int>(std::find(names.begin(), names.end(), n) - names.begin()); };
  const Eigen::RowVectorXd& p0 = db.neutral_portrait;
  const Eigen::VectorXd w0 = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(names.size()));
  // The edited portrait solves to both smiles at 0.5, and with `pucker` beside them; the start to 0.
  auto solve_with = [&](double pucker) -> ProbeSolve {
    return [&, pucker](const Eigen::RowVectorXd& q, const std::vector<int>&, const std::vector<int>&, const std::vector<int>&) {
      Eigen::VectorXd w = w0;
      if (q != p0) w(index("mouthSmile_L")) = w(index("mouthSmile_R")) = 0.5, w(index("mouthPucker")) = pucker;
      return w;
    };
  };
  const Probe p = probe("smile_sym");
  const ProbeTrial clean = run_probe(p, db, solver.portrait_basis(), p0, p0, w0, false, edit(db.propagation), solve_with(0));
  const ProbeTrial puckered = run_probe(p, db, solver.portrait_basis(), p0, p0, w0, false, edit(db.propagation), solve_with(0.3));
  ASSERT_TRUE(clean.ok) << "the smiles alone do what was meant: share " << clean.share << ", moved " << clean.moved;
  EXPECT_FALSE(puckered.ok);
  EXPECT_NEAR(puckered.unrelated, 0.3, 1e-12);
  EXPECT_EQ(puckered.unrelated_name, "mouthPucker");
  EXPECT_TRUE(probe_leaks(puckered));
}

// A user who drags "the mouth corner" means both of its points (poser/handles.h). A smirk (the outer
// corner alone 4 mm up and out, Symmetric off, the studio's Similar) moved the inner corner 27% as far
// and read as a weak smile (0.34 of 0.44; both points dragged, 0.41; docs/ACCURACY.md, probes'
// fourteenth round). The inner corner now moves by the outer's displacement, is placed with it, and
// the smile reads at least as the two-point drag's.
TEST_F(ProbesTest, ASmirkDragsTheMouthCornerAsOneHandle) {
  MIEN_REQUIRE_DATA();
  const Database& db = db_without_apfel();
  const Layout& L = db.portrait_layout;
  const Eigen::RowVectorXd& p0 = db.neutral_portrait;
  const RefineSolver solver(db, default_kit());
  const Eigen::VectorXd w0 = Eigen::VectorXd::Zero(solver.portrait_basis().cols());
  const int outer = point_named(L, "lip_outer_corner_left"), inner = point_named(L, "lip_inner_corner_left");
  EXPECT_EQ(handle_of(L, outer), (std::vector<int>{outer, inner}));
  EXPECT_EQ(handle_of(L, inner), (std::vector<int>{inner, outer}));
  EXPECT_EQ(handle_of(L, point_named(L, "brow_left_upper_1")), std::vector<int>{point_named(L, "brow_left_upper_1")});
  const std::vector<int> corner = {std::min(outer, inner), std::max(outer, inner)};

  // What each trial's edit was given to place and what it made of it.
  std::vector<int> placed;
  Eigen::RowVectorXd edited;
  const ProbeEdit similar = [&](const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                                const std::vector<int>& moved, bool) {
    placed = moved;
    edited = db.propagation.propagate_local(db.frames.portraits, kLocalFrames, kLocalNoiseCm, from, to, moved);
    return edited;
  };
  const Probe smirk = probe("smirk_L");
  ASSERT_EQ(smirk.points, std::vector<int>{outer});
  const ProbeTrial one = run_probe(smirk, db, solver.portrait_basis(), p0, p0, w0, true, similar, solve(solver));
  EXPECT_EQ(placed, corner) << "the inner corner is placed with the outer";
  const Eigen::Vector2d d_outer = (edited.segment<2>(2 * outer) - p0.segment<2>(2 * outer)).transpose();
  const Eigen::Vector2d d_inner = (edited.segment<2>(2 * inner) - p0.segment<2>(2 * inner)).transpose();
  EXPECT_LT((d_outer - Eigen::Vector2d(0.4, 0.4)).norm(), 1e-12);
  EXPECT_LT((d_inner - d_outer).norm(), 1e-12) << "moved as far as the outer (was 27%)";

  Probe both = smirk;
  both.points = corner;
  const ProbeTrial two = run_probe(both, db, solver.portrait_basis(), p0, p0, w0, true, similar, solve(solver));
  EXPECT_GE(one.moved_own, two.moved_own - 1e-9) << "the smile at least the two-point drag's";
  EXPECT_GT(one.moved_own, 0.38) << "was 0.34 of the share " << one.share;
  std::printf("smirk_L on: one point %.3f (moved %.3f), two points %.3f, share %.3f, unrelated %.2f %s\n",
              one.moved_own, one.moved, two.moved_own, one.share, one.unrelated, one.unrelated_name.c_str());
}

// A hand-built probe naming an expression the kit lacks is a clear error, not an out-of-range read
// of the weights (run_probe indexed them unchecked); every default probe drags its points in
// ascending order, each once (smile_sym's two corners were in layout order 53, 45).
TEST_F(ProbesTest, AProbeNamingAnUnknownExpressionIsAnError) {
  MIEN_REQUIRE_DATA();
  for (const Probe& p : default_probes(db().portrait_layout, default_kit())) {
    EXPECT_TRUE(std::is_sorted(p.points.begin(), p.points.end())) << p.name;
    EXPECT_EQ(std::adjacent_find(p.points.begin(), p.points.end()), p.points.end()) << p.name;
  }
  const RefineSolver solver(db(), default_kit());
  const Eigen::VectorXd w0 = Eigen::VectorXd::Zero(solver.portrait_basis().cols());
  auto run = [&](const Probe& p) {
    return run_probe(p, db(), solver.portrait_basis(), db().neutral_portrait, db().neutral_portrait, w0, false,
                     edit(db().propagation), solve(solver));
  };
  const Probe smirk = probe("smirk_L");
  EXPECT_NO_THROW(run(smirk));
  for (auto field : {&Probe::intended, &Probe::other, &Probe::released, &Probe::other_released, &Probe::unwanted}) {
    Probe bad = smirk;
    (bad.*field).push_back("mouthSmirk_L");
    try {
      run(bad);
      ADD_FAILURE() << "no error";
    } catch (const InvalidInput& e) {
      EXPECT_STREQ(e.what(), "probe smirk_L: the face kit has no expression 'mouthSmirk_L'");
    }
  }
}
