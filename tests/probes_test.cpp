// Probes: deliberate one-region edits from the neutral do what a user means (docs/ACCURACY.md).
#include "default_data.h"
#include "mien/database/database.h"
#include "mien/eval/probes.h"
#include "mien/propagation/propagation.h"
#include "mien/refine/refine.h"

using namespace mien;
using namespace mien::test;

namespace {

ProbeTrial from_neutral(const std::string& name, const PropagationModel& prop, bool propagation,
                        const RefineOptions& ro = {}) {
  const Database& db = db_without_apfel();
  const RefineSolver solver(db, default_kit(), ro);
  const ProbeEdit edit = [&](const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to, const std::vector<int>& moved,
                             bool on) { return on ? prop.propagate(from, to, moved) : move_points(from, to, moved); };
  const ProbeSolve solve = [&](const Eigen::RowVectorXd& q, const std::vector<int>& placed,
                               const std::vector<int>& stale) {
    return Eigen::VectorXd(solver.solve(q, placed, stale).expression.transpose());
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
