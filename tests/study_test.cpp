// The simulated study's protocols: pins hold, one-sided targets are one-sided, the counts add up.
#include <set>

#include "default_data.h"
#include "mien/core/errors.h"
#include "mien/eval/study.h"

using namespace mien;
using namespace mien::test;

TEST(StudyTest, HalfAndHalfTakesEachSideFromItsFrame) {
  const std::vector<std::string> names = {"mouthSmile_L", "mouthSmile_R", "jawOpen", "eyeBlink_L", "eyeBlink_R"};
  Eigen::VectorXd a(5), b(5);
  a << 0.9, 0.8, 0.3, 0.0, 0.1;
  b << 0.1, 0.2, 0.7, 0.6, 0.5;
  const Eigen::VectorXd w = half_and_half(names, a, b);
  EXPECT_EQ(w(0), 0.9);  // _L from the left frame
  EXPECT_EQ(w(1), 0.2);  // _R from the right frame
  EXPECT_EQ(w(2), 0.3);  // midline from the left frame
  EXPECT_EQ(w(3), 0.0);
  EXPECT_EQ(w(4), 0.5);
  EXPECT_THROW(half_and_half(names, a, Eigen::VectorXd::Zero(4)), InvalidInput);
}

TEST(StudyTest, ProtocolsOnHeldOutTargets) {
  MIEN_REQUIRE_DATA();
  StudyOptions o;
  o.targets = 2;  // one target from each of the first two takes
  o.max_drags = 40;
  o.protocols = {"regions", "asymmetric"};
  ASSERT_TRUE(o.keep_predicted) << "the studio's rule for predicted points is the study's default";
  const auto vs = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(vs.size(), 2u);
  const StudyVariant& reg = vs[0];
  const StudyVariant& asym = vs[1];
  ASSERT_EQ(reg.protocol, "regions");
  ASSERT_EQ(asym.protocol, "asymmetric");
  for (const auto& v : vs) {
    ASSERT_EQ(v.drags.size(), 2u);
    ASSERT_EQ(v.floor_mm.size(), 2u);
    ASSERT_EQ(v.mean_error_after.size(), 41u);
    EXPECT_EQ(v.successes, std::count_if(v.drags.begin(), v.drags.end(), [&](int d) { return d <= o.max_drags; }));
    EXPECT_DOUBLE_EQ(v.reached_within(o.max_drags), v.success_rate());
    EXPECT_EQ(v.reached_within(-1), 0.0);
    EXPECT_LE(v.reached_within(5), v.reached_within(6));
    // Dragging points onto the target brings the face closer than the neutral start.
    EXPECT_LT(v.mean_error_after.back(), 0.5 * v.mean_error_after.front()) << v.name;
    for (double f : v.floor_mm) EXPECT_GE(f, 0.0);
  }
  // Pins hold exactly: no placed point moves in the portrait after it was placed.
  ASSERT_EQ(reg.pinned_moved_mm.size(), 2u);
  for (double m : reg.pinned_moved_mm) EXPECT_EQ(m, 0.0);
  ASSERT_EQ(reg.earlier_region_mm.size(), 2u);
  ASSERT_EQ(reg.earlier_region_2d_mm.size(), 2u);
  for (double m : reg.earlier_region_mm) EXPECT_GE(m, 0.0);
  // Later edits take no earlier region away from its target by more than the 0.1 mm (in
  // the posed face's own portrait), and a user who finishes every region to a drag's precision
  // reaches the solver's floor. The study keeps earlier drags' predicted points as the studio does
  // (StudyOptions::keep_predicted); before the solver took a fully placed-or-predicted eye's gaze
  // from its own points, the left eye of the second target drifted 0.156 mm here.
  for (double m : reg.earlier_region_2d_mm) EXPECT_LE(m, 0.1);
  EXPECT_EQ(reg.successes, 2);
  // A target made of two frames' halves is asymmetric, and so is the face the user ends with.
  ASSERT_EQ(asym.target_asymmetry.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_GT(asym.target_asymmetry[i], 0.2);
    EXPECT_GT(asym.solved_asymmetry[i], 0.5 * asym.target_asymmetry[i]);
  }
  EXPECT_THROW(run_study(default_kit(), default_markers(), default_portrait(), default_frames(),
                         [] { StudyOptions b; b.protocols = {"everything"}; return b; }()),
               InvalidInput);
  EXPECT_THROW(run_study(default_kit(), default_markers(), default_portrait(), default_frames(),
                         [] { StudyOptions b; b.user = "oracle"; return b; }()),
               InvalidInput);
}

namespace {
// The basic protocol on two held-out targets (one from each of the first two takes), one point a drag.
StudyOptions basic_without_symmetric() {
  StudyOptions o;
  o.targets = 2;
  o.max_drags = 30;
  o.protocols = {"basic"};
  o.symmetric = false;
  return o;
}
}  // namespace

// Library parts pinned by their click are released region by region when the user edits them
// (the studio's "release region", counted as an action): without it every pinned library point
// must be re-placed one by one.
TEST(StudyTest, ReleasingALibraryPartBeforeEditingItTakesFewerActions) {
  MIEN_REQUIRE_DATA();
  StudyOptions o = basic_without_symmetric();
  auto pinned_library = [&](bool release) {
    o.release_library = release;
    for (const auto& v : run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o))
      if (v.library_start && v.propagation && v.pin_library) return v;
    ADD_FAILURE() << "no pinned library variant";
    return StudyVariant{};
  };
  const StudyVariant with = pinned_library(true), without = pinned_library(false);
  ASSERT_EQ(with.drags.size(), 2u);
  ASSERT_EQ(without.drags.size(), 2u);
  EXPECT_LT(with.drags[0] + with.drags[1], without.drags[0] + without.drags[1]);
  EXPECT_EQ(with.successes, 2);
}

