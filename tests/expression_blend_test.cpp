// The blocked float blend of expression deltas (ExpressionDeltas::pose_into / add_to) against
// the dense double sum it replaces.
#include <gtest/gtest.h>

#include <random>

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
    EXPECT_LT((V - ref).cwiseAbs().maxCoeff(), 1e-5) << "trial " << trial << ": float sums within float tolerance";
    EXPECT_EQ(V.bottomRows(300), s.rest.bottomRows(300)) << "vertices no shape moves are the rest shape exactly";
    Eigen::MatrixXd A = s.rest;
    X.add_to(A, w);
    EXPECT_LT((A - ref).cwiseAbs().maxCoeff(), 1e-5);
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
