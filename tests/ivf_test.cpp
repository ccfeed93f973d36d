// mien's IVF index (src/mien/search/ivf.h) against brute force.
#include <gtest/gtest.h>

#include <random>

#include "helpers.h"
#include "mien/core/errors.h"
#include "mien/search/ivf.h"
#include "mien/search/search.h"

using namespace mien;

namespace {
// Clustered points in 12-D, like PCA coefficients of motion: 40 clusters of different spreads.
Eigen::MatrixXd clustered(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  const Eigen::MatrixXd centres = 5 * test::gaussian(40, 12, seed + 1);
  Eigen::MatrixXd P(n, 12);
  for (int i = 0; i < n; ++i) {
    const int c = i % 40;
    for (int d = 0; d < 12; ++d) P(i, d) = centres(c, d) + (0.3 + 0.02 * c) * g(rng);
  }
  return P;
}
}  // namespace

TEST(IvfTest, ProbingEveryCellIsTheBruteForceAnswer) {
  const Eigen::MatrixXd P = clustered(6000, 1);
  const IvfIndex ivf(P, IvfIndex::Options{});
  EXPECT_EQ(ivf.size(), 6000);
  EXPECT_EQ(ivf.lists(), 310) << "4·√N cells";
  const Eigen::MatrixXd Q = clustered(50, 9);
  for (int i = 0; i < Q.rows(); ++i) {
    const Neighbors a = ivf.query(Q.row(i), 5, ivf.lists()), b = knn_brute_force(P, Q.row(i), 5);
    ASSERT_EQ(a.index, b.index) << "query " << i;
    for (int j = 0; j < 5; ++j) EXPECT_NEAR(a.distance[j], b.distance[j], 1e-5 * (1 + b.distance[j]));
  }
}

TEST(IvfTest, EveryStoredPointIsFoundInItsOwnCell) {
  const Eigen::MatrixXd P = clustered(3000, 2);
  const IvfIndex ivf(P, IvfIndex::Options{});
  for (int i = 0; i < P.rows(); ++i) {
    const Neighbors n = ivf.query(P.row(i), 1, 1);  // its cell is the one of the nearest centre
    ASSERT_EQ(n.index.size(), 1u);
    EXPECT_EQ(n.distance[0], 0) << "point " << i;
  }
}

TEST(IvfTest, NoisyQueriesFindMostTrueNeighboursAndMoreWithMoreProbes) {
  const Eigen::MatrixXd P = clustered(20000, 3);
  const IvfIndex ivf(P, IvfIndex::Options{});
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 0.1);
  std::vector<double> recall;
  for (int probes : {1, 8, ivf.lists()}) {
    int hit = 0, total = 0;
    for (int i = 0; i < 200; ++i) {
      Eigen::RowVectorXd q = P.row((i * 97) % P.rows());
      for (int d = 0; d < q.size(); ++d) q(d) += g(rng);
      const Neighbors a = ivf.query(q, 3, probes), b = knn_brute_force(P, q, 3);
      for (int x : b.index) hit += std::count(a.index.begin(), a.index.end(), x), ++total;
    }
    recall.push_back(double(hit) / total);
  }
  EXPECT_LT(recall[0], recall[1]);
  EXPECT_GE(recall[1], 0.95) << "the default probes";
  EXPECT_EQ(recall[2], 1.0);
}

TEST(IvfTest, ThePortableLoopAnswersAsTheVectorOne) {
  // Machines without AVX2 run the plain scan: the same cells and neighbours (a cell list whose
  // size is not a multiple of 8 exercises the vector loop's tail).
  const Eigen::MatrixXd P = clustered(5003, 4);
  const IvfIndex ivf(P, IvfIndex::Options{});
  const Eigen::MatrixXd Q = clustered(60, 11);
  for (int probes : {1, 3, 8}) {
    for (int i = 0; i < Q.rows(); ++i) {
      const Neighbors a = ivf.query(Q.row(i), 4, probes), b = ivf.query_portable(Q.row(i), 4, probes);
      ASSERT_EQ(a.index, b.index) << "query " << i << ", probes " << probes;
      for (size_t j = 0; j < a.distance.size(); ++j) EXPECT_EQ(a.distance[j], b.distance[j]);
    }
  }
}

TEST(IvfTest, BadInputIsRefused) {
  EXPECT_THROW(IvfIndex(Eigen::MatrixXd(0, 3), IvfIndex::Options{}), InvalidInput);
  Eigen::MatrixXd P = test::gaussian(100, 3, 1);
  IvfIndex::Options bad;
  bad.probes = 0;
  EXPECT_THROW(IvfIndex(P, bad), InvalidInput);
  const IvfIndex ivf(P, IvfIndex::Options{});
  EXPECT_THROW(ivf.query(Eigen::RowVectorXd::Zero(2), 3), InvalidInput);
  EXPECT_THROW(ivf.query(Eigen::RowVector3d(0, std::nan(""), 0), 3), InvalidInput);
  EXPECT_EQ(ivf.query(Eigen::RowVector3d::Zero(), 0).index.size(), 0u);
  P(5, 1) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(IvfIndex(P, IvfIndex::Options{}), InvalidInput);
}
