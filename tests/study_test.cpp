// The simulated study's protocols: pins hold, one-sided targets are one-sided, the counts add up.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>
#include <utility>

#include <nlohmann/json.hpp>

#include "default_data.h"
#include "mien/core/errors.h"
#include "mien/eval/study.h"
#include "mien/propagation/propagation.h"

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
  // Where the actions went (StudyVariant::drags_by_region): a reached target's actions until the
  // bar, region by region, add up to its count, and together they brought the face closer.
  for (const auto& v : vs) {
    ASSERT_EQ(v.region_names, default_portrait().regions());
    ASSERT_EQ(v.drags_by_region.size(), 2u);
    ASSERT_EQ(v.gain_by_region_mm.size(), 2u);
    for (size_t t = 0; t < 2; ++t) {
      ASSERT_EQ(v.drags_by_region[t].size(), v.region_names.size());
      int n = 0;
      double g = 0;
      for (size_t r = 0; r < v.region_names.size(); ++r) n += v.drags_by_region[t][r], g += v.gain_by_region_mm[t][r];
      if (v.drags[t] <= o.max_drags) EXPECT_EQ(n, v.drags[t]) << v.name << ", target " << t;
      else EXPECT_LE(n, o.max_drags) << v.name << ", target " << t;
      EXPECT_GT(g, 0.0) << v.name << ", target " << t;
    }
  }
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

// The studio's default scope (region + Similar) in `protocol`, on `targets` held-out targets, at most
// `max_drags` actions each.
StudyOptions studio_scope(const char* protocol, int targets, int max_drags) {
  StudyOptions o;
  o.targets = targets;
  o.max_drags = max_drags;
  o.protocols = {protocol};
  o.scope = "region";
  o.local_frames = kLocalFrames;
  o.local_noise_cm = kLocalNoiseCm;
  return o;
}

// `targets` targets (8 unless told), five drags: the ghost-lookahead user in the "propagation on, from
// neutral" row (beam 1).
StudyOptions default_scope_ghost_user(int targets = 8) {
  StudyOptions o = studio_scope("basic", targets, 5);
  o.beam_width = 1;
  return o;
}

// The regions protocol on six targets, 40 actions at most: the targets of the pin and the rise-split tests.
StudyOptions regions_with_similar() { return studio_scope("regions", 6, 40); }
}  // namespace