// The lookahead user drags the point whose propagated result is closest to the target portrait.
// With propagation off a drag changes only its own point, so that is the point farthest from its
// target: the same drags as the portrait user, exactly. With propagation on it needs fewer drags
// (docs/ACCURACY.md: 9 against 14 at 40 targets).
TEST(StudyTest, TheLookaheadUserIsThePortraitUserWithoutPropagationAndFasterWithIt) {
  MIEN_REQUIRE_DATA();
  StudyOptions o = basic_without_symmetric();  // a mirrored drag moves two points: then the choices may differ
  const auto greedy = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  o.user = "lookahead";
  const auto look = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(greedy.size(), look.size());
  for (size_t i = 0; i < look.size(); ++i) {
    ASSERT_EQ(look[i].name, greedy[i].name);
    if (look[i].propagation) continue;
    EXPECT_EQ(look[i].drags, greedy[i].drags) << look[i].name;
    for (size_t d = 0; d < look[i].mean_error_after.size(); ++d)
      EXPECT_NEAR(look[i].mean_error_after[d], greedy[i].mean_error_after[d], 1e-12) << look[i].name << " after " << d;
  }
  const auto& g = greedy[1];
  const auto& l = look[1];
  ASSERT_TRUE(g.propagation && !g.library_start);
  EXPECT_LT(l.drags[0] + l.drags[1], g.drags[0] + g.drags[1]);
  o.user = "oracle";
  EXPECT_THROW(run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o), InvalidInput);
}

// The ghost-lookahead user judges each candidate drag by the solved face's own portrait (the
// studio's live ghost), not by the edited portrait; with propagation on from the neutral it needs
// fewer drags than the portrait user (docs/ACCURACY.md: 8 against 14 at 40 targets), and more
// of the error is gone after 5 drags.
TEST(StudyTest, TheGhostLookaheadUserNeedsFewerDragsThanThePortraitUser) {
  MIEN_REQUIRE_DATA();
  StudyOptions o = basic_without_symmetric();
  o.protocols = {"basic"};
  const auto greedy = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  o.user = "ghost-lookahead";
  const auto look = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(greedy.size(), look.size());
  const auto& g = greedy[1];
  const auto& l = look[1];
  ASSERT_TRUE(l.propagation && !l.library_start);
  EXPECT_EQ(l.successes, 2);
  EXPECT_LT(l.drags[0] + l.drags[1], g.drags[0] + g.drags[1]);
  EXPECT_LT(l.mean_error_after[5], g.mean_error_after[5]);
  // The trying user with a beam of one keeps only the best-looking drag: ghost-lookahead, exactly
  // (StudyOptions::beam_width; the other rows stay the portrait user's).
  o.user = "portrait";
  o.beam_width = 1;
  const auto beam = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(beam.size(), look.size());
  EXPECT_EQ(beam[1].drags, l.drags);
  for (size_t d = 0; d < l.mean_error_after.size(); ++d)
    EXPECT_NEAR(beam[1].mean_error_after[d], l.mean_error_after[d], 1e-12) << "after " << d;
  EXPECT_EQ(beam[0].drags, greedy[0].drags) << "propagation off: the portrait user";
}

// In the Half scope the ghost-lookahead user reaches more targets within 5 drags, and needs a median
// of at most 5, when propagation predicts from the local Gaussian of the nearest frames rather than
// the hierarchy's global PCA (StudyOptions::local_frames; docs/ACCURACY.md, ninth round: 40 targets,
// median 7 → 5, within 5 drags 28% → 57%). The region bound: at most 7 regions (every point placed is
// the floor itself), and a left/right pair counted once never needs more units than regions.
TEST(StudyTest, InTheHalfScopeTheLocalPredictionReachesMoreTargetsWithinFiveDrags) {
  MIEN_REQUIRE_DATA();
  StudyOptions o;
  o.targets = 8;
  o.protocols = {"basic"};
  o.scope = "half";
  o.beam_width = 1;  // the ghost-lookahead user in the "propagation on, from neutral" row
  o.region_bound = true;
  const auto pca = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  o.local_frames = 30;
  const auto local = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(pca.size(), local.size());
  const StudyVariant& a = pca[1];
  const StudyVariant& b = local[1];
  ASSERT_TRUE(b.propagation && !b.library_start);
  ASSERT_EQ(b.drags.size(), 8u);
  EXPECT_GT(b.reached_within(5), a.reached_within(5));
  EXPECT_LE(b.median_drags(), 5);
  EXPECT_LT(b.mean_error_after[5], a.mean_error_after[5]);
  EXPECT_EQ(pca[0].drags, local[0].drags) << "propagation off: no prediction to change";
  // The bound does not depend on propagation (every point of a region placed exactly).
  EXPECT_EQ(a.regions_needed, b.regions_needed);
  ASSERT_EQ(b.regions_needed.size(), 8u);
  for (size_t i = 0; i < 8; ++i) {
    EXPECT_GE(b.regions_needed[i], 0);
    EXPECT_LE(b.regions_needed[i], 7);
    EXPECT_LE(b.region_units_needed[i], b.regions_needed[i]);
    if (b.drags[i] == 0) EXPECT_EQ(b.regions_needed[i], 0);
  }
  EXPECT_TRUE(pca[2].regions_needed.empty()) << "only the propagation-on row from the neutral";
}
