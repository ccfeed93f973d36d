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
  // reaches the solver's floor.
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

// Library parts pinned by their click are released region by region when the user edits them
// (the studio's "release region", counted as an action): without it every pinned library point
// must be re-placed one by one.
TEST(StudyTest, ReleasingALibraryPartBeforeEditingItTakesFewerActions) {
  MIEN_REQUIRE_DATA();
  StudyOptions o;
  o.targets = 2;
  o.max_drags = 30;
  o.protocols = {"basic"};
  o.symmetric = false;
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