// With the trying user asked for (StudyOptions::beam_width > 0) the regions and asymmetric protocols
// also get the ghost-lookahead user's row, beside StudyOptions::user's: the same drags, exactly, as a
// run of that user alone. In the regions protocol the user may also take the regions where the ghost
// is farthest off first (StudyOptions::region_order "ghost"): its first drag is then in the mouth, where
// the neutral is farthest from these targets, not on the right brow; the pins hold and the counts add
// up as in the layout's order.
TEST(StudyTest, TheTryingUserAddsTheGhostLookaheadRowsAndTheRegionsMayGoWhereTheGhostIsFarthestOff) {
  MIEN_REQUIRE_DATA();
  StudyOptions o = studio_scope("regions", 2, 30);
  o.protocols.push_back("asymmetric");
  o.beam_width = 1;
  const auto both = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(both.size(), 4u);
  o.beam_width = 0;
  o.user = "ghost-lookahead";
  const auto alone = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(alone.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const StudyVariant& portrait_row = both[2 * i];
    const StudyVariant& ghost_row = both[2 * i + 1];
    EXPECT_EQ(portrait_row.user, "portrait");
    EXPECT_EQ(ghost_row.user, "ghost-lookahead");
    EXPECT_EQ(ghost_row.protocol, alone[i].protocol);
    EXPECT_EQ(ghost_row.name, alone[i].name + ", ghost-lookahead user");
    EXPECT_EQ(ghost_row.drags, alone[i].drags) << ghost_row.name;
    EXPECT_EQ(ghost_row.drags_by_region, alone[i].drags_by_region) << ghost_row.name;
    ASSERT_EQ(ghost_row.mean_error_after.size(), alone[i].mean_error_after.size());
    for (size_t d = 0; d < ghost_row.mean_error_after.size(); ++d)
      EXPECT_NEAR(ghost_row.mean_error_after[d], alone[i].mean_error_after[d], 1e-12) << ghost_row.name << " after " << d;
  }
  const nlohmann::json j = nlohmann::json::parse(study_json(both));
  EXPECT_EQ(j[1].at("user").get<std::string>(), "ghost-lookahead");

  StudyOptions r = studio_scope("regions", 2, 30);
  const StudyVariant layout = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), r).at(0);
  r.region_order = "ghost";
  const StudyVariant ghost = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), r).at(0);
  // Its first drag is elsewhere than the layout order's (on these targets it raises the error:
  // 1.744 against 1.707 mm, the portrait user's worst mouth point dragged alone).
  EXPECT_GT(std::abs(ghost.mean_error_after[1] - layout.mean_error_after[1]), 1e-6) << "mm";
  const auto mouth = [&](const StudyVariant& v, size_t t) {
    int n = 0;
    for (size_t k = 0; k < v.region_names.size(); ++k)
      if (v.region_names[k] == "upper_lip" || v.region_names[k] == "lower_lip") n += v.drags_by_region[t][k];
    return n;
  };
  for (size_t t = 0; t < 2; ++t) {
    EXPECT_EQ(ghost.pinned_moved_mm[t], 0.0) << t;
    int n = 0;
    for (int c : ghost.drags_by_region[t]) n += c;
    if (ghost.drags[t] <= r.max_drags) EXPECT_EQ(n, ghost.drags[t]) << t;
    EXPECT_GT(mouth(ghost, t), 0) << t;
  }
  r.region_order = "alphabetical";
  EXPECT_THROW(run_study(default_kit(), default_markers(), default_portrait(), default_frames(), r), InvalidInput);
}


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
// With propagation off a drag changes only its own handle's points (poser/handles.h): a mouth
// corner's two points, any other point alone. Where every handle is one point (the portrait layout
// with its inner lip corners renamed, so that no corner has a partner) the best drag is the point
// farthest from its target: the same drags as the portrait user, exactly. With the corners' handles a
// corner drag moves its partner by the dragged point's displacement, which may bring the partner
// closer or take it away, and the two users part (the study's drags do go through the handles). With
// propagation on the lookahead user needs fewer drags than with it off (it reaches both targets, off
// neither). Against the portrait user (docs/ACCURACY.md: 9 against 14 at 40 targets, in the hierarchy 13
// against 17 since a lower-lip drag moves the upper lip, the study's sixteenth round) these two targets no
// longer tell: 43 drags against 26 with the hierarchy (27 against 31 before), 22 against 19 with Similar.
TEST(StudyTest, TheLookaheadUserIsThePortraitUserWithoutPropagationAndFasterWithIt) {
  MIEN_REQUIRE_DATA();
  StudyOptions o = basic_without_symmetric();  // a mirrored drag moves two points: then the choices may differ
  Layout single = default_portrait();
  for (auto& p : single.points)
    if (p.name.rfind("lip_inner_corner_", 0) == 0) p.name = "unpaired_" + p.name;
  const int corners = static_cast<int>(std::count_if(default_portrait().points.begin(), default_portrait().points.end(),
                                                     [](const LayoutPoint& p) { return p.name.rfind("lip_inner_corner_", 0) == 0; }));
  ASSERT_EQ(corners, 2);
  auto runs = [&](const Layout& portrait) {
    o.user = "portrait";
    auto greedy = run_study(default_kit(), default_markers(), portrait, default_frames(), o);
    o.user = "lookahead";
    auto look = run_study(default_kit(), default_markers(), portrait, default_frames(), o);
    EXPECT_EQ(greedy.size(), look.size());
    return std::make_pair(greedy, look);
  };
  const auto [greedy, look] = runs(single);
  ASSERT_EQ(greedy.size(), look.size());
  for (size_t i = 0; i < look.size(); ++i) {
    ASSERT_EQ(look[i].name, greedy[i].name);
    if (look[i].propagation) continue;
    EXPECT_EQ(look[i].drags, greedy[i].drags) << look[i].name;
    for (size_t d = 0; d < look[i].mean_error_after.size(); ++d)
      EXPECT_NEAR(look[i].mean_error_after[d], greedy[i].mean_error_after[d], 1e-12) << look[i].name << " after " << d;
  }
  // The handles in the study: with them, propagation off, the two users' error curves differ somewhere.
  const auto [greedy_h, look_h] = runs(default_portrait());
  ASSERT_EQ(greedy_h.size(), look_h.size());
  double apart = 0;
  for (size_t i = 0; i < look_h.size(); ++i)
    if (!look_h[i].propagation)
      for (size_t d = 0; d < look_h[i].mean_error_after.size(); ++d)
        apart = std::max(apart, std::abs(look_h[i].mean_error_after[d] - greedy_h[i].mean_error_after[d]));
  EXPECT_GT(apart, 1e-6) << "a corner drag moves both of its points";
  const auto& off = look_h[0];
  const auto& l = look_h[1];
  ASSERT_TRUE(!off.propagation && !off.library_start);
  ASSERT_TRUE(l.propagation && !l.library_start);
  EXPECT_EQ(l.successes, 2);
  EXPECT_LT(l.drags[0] + l.drags[1], off.drags[0] + off.drags[1]);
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
// median 7 → 5, within 5 drags 28% → 57%). The region bound is asked for only where it is measured.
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
  EXPECT_EQ(b.regions_needed.size(), 8u);
  EXPECT_EQ(b.region_units_needed.size(), 8u);
  EXPECT_TRUE(pca[2].regions_needed.empty()) << "only the propagation-on row from the neutral";
}

