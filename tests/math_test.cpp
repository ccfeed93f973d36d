// PCA, search and blending, rigid alignment: against brute force and invariants.
#include <Eigen/Geometry>

#include <algorithm>
#include <numeric>
#include <random>

#include "helpers.h"
#include "mien/core/errors.h"
#include "mien/mocap/rigid.h"
#include "mien/pca/pca.h"
#include "mien/search/search.h"

using namespace mien;

TEST(PcaTest, DescendingVarianceOrthonormalAndReconstructs) {
  // Anisotropic data: column scales 5, 4, ..., so the spectrum is known in order.
  Eigen::MatrixXd X = test::gaussian(2000, 6, 11);
  for (int j = 0; j < 6; ++j) X.col(j) *= 6 - j;
  const PcaModel full = fit_pca(X, 6);
  for (int i = 0; i + 1 < 6; ++i) EXPECT_GE(full.variance(i), full.variance(i + 1));
  EXPECT_TRUE((full.basis.transpose() * full.basis).isIdentity(1e-10));
  EXPECT_TRUE(full.reconstruct(full.project(X)).isApprox(X, 1e-10));
  EXPECT_NEAR(full.variance_kept(), 1.0, 1e-12);
  const PcaModel two = full.truncated(2);
  EXPECT_NEAR(two.variance_kept(), (36.0 + 25.0) / (36 + 25 + 16 + 9 + 4 + 1), 0.03);
  // Truncation keeps the best rank-2 subspace: the first principal axis is x.
  EXPECT_GT(std::abs(two.basis(0, 0)), 0.99);
  EXPECT_EQ(components_for_variance(full, 0.999999), 6);
  EXPECT_EQ(components_for_variance(full, 0.0), 1);
}

TEST(SearchTest, KdTreeMatchesBruteForce) {
  const Eigen::MatrixXd P = test::gaussian(5000, 10, 42);
  const KdTree tree(P);
  const Eigen::MatrixXd Q = test::gaussian(200, 10, 43);
  for (int i = 0; i < Q.rows(); ++i) {
    const Neighbors a = tree.query(Q.row(i), 3), b = knn_brute_force(P, Q.row(i), 3);
    ASSERT_EQ(a.index, b.index) << "query " << i;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(a.distance[k], b.distance[k], 1e-12);
    EXPECT_NEAR(b.distance[0], (P.row(b.index[0]) - Q.row(i)).norm(), 1e-12);  // not squared
  }
  EXPECT_THROW(tree.query(Eigen::RowVectorXd::Zero(3), 3), InvalidInput);
}

TEST(SearchTest, ColumnSubsetKnnIsTheBruteForceBitForBit) {
  // Data like a region's portraits: a few directions of motion plus a little noise, with
  // duplicated rows (ties between frames) and a constant column.
  const int N = 3000, D = 30;
  Eigen::MatrixXd X = test::gaussian(N, 4, 7) * test::gaussian(4, D, 8) + 0.01 * test::gaussian(N, D, 9);
  for (int i = 0; i < 300; ++i) X.row(N - 1 - i) = X.row(i * 7);
  X.col(5).setConstant(0.25);
  const ColumnSubsetKnn index(X, /*max_cached=*/3);
  std::mt19937 rng(3);
  const Eigen::MatrixXd noise = test::gaussian(120, D, 10);
  int ties = 0;
  for (int t = 0; t < 120; ++t) {
    // Column subsets of every size, in a shuffled order (the order of the sums).
    std::vector<int> cols(D);
    std::iota(cols.begin(), cols.end(), 0);
    std::shuffle(cols.begin(), cols.end(), rng);
    cols.resize(1 + t % D);
    if (t % 10 == 0) cols = {5};  // a constant column: every point ties
    Eigen::RowVectorXd q = X.row((t * 131) % N);
    if (t % 3 == 1) q += 0.05 * noise.row(t);  // near the data
    if (t % 3 == 2) q += 3.0 * noise.row(t);   // off it
    for (int k : {1, 3, 7}) {
      const Neighbors a = index.query(q, cols, k), b = knn_columns_brute_force(X, q, cols, k);
      ASSERT_EQ(a.index, b.index) << "query " << t << ", " << cols.size() << " columns, k " << k;
      ASSERT_EQ(a.distance, b.distance) << "query " << t;  // the same sums: equal, not just close
      ties += b.distance.size() > 1 && b.distance[0] == b.distance[1];
      const Neighbors again = index.query(q, cols, k);  // the last-query cache
      ASSERT_EQ(again.index, a.index);
    }
  }
  EXPECT_GT(ties, 10);  // the duplicated rows and the constant column did produce ties
  // The brute force ranks by squared distance in the order given, ties to the lower row.
  const Neighbors c = knn_columns_brute_force(X, Eigen::RowVectorXd::Constant(D, 0.25), {5}, 2);
  EXPECT_EQ(c.index, (std::vector<int>{0, 1}));
  EXPECT_EQ(c.distance[0], 0.0);
  EXPECT_THROW(index.query(Eigen::RowVectorXd::Zero(3), {0}, 3), InvalidInput);
  EXPECT_THROW(index.query(Eigen::RowVectorXd::Zero(D), {D}, 3), InvalidInput);
  EXPECT_THROW(index.query(Eigen::RowVectorXd::Zero(D), {}, 3), InvalidInput);
}

