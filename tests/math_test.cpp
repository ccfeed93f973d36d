// PCA, search and blending, rigid alignment: against brute force and invariants.
#include <Eigen/Geometry>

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