// In the studio's default scope (region + Similar), the ghost-watching user who may also try a drag
// with Symmetric on (StudyOptions::try_symmetric_cm: the mirror point lands within 0.5 mm of its
// target and closer than it is) is closer to the target after one drag and after five; so is the
// one whose lips are predicted together both ways (StudyOptions::link_lips) than the one whose lower lip
// alone moves the other (local_link without local_link_middle), docs/ACCURACY.md, the study's twelfth
// round; and so is the default, whose upper lip's middle moves the lower too (the fifteenth round).
// Sixteen targets: with the linked lip held in Similar's search (PropagationOptions::local_link_hold,
// the twentieth round) the middle's gain is 0.180 against 0.188 mm after 5 drags on 40 targets and
// 0.196 against 0.228 on these 16, but on the first 8 it is gone (0.175 against 0.171).
TEST(StudyTest, SymmetricAndLinkedLipsBringTheDefaultScopesGhostUserCloserInFiveDrags) {
  MIEN_REQUIRE_DATA();
  StudyOptions o = default_scope_ghost_user(16);
  ASSERT_TRUE(o.local_link && o.local_link_middle);
  const auto base = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  o.try_symmetric_cm = 0.05;
  const auto sym = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  o.try_symmetric_cm = 0;
  o.local_link_middle = false;
  const auto lower_only = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  o.link_lips = true;
  const auto link = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  const StudyVariant& a = base[1];
  ASSERT_TRUE(a.propagation && !a.library_start);
  EXPECT_LT(sym[1].mean_error_after[1], a.mean_error_after[1]);
  EXPECT_LT(sym[1].mean_error_after[5], a.mean_error_after[5]);
  EXPECT_LT(link[1].mean_error_after[5], lower_only[1].mean_error_after[5]);
  EXPECT_LT(a.mean_error_after[5], lower_only[1].mean_error_after[5]) << "the upper lip's middle moving the lower";
  EXPECT_EQ(sym[0].drags, base[0].drags) << "propagation off: the portrait user, who plans nothing, is unchanged";
}

