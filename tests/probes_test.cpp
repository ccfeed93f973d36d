// Probes: deliberate one-region edits from the neutral do what a user means (docs/ACCURACY.md).
#include "default_data.h"
#include "mien/core/errors.h"
#include "mien/database/database.h"
#include "mien/eval/probes.h"
#include "mien/propagation/propagation.h"
#include "mien/refine/refine.h"

using namespace mien;
using namespace mien::test;

namespace {

ProbeTrial from_neutral(const std::string& name, const PropagationModel& prop, bool propagation,
                        const RefineOptions& ro = {}, bool pass_predicted = true) {
  const Database& db = db_without_apfel();
  const RefineSolver solver(db, default_kit(), ro);
  const ProbeEdit edit = [&](const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to, const std::vector<int>& moved,
                             bool on) { return on ? prop.propagate(from, to, moved) : move_points(from, to, moved); };
  const ProbeSolve solve = [&](const Eigen::RowVectorXd& q, const std::vector<int>& placed,
                               const std::vector<int>& stale, const std::vector<int>& predicted) {
    return Eigen::VectorXd(solver.solve(q, placed, stale, pass_predicted ? predicted : std::vector<int>{}).expression.transpose());
  };
  for (const Probe& p : default_probes(db.portrait_layout, default_kit()))
    if (p.name == name)
      return run_probe(p, db, solver.portrait_basis(), db.neutral_portrait, db.neutral_portrait,
                       Eigen::VectorXd::Zero(solver.portrait_basis().cols()), propagation, edit, solve);
  ADD_FAILURE() << "no probe " << name;
  return {};
}
}  // namespace

// With 3 components per leaf (the paper's), the lip leaf turned corners pulled in into the data's
// "O" (jawOpen 0.74), and lips pressed into a frown with the corners moved (mouthPress 0.30 of
// 0.42); the right corner's lift came out at 0.21 of 0.27. With kLeafComponents each does what
// was meant: the intended shape at least 0.9 of the linear model's share, the other side at most
// half of it, unrelated regions at most 0.15.
TEST(ProbesTest, WithPropagationPuckerPressAndACornerLiftDoWhatWasMeant) {
  MIEN_REQUIRE_DATA();
  const PropagationModel& prop = db_without_apfel().propagation;
  for (const char* name : {"pucker", "lips_pressed", "corner_up_R", "corner_up_L", "lid_down_L", "jaw_open"}) {
    const ProbeTrial t = from_neutral(name, prop, true);
    EXPECT_TRUE(t.ok) << name << ": share " << t.share << ", moved " << t.moved << ", other " << t.other
                      << ", unrelated " << t.unrelated << " " << t.unrelated_name;
  }
}

// With propagation off a corner dragged 4 mm up leaves the rest of its lip where it was. Counted
// as evidence (weight 1), those points made the solve meet the drag by trading frown, stretch and
// dimple (mouthSmile 0.22 of a 0.27 share); weighed as stale (RefineOptions::stale_weight) the
// corner lift is a one-sided smile, on either side.
TEST(ProbesTest, WithPropagationOffACornerLiftIsASmileOnThatSide) {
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
    EXPECT_FALSE(before.ok) << name << ": the stale points counted in full should fall short (moved " << before.moved << ")";
  }
}

// With propagation on, a lid dragged onto the lower lid moves the eye's corners down as the data's
// blinks do; taken as evidence for the gaze's local prior, those predicted corners found frames
// looking down (eyeLookDown 0.29), and the right eye closed only to eyeBlink 0.82. The predicted
// points say nothing the dragged ones do not: left out, the gaze prior comes from the other eye
// (gaze is conjugate) and each lid closes its own eye.
TEST(ProbesTest, WithPropagationALidDraggedShutClosesThatEye) {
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

TEST(ProbesTest, PropagatedPointsAreThoseMovedButNotPlaced) {
  Eigen::RowVectorXd a = Eigen::RowVectorXd::Zero(8), b = a;
  b(2) = 0.1;   // point 1 moved
  b(5) = -0.2;  // point 2 moved
  b(7) = 1e-12; // point 3: not measurably
  EXPECT_EQ(propagated_points(a, b, {2}), std::vector<int>({1}));
  EXPECT_EQ(propagated_points(a, b, {}), std::vector<int>({1, 2}));
  EXPECT_THROW(propagated_points(a, Eigen::RowVectorXd::Zero(6), {}), InvalidInput);
}
