// augment_frames: exact blends (portraits and markers from the blended weights), determinism.
#include "mien/mocap/augment.h"

#include <gtest/gtest.h>

#include <set>

#include "default_data.h"
#include "mien/core/errors.h"

namespace mien {
namespace {

// Synthetic frames whose rows are linear in the weights: p = p0 + W·Bpᵀ, m = m0 + W·Bmᵀ.
struct Linear {
  Eigen::RowVectorXd p0, m0;
  Eigen::MatrixXd Bp, Bm;
  MotionFrames frames;
};
Linear linear_frames(int n, unsigned seed) {
  Linear L;
  L.p0 = test::gaussian(1, 8, seed);
  L.m0 = test::gaussian(1, 9, seed + 1);
  L.Bp = test::gaussian(8, 5, seed + 2);
  L.Bm = test::gaussian(9, 5, seed + 3);
  L.frames.weights = (test::gaussian(n, 5, seed + 4).array().abs() * 0.3).matrix();
  L.frames.portraits = (L.frames.weights * L.Bp.transpose()).rowwise() + L.p0;
  L.frames.markers = (L.frames.weights * L.Bm.transpose()).rowwise() + L.m0;
  L.frames.take_names = {"a", "b"};
  for (int i = 0; i < n; ++i) {
    L.frames.take.push_back(i % 2);
    L.frames.frame.push_back(i);
  }
  return L;
}

TEST(AugmentTest, BlendsAreExactOnALinearModel) {
  const Linear L = linear_frames(40, 3);
  const MotionFrames a = augment_frames(L.frames, 500, 11);
  ASSERT_EQ(a.size(), 500);
  EXPECT_EQ(a.portraits.topRows(40), L.frames.portraits);
  const Eigen::MatrixXd P = (a.weights * L.Bp.transpose()).rowwise() + L.p0;
  const Eigen::MatrixXd M = (a.weights * L.Bm.transpose()).rowwise() + L.m0;
  EXPECT_LT((P - a.portraits).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((M - a.markers).cwiseAbs().maxCoeff(), 1e-12);
  // Convex: every blended weight lies within the real weights' per-column range.
  const Eigen::RowVectorXd lo = L.frames.weights.colwise().minCoeff(), hi = L.frames.weights.colwise().maxCoeff();
  for (int r = 40; r < 500; ++r) {
    EXPECT_TRUE(((a.weights.row(r) - lo).array() >= -1e-15).all()) << r;
    EXPECT_TRUE(((hi - a.weights.row(r)).array() >= -1e-15).all()) << r;
    EXPECT_EQ(a.take[r], 2);
    EXPECT_EQ(a.frame[r], r);
  }
  EXPECT_EQ(a.take_names.back(), "augmented");
  // A blend is not a copy of a real frame.
  int copies = 0;
  for (int r = 40; r < 500; ++r)
    for (int i = 0; i < 40; ++i) copies += (a.weights.row(r) - L.frames.weights.row(i)).norm() < 1e-12;
  EXPECT_EQ(copies, 0);
}

TEST(AugmentTest, DeterministicForASeed) {
  const Linear L = linear_frames(30, 5);
  const MotionFrames a = augment_frames(L.frames, 200, 7), b = augment_frames(L.frames, 200, 7);
  const MotionFrames c = augment_frames(L.frames, 200, 8);
  EXPECT_EQ(a.portraits, b.portraits);
  EXPECT_EQ(a.markers, b.markers);
  EXPECT_EQ(a.weights, b.weights);
  EXPECT_GT((a.portraits.bottomRows(170) - c.portraits.bottomRows(170)).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(AugmentTest, SmallerTargetIsADistinctOrderedSubset) {
  const Linear L = linear_frames(50, 9);
  const MotionFrames a = augment_frames(L.frames, 20, 1);
  ASSERT_EQ(a.size(), 20);
  std::set<int> seen;
  for (int r = 0; r < 20; ++r) {
    const int i = a.frame[r];  // frame numbers are the rows here
    EXPECT_TRUE(seen.insert(i).second);
    if (r) {
      EXPECT_GT(i, a.frame[r - 1]);
    }
    EXPECT_EQ(a.portraits.row(r), L.frames.portraits.row(i));
    EXPECT_EQ(a.take[r], L.frames.take[i]);
  }
  EXPECT_EQ(augment_frames(L.frames, 50, 1).portraits, L.frames.portraits);
}

TEST(AugmentTest, BadInput) {
  const Linear L = linear_frames(5, 1);
  EXPECT_THROW(augment_frames(L.frames, 0, 1), InvalidInput);
  EXPECT_THROW(augment_frames(L.frames.rows({0}), 10, 1), InvalidInput);
}

// On the default face: an augmented frame's portrait and markers equal those the face kit gives
// for its blended weights.
TEST(AugmentTest, PortraitsMatchTheFaceKitOnDefaultData) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = test::default_kit();
  const MotionFrames& real = test::default_frames();
  const int n = real.size();
  const MotionFrames a = augment_frames(real, n + 300, 42);
  const Eigen::MatrixXd W = a.weights.bottomRows(300);
  const Eigen::MatrixXd X = kit.pose_vertices(W, test::default_portrait().vertices());
  const Eigen::MatrixXd M = kit.pose_vertices(W, test::default_markers().vertices());
  double err = 0;
  for (int i = 0; i < test::default_portrait().size(); ++i)
    err = std::max(err, (X.middleCols(3 * i, 2) - a.portraits.bottomRows(300).middleCols(2 * i, 2)).cwiseAbs().maxCoeff());
  EXPECT_LT(err, 1e-9);
  EXPECT_LT((M - a.markers.bottomRows(300)).cwiseAbs().maxCoeff(), 1e-9);
  // The blends move the face: they are not all the neutral pose.
  EXPECT_GT((a.portraits.bottomRows(300).rowwise() - a.portraits.row(0)).cwiseAbs().maxCoeff(), 0.1);
}

}  // namespace
}  // namespace mien