// In the studio's default scope (region + Similar) the lower lip's drag also predicts the upper lip
// (PropagationOptions::local_link_from, the study's local_link): the ghost-watching user is closer
// after five drags than with each lip predicted alone. The study's default is propagation's (the studio's).
// docs/ACCURACY.md, the study's thirteenth round.
TEST(StudyTest, TheLowerLipPredictingTheUpperBringsTheDefaultScopesGhostUserCloser) {
  MIEN_REQUIRE_DATA();
  StudyOptions o = default_scope_ghost_user();
  o.local_link = true;
  const auto link = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  o.local_link = false;
  const auto alone = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_TRUE(link[1].propagation && !link[1].library_start);
  EXPECT_LT(link[1].mean_error_after[5], alone[1].mean_error_after[5]);
  EXPECT_GE(link[1].reached_within(5), alone[1].reached_within(5));
  EXPECT_EQ(link[0].drags, alone[0].drags) << "propagation off: no prediction, unchanged";
}

// The regions user who pins a region when it is done (the studio's Pin region; the study's
// seventeenth round): without it a later region's drags move a done region's unplaced points (the
// lower lip's link re-predicts the upper lip), with it none of them moves; each pin is one more
// action; held in propagation only, the pin leaves the solve as it was. (The face area is not asserted: on these six targets the pin's own re-solve, its
// predicted points taken as placed, raises it more than the link did: 0.338 against 0.148 mm summed.)
TEST(StudyTest, PinningADoneRegionHoldsItsPointsThroughLaterRegions) {
  MIEN_REQUIRE_DATA();
  EXPECT_FALSE(StudyOptions{}.pin_done_regions) << "main's user by default";
  StudyOptions o = regions_with_similar();
  const StudyVariant off = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o).at(0);
  o.pin_done_regions = true;
  const StudyVariant on = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o).at(0);
  ASSERT_EQ(off.earlier_points_moved_mm.size(), 6u);
  ASSERT_EQ(on.earlier_points_moved_mm.size(), 6u);
  ASSERT_EQ(on.earlier_region_from_pin_mm.size(), 6u);
  double moved_off = 0;
  for (size_t t = 0; t < 6; ++t) {
    moved_off = std::max(moved_off, off.earlier_points_moved_mm[t]);
    EXPECT_EQ(on.earlier_points_moved_mm[t], 0.0) << "target " << t << ": a pinned region's point moved";
    EXPECT_EQ(on.pinned_moved_mm[t], 0.0) << t;
    EXPECT_EQ(off.earlier_region_from_pin_mm[t], off.earlier_region_mm[t]) << "no pin: the same measure";
  }
  EXPECT_GT(moved_off, 0.05) << "without pins no done region's point moves: the test shows nothing (mm)";
  EXPECT_GT(on.median_drags(), off.median_drags()) << "each pin is an action";
  // Held in propagation only (pin_holds_only), the pin does not change the solve: the rise from the
  // pin is the rise from when the region was done, and still no done region's point moves.
  o.pin_holds_only = true;
  const StudyVariant held = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o).at(0);
  for (size_t t = 0; t < 6; ++t) {
    EXPECT_EQ(held.earlier_points_moved_mm[t], 0.0) << t;
    EXPECT_NEAR(held.earlier_region_from_pin_mm[t], held.earlier_region_mm[t], 1e-12) << t;
  }
}

