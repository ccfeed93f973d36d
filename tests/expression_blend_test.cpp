// The blocked int16 blend of expression deltas (ExpressionDeltas::pose_into / add_to, through
// BlockedShapes) against the dense double sum it replaces: equal within the stated rounding bound.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "mien/character/blocked_shapes.h"
#include "mien/character/character.h"
#include "mien/core/errors.h"

using namespace mien;

namespace {

struct Shapes {
  int nv = 3001;  // several blocks of 512 active vertices and a partial one
  std::vector<std::string> names;
  std::vector<Eigen::MatrixXd> deltas;
  Eigen::MatrixXd rest;
  Shapes() {
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> u(-1, 1);
    rest = Eigen::MatrixXd::NullaryExpr(nv, 3, [&] { return 10 * u(rng); });
    for (int e = 0; e < 23; ++e) {  // with the zero weights below, 14–16 in use: passes of 8, 4 and 1
      names.push_back("shape" + std::to_string(e));
      Eigen::MatrixXd D = Eigen::MatrixXd::Zero(nv, 3);
      for (int v = 0; v < nv; ++v)  // each shape moves about a third of the vertices, none moves the last 300
        if (v < nv - 300 && (v * 7 + e * 13) % 3 == 0) D.row(v) << u(rng), u(rng), u(rng);
      deltas.push_back(D);
    }
  }
  Eigen::MatrixXd dense(const Eigen::VectorXd& w) const {
    Eigen::MatrixXd V = rest;
    for (int e = 0; e < w.size(); ++e) V += w(e) * deltas[e];
    return V;
  }
};

}  // namespace

TEST(ExpressionBlendTest, PoseIntoMatchesTheDenseSumAndTouchesOnlyActiveVertices) {
  const Shapes s;
  const ExpressionDeltas X(s.names, s.deltas);
  ASSERT_LT(X.active().size(), static_cast<size_t>(s.nv));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::MatrixXd V;  // empty: sized to rest by the first call
  for (int trial = 0; trial < 5; ++trial) {
    Eigen::VectorXd w(23);
    for (int e = 0; e < 23; ++e) w(e) = (e + trial) % 3 == 0 ? 0.0 : u(rng);  // zeros are skipped
    X.pose_into(s.rest, w, V);  // reuses V: what the last call wrote must all be overwritten
    const Eigen::MatrixXd ref = s.dense(w);
    const double bound = X.sum_error_bound(w) + 1e-5;  // int16 rounding + float sums
    EXPECT_LT(bound, 2e-4) << "half a step of |Δ| ≤ 1 over 16 shapes";
    EXPECT_LT((V - ref).cwiseAbs().maxCoeff(), bound) << "trial " << trial;
    EXPECT_EQ(V.bottomRows(300), s.rest.bottomRows(300)) << "vertices no shape moves are the rest shape exactly";
    Eigen::MatrixXd A = s.rest;
    X.add_to(A, w);
    EXPECT_LT((A - ref).cwiseAbs().maxCoeff(), bound);
  }
  X.pose_into(s.rest, Eigen::VectorXd::Zero(23), V);
  EXPECT_EQ(V, s.rest) << "all weights 0: the rest shape, exactly";
}

TEST(ExpressionBlendTest, BadSizesAreRejected) {
  const Shapes s;
  const ExpressionDeltas X(s.names, s.deltas);
  Eigen::MatrixXd V;
  EXPECT_THROW(X.pose_into(s.rest, Eigen::VectorXd::Zero(22), V), InvalidInput);
  EXPECT_THROW(X.pose_into(s.rest.topRows(10), Eigen::VectorXd::Zero(23), V), InvalidInput);
  Eigen::MatrixXd small = s.rest.topRows(10);
  EXPECT_THROW(X.add_to(small, Eigen::VectorXd::Zero(23)), InvalidInput);
  EXPECT_THROW(X.pose_from_sum(s.rest, Eigen::VectorXf::Zero(5), V), InvalidInput);
}

// The store itself: slots are a permutation of the vertices, blocks keep only the shapes that move
// them (so the store is much smaller than the float basis), and the sum in slot order equals the
// float one within the bound.
TEST(ExpressionBlendTest, BlockedShapesKeepOnlyTheShapesThatMoveABlock) {
  const int n = 203, E = 70;  // more than 64 shapes: the support masks take two words
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-2, 2);
  Eigen::MatrixXf B = Eigen::MatrixXf::Zero(3 * n, E);
  for (int e = 0; e < E; ++e)
    for (int v = 0; v < n; ++v)
      if ((v / 10 + e) % 5 == 0) B.middleRows(3 * v, 3).col(e) << u(rng), u(rng), u(rng);  // each shape: a fifth
  const BlockedShapes S(B);
  std::vector<int> sorted = S.order();
  std::sort(sorted.begin(), sorted.end());
  for (int v = 0; v < n; ++v) ASSERT_EQ(sorted[v], v);
  EXPECT_EQ(S.sum_size() % (3 * BlockedShapes::kBlock), 0);
  EXPECT_GE(S.sum_size(), 3 * n);
  EXPECT_LT(S.bytes(), B.size() * sizeof(float) / 4) << "a fifth of the entries, half the bytes each";
  Eigen::VectorXd w = Eigen::VectorXd::NullaryExpr(E, [&] { return double(u(rng)) / 2; });
  w(5) = 0;
  Eigen::VectorXf d;
  S.sum(w, d);
  const Eigen::VectorXf ref = B * w.cast<float>();
  double err = 0;
  for (int s = 0; s < n; ++s)
    for (int k = 0; k < 3; ++k) err = std::max(err, double(std::abs(d(3 * s + k) - ref(3 * S.order()[s] + k))));
  EXPECT_LT(err, S.error_bound(w) + 1e-5);
  EXPECT_GT(err, 0) << "int16 rounding shows (the test would not see a float store)";
  Eigen::VectorXf dp;  // the loop machines without AVX2 run
  S.sum_portable(w, dp);
  ASSERT_EQ(dp.size(), d.size());
  EXPECT_LT((dp - d).cwiseAbs().maxCoeff(), 1e-5) << "the portable loop gives the same sum";
  for (Eigen::Index r = 3 * n; r < d.size(); ++r) EXPECT_EQ(d(r), 0) << "padding stays 0";
  EXPECT_THROW(S.sum(Eigen::VectorXd::Zero(E - 1), d), InvalidInput);
  Eigen::MatrixXf nan = B;
  nan(7, 3) = std::nanf("");
  EXPECT_THROW(BlockedShapes{nan}, InvalidInput);
  const BlockedShapes none(Eigen::MatrixXf(0, 0));  // nothing moves: an empty sum
  none.sum(Eigen::VectorXd(), d);
  EXPECT_EQ(d.size(), 0);
}