TEST(SearchTest, IdwWeightsSumToOneAndFavourTheNearest) {
  const auto w = idw_weights({0.5, 1.0, 2.0});
  EXPECT_NEAR(w[0] + w[1] + w[2], 1.0, 1e-15);
  EXPECT_GT(w[0], w[1]);
  EXPECT_GT(w[1], w[2]);
  EXPECT_NEAR(w[0] / w[1], 2.0, 1e-12);
  const auto exact = idw_weights({0.3, 0.0, 1.0});  // exact match: weight 1, no division by zero
  EXPECT_EQ(exact[1], 1.0);
  EXPECT_EQ(exact[0], 0.0);
  const Eigen::MatrixXd X = test::gaussian(4, 5, 1);
  const Eigen::RowVectorXd b = blend_rows(X, {2, 0}, {0.25, 0.75});
  EXPECT_TRUE(b.isApprox(0.25 * X.row(2) + 0.75 * X.row(0)));
}

TEST(RigidTest, RandomRigidMotionsAreRemoved) {
  const int M = 30;
  const Eigen::MatrixXd ref = test::gaussian(M, 3, 5) * 5.0;
  Eigen::RowVectorXd reference(3 * M);
  for (int m = 0; m < M; ++m) reference.segment<3>(3 * m) = ref.row(m);
  // Frames: the reference plus a small local deformation of non-stable markers, then moved.
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  const std::vector<int> stable{0, 1, 2, 3, 4, 5};
  const int F = 50;
  Eigen::MatrixXd truth(F, 3 * M), moved(F, 3 * M);
  for (int f = 0; f < F; ++f) {
    Eigen::MatrixXd X = ref;
    for (int m = 6; m < M; ++m) X.row(m) += 0.3 * Eigen::RowVector3d(u(rng), u(rng), u(rng));
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(u(rng) * M_PI, Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix();
    const Eigen::RowVector3d t(10 * u(rng), 10 * u(rng), 10 * u(rng));
    const Eigen::MatrixXd Y = (X * R.transpose()).rowwise() + t;
    for (int m = 0; m < M; ++m) {
      truth.row(f).segment<3>(3 * m) = X.row(m);
      moved.row(f).segment<3>(3 * m) = Y.row(m);
    }
  }
  const Eigen::MatrixXd aligned = remove_head_motion(moved, reference, stable);
  EXPECT_LT((aligned - truth).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(RigidTest, KabschNeverReflects) {
  Eigen::MatrixXd A = test::gaussian(10, 3, 2);
  Eigen::MatrixXd B = A;
  B.col(0) *= -1;  // a mirror image: the best proper rotation is not a reflection
  const RigidTransform T = kabsch(A, B);
  EXPECT_NEAR(T.R.determinant(), 1.0, 1e-12);
}