// The face error splits a vertex's displacement into what a frontal portrait draws (x, y) and depth (z).
TEST(StudyTest, FaceAreaErrorSplitsIntoTheImagePlaneAndDepth) {
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(6, 2);  // two vertices, two weights (cm per unit)
  B.block<3, 1>(0, 0) << 0.3, 0.4, 0.0;  // weight 0 moves vertex 0 in the image plane, 5 mm
  B.block<3, 1>(3, 1) << 0.0, 0.0, 0.2;  // weight 1 moves vertex 1 in depth, 2 mm
  B(5, 0) = -0.1;                        // weight 0 also moves vertex 1 back 1 mm
  const Eigen::Vector2d a(1.0, 1.0), zero = Eigen::Vector2d::Zero();
  const std::vector<int> v0{0}, v1{1};
  EXPECT_NEAR(face_area_error_mm(B, a, zero, &v0, FaceErrorPart::Plane), 5.0, 1e-12);
  EXPECT_NEAR(face_area_error_mm(B, a, zero, &v0, FaceErrorPart::Depth), 0.0, 1e-12);
  EXPECT_NEAR(face_area_error_mm(B, a, zero, &v1, FaceErrorPart::Plane), 0.0, 1e-12);
  EXPECT_NEAR(face_area_error_mm(B, a, zero, &v1, FaceErrorPart::Depth), 1.0, 1e-12);  // |2 − 1|
  EXPECT_NEAR(face_area_error_mm(B, a, zero), (5.0 + 1.0) / 2, 1e-12);
  EXPECT_NEAR(face_area_error_mm(B, zero, a, nullptr, FaceErrorPart::Plane), 2.5, 1e-12);  // symmetric
  const std::vector<int> none, bad{2};
  EXPECT_EQ(face_area_error_mm(B, a, zero, &none), 0.0);
  EXPECT_THROW(face_area_error_mm(B, a, zero, &bad), InvalidInput);
  EXPECT_THROW(face_area_error_mm(B, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()), InvalidInput);
}

// How far an earlier region rises, split three ways: by what a frontal drawing shows (the image plane)
// and what it does not (depth); past the solver's own error there (the floor's solve); by who moved it
// (the solve of later regions, with the region's points put back as they were when done, or
// propagation, which moved its unplaced points). Pinned, no point of a done region moves, so the
// solve's share is the whole rise; unpinned, propagation moves them and the shares differ.
TEST(StudyTest, AnEarlierRegionsRiseIsSplitByWhatTheDrawingShowsTheFloorAndWhoMovedIt) {
  MIEN_REQUIRE_DATA();
  StudyOptions o = regions_with_similar();
  const StudyVariant off = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o).at(0);
  o.pin_done_regions = true;
  const StudyVariant on = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o).at(0);
  for (const StudyVariant* v : {&off, &on}) {
    ASSERT_EQ(v->earlier_region_plane_mm.size(), 6u);
    ASSERT_EQ(v->earlier_region_depth_mm.size(), 6u);
    ASSERT_EQ(v->earlier_region_over_floor_mm.size(), 6u);
    ASSERT_EQ(v->earlier_region_held_mm.size(), 6u);
  }
  double plane = 0, depth = 0, shares_differ = 0;
  for (size_t t = 0; t < 6; ++t) {
    EXPECT_GE(off.earlier_region_over_floor_mm[t], 0.0) << t;
    EXPECT_LE(off.earlier_region_over_floor_mm[t], off.earlier_region_mm[t] + 1e-12) << t;
    plane = std::max(plane, off.earlier_region_plane_mm[t]);
    depth = std::max(depth, off.earlier_region_depth_mm[t]);
    EXPECT_NEAR(on.earlier_region_held_mm[t], on.earlier_region_mm[t], 1e-12) << "target " << t << ": pinned";
    shares_differ = std::max(shares_differ, std::abs(off.earlier_region_held_mm[t] - off.earlier_region_mm[t]));
  }
  // What the study found on 40 targets (docs/ACCURACY.md, the study's eighteenth round): the earlier
  // region does not move in the image plane; what rises is its depth.
  EXPECT_LE(plane, 0.1) << "an earlier region moved in what the drawing shows (mm)";
  EXPECT_GT(depth, plane) << "mm";
  // On these six targets the rises are small (0.003 mm between the shares at most), but not nil.
  EXPECT_GT(shares_differ, 1e-4) << "propagation moved a done region's unplaced points, yet its share is nil (mm)";
  // `mien study --json` carries each split per target, as the markdown summarises them.
  const nlohmann::json j = nlohmann::json::parse(study_json({off, on}));
  ASSERT_EQ(j.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const StudyVariant& v = i == 0 ? off : on;
    EXPECT_EQ(j[i].at("variant").get<std::string>(), v.name);
    for (auto [key, want] : {std::pair{"earlier_region_mm", &v.earlier_region_mm},
                             std::pair{"earlier_region_plane_mm", &v.earlier_region_plane_mm},
                             std::pair{"earlier_region_depth_mm", &v.earlier_region_depth_mm},
                             std::pair{"earlier_region_over_floor_mm", &v.earlier_region_over_floor_mm},
                             std::pair{"earlier_region_held_mm", &v.earlier_region_held_mm}})
      EXPECT_EQ(j[i].at(key).get<std::vector<double>>(), *want) << key << ", variant " << i;
  }
}

// What the studio's Similar does by default: the database's propagation model carries
// PropagationOptions' defaults (not stored in the file), and with them the local prediction of a
// lower-lip drag in the region scope moves the upper lip too (local_link_from); the study follows
// the same default (StudyOptions::local_link). With the link cleared the lower lip moves alone.
TEST(StudyTest, ByDefaultALowerLipDragAlsoPredictsTheUpperLipAsTheStudiosSimilarDoes) {
  MIEN_REQUIRE_DATA();
  EXPECT_TRUE(StudyOptions{}.local_link);
  const Database& db = db_without_apfel();
  const Layout& L = db.portrait_layout;
  PropagationModel prop = db.propagation;
  ASSERT_EQ(prop.options.scope, PropagationScope::Region);
  const int centre = L.index_of("lip_outer_lower_3").value_or(-1);
  ASSERT_GE(centre, 0);
  const Eigen::RowVectorXd& from = db.neutral_portrait;
  Eigen::RowVectorXd to = from;
  to(2 * centre + 1) -= 0.3;  // the lower lip's centre 3 mm down: the jaw opening
  auto upper_lip_moved = [&] {
    const Eigen::RowVectorXd q = prop.propagate_local(db.frames.portraits, kLocalFrames, kLocalNoiseCm, from, to, {centre});
    double most = 0;
    for (int p : L.in_region("upper_lip")) most = std::max(most, (q - from).segment<2>(2 * p).norm());
    return most;
  };
  EXPECT_GT(upper_lip_moved(), 0.01) << "the default's lower-lip drag predicts the upper lip (cm)";
  prop.options.local_link_from.clear();
  EXPECT_EQ(upper_lip_moved(), 0.0) << "without the link the upper lip stays";
}

namespace {
// The fewest regions and units over every subset, each tried (no pruning): the brute force the
// region bound must equal. Units from the names: right_X joins left_X.
RegionBound every_subset(const Layout& portrait, const std::vector<double>& error_of_mask, double bar) {
  const std::vector<std::string> regions = portrait.regions();
  const int R = static_cast<int>(regions.size());
  RegionBound best{R + 1, R + 1};
  for (int mask = 0; mask < (1 << R); ++mask) {
    if (error_of_mask[mask] > bar) continue;
    std::set<std::string> units;
    int count = 0;
    for (int r = 0; r < R; ++r)
      if (mask >> r & 1) {
        ++count;
        const std::string& n = regions[r];
        units.insert(n.rfind("right_", 0) == 0 ? "left_" + n.substr(6) : n);
      }
    best.regions = std::min(best.regions, count);
    best.units = std::min(best.units, static_cast<int>(units.size()));
  }
  return best;
}
// The mask of regions whose every point `placed` lists.
int mask_of(const Layout& portrait, const std::vector<int>& placed) {
  const std::vector<std::string> regions = portrait.regions();
  int mask = 0;
  for (size_t r = 0; r < regions.size(); ++r) {
    const std::vector<int> pts = portrait.in_region(regions[r]);
    if (std::all_of(pts.begin(), pts.end(), [&](int p) { return std::find(placed.begin(), placed.end(), p) != placed.end(); }))
      mask |= 1 << r;
  }
  return mask;
}
}  // namespace

// The region bound is the fewest regions (and units) over all subsets, by brute force: on a made-up
// error where the fewest regions (the three of the mouth and nose) and the fewest units (both brows
// and both eyes, two pairs) are different subsets, and on a held-out frame with the real solver.
// Each subset's portrait has exactly its regions' points on the target and the rest at the start.
TEST(StudyTest, TheRegionBoundIsTheFewestRegionsOverEverySubset) {
  MIEN_REQUIRE_DATA();
  const Layout& portrait = default_portrait();
  const std::vector<std::string> regions = portrait.regions();
  ASSERT_EQ(regions.size(), 7u);
  const int R = static_cast<int>(regions.size());
  auto region_mask = [&](std::initializer_list<const char*> names) {
    int m = 0;
    for (const char* n : names) {
      const auto it = std::find(regions.begin(), regions.end(), n);
      EXPECT_NE(it, regions.end()) << n;
      m |= 1 << (it - regions.begin());
    }
    return m;
  };
  const int eyes_brows = region_mask({"left_brow", "right_brow", "left_eye", "right_eye"});
  const int mouth_nose = region_mask({"nose", "upper_lip", "lower_lip"});
  const Eigen::RowVectorXd start = Eigen::RowVectorXd::Zero(2 * portrait.size());
  const Eigen::RowVectorXd target = Eigen::RowVectorXd::Ones(2 * portrait.size());
  int bad_portraits = 0, calls = 0;
  std::vector<double> made_up(1 << R);
  for (int m = 0; m < (1 << R); ++m) made_up[m] = (m & eyes_brows) == eyes_brows || (m & mouth_nose) == mouth_nose ? 0 : 1;
  const RegionBound b = fewest_regions(
      portrait, start, target,
      [&](const Eigen::RowVectorXd& q, const std::vector<int>& placed) {
        ++calls;
        const int m = mask_of(portrait, placed);
        for (int p = 0; p < portrait.size(); ++p) {
          const bool on = std::find(placed.begin(), placed.end(), p) != placed.end();
          // Placed points come in whole regions.
          const int r = static_cast<int>(std::find(regions.begin(), regions.end(), portrait.points[p].region) - regions.begin());
          if (on != ((m >> r & 1) != 0)) ++bad_portraits;
          if (q.segment<2>(2 * p) != (on ? target : start).segment<2>(2 * p)) ++bad_portraits;
        }
        return made_up[m];
      },
      0.5);
  EXPECT_EQ(bad_portraits, 0);
  EXPECT_GT(calls, 0);
  const RegionBound brute = every_subset(portrait, made_up, 0.5);
  EXPECT_EQ(brute.regions, 3);
  EXPECT_EQ(brute.units, 2);
  EXPECT_EQ(b.regions, brute.regions);
  EXPECT_EQ(b.units, brute.units);
  // Nothing reaches the bar: one past the regions, both counts.
  const RegionBound none = fewest_regions(portrait, start, target, [](const Eigen::RowVectorXd&, const std::vector<int>&) { return 1.0; }, 0.5);
  EXPECT_EQ(none.regions, R + 1);
  EXPECT_EQ(none.units, R + 1);

  // A held-out frame of apfel, the refine solver's face error against the frame's own weights, the
  // bar 0.05 mm above the floor (every point placed), from the neutral.
  const Database& db = db_without_apfel();
  const PortraitSolver solver(db, default_kit());
  const MotionFrames test = default_frames().select_take(3, true);
  ASSERT_GT(test.size(), 0);
  const int row = test.size() / 3;
  const Eigen::VectorXd w_true = test.weights.row(row).transpose();
  const Eigen::RowVectorXd frame = test.portraits.row(row);
  const FaceKit& kit = default_kit();
  const Eigen::MatrixXd B = kit.expression_basis(kit.face_region());
  auto face_error = [&](const Eigen::RowVectorXd& q, const std::vector<int>& placed) {
    const Eigen::VectorXd d = B * (solver.solve(q, placed).expression.transpose() - w_true);
    double s = 0;
    for (Eigen::Index v = 0; v < d.size() / 3; ++v) s += d.segment<3>(3 * v).norm();
    return 10.0 * s / (d.size() / 3);
  };
  std::vector<int> all(portrait.size());
  for (int p = 0; p < portrait.size(); ++p) all[p] = p;
  const double bar = face_error(frame, all) + 0.05;
  std::vector<double> real(1 << R);
  for (int m = 0; m < (1 << R); ++m) {
    Eigen::RowVectorXd q = db.neutral_portrait;
    std::vector<int> placed;
    for (int r = 0; r < R; ++r)
      if (m >> r & 1)
        for (int p : portrait.in_region(regions[r])) q.segment<2>(2 * p) = frame.segment<2>(2 * p), placed.push_back(p);
    std::sort(placed.begin(), placed.end());
    real[m] = face_error(q, placed);
  }
  const RegionBound want = every_subset(portrait, real, bar);
  const RegionBound got = fewest_regions(portrait, db.neutral_portrait, frame, face_error, bar);
  EXPECT_EQ(got.regions, want.regions);
  EXPECT_EQ(got.units, want.units);
  EXPECT_GT(want.regions, 1) << "a frame one region cannot reach: the bound has something to find";
  EXPECT_LE(want.regions, R);
}

// Asymmetric targets (each side's weights from another frame): with a one-sided move's held other side
// weighed at 0.1 in Similar's search and regression (PropagationOptions::local_other_side) the
// ghost-lookahead user reaches more of the targets, in fewer drags all told, and ends closer than with
// every fixed point alike (1, the default) on the same 8 targets (docs/ACCURACY.md, the study's
// twenty-first round: 40 targets, reached 85% → 98%, median 11 → 10). Every action is traced.
TEST(StudyTest, WeighingTheHeldOtherSideLessReachesMoreAsymmetricTargets) {
  MIEN_REQUIRE_DATA();
  StudyOptions o = studio_scope("asymmetric", 8, 30);
  o.user = "ghost-lookahead";
  o.trace = true;
  ASSERT_EQ(o.local_other_side, 1.0) << "the default: every fixed point alike";
  int traced = 0;
  auto count = [&](const std::string& s) { traced += s.rfind("trace asymmetric", 0) == 0; };
  const auto alike = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o, count);
  o.local_other_side = 0.1;
  o.trace = false;
  const auto less = run_study(default_kit(), default_markers(), default_portrait(), default_frames(), o);
  ASSERT_EQ(alike.size(), 1u);
  ASSERT_EQ(less.size(), 1u);
  const StudyVariant &a = alike[0], &b = less[0];
  ASSERT_EQ(a.drags.size(), 8u);
  EXPECT_EQ(a.floor_mm, b.floor_mm) << "the same targets";
  EXPECT_GT(b.successes, a.successes);
  int sa = 0, sb = 0;
  for (size_t t = 0; t < a.drags.size(); ++t) sa += a.drags[t], sb += b.drags[t];
  EXPECT_LT(sb, sa);
  EXPECT_LT(b.mean_error_after.back(), a.mean_error_after.back());
  // One trace line per action: every target's actions until it reached the bar, or all of them.
  int actions = 0;
  for (int d : a.drags) actions += std::min(d, o.max_drags);
  EXPECT_EQ(traced, actions);
}
