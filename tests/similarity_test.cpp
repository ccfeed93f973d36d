// umeyama<D>: the shared least-squares similarity, against transforms known by construction.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "mien/core/errors.h"
#include "mien/core/similarity.h"

using namespace mien;

namespace {

Eigen::MatrixXd random_points(int n, int d, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 3);
  return Eigen::MatrixXd::NullaryExpr(n, d, [&] { return g(rng); });
}

}  // namespace

TEST(SimilarityTest, RecoversAKnownSimilarityIn2DAnd3D) {
  const Eigen::MatrixXd A3 = random_points(40, 3, 1);
  SimilarityTransform<3> T3;
  T3.scale = 1.7;
  T3.rotation = Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  T3.translation << 4, -1, 2.5;
  const SimilarityTransform<3> F3 = umeyama<3>(A3, T3.apply(A3));
  EXPECT_NEAR(F3.scale, 1.7, 1e-12);
  EXPECT_LT((F3.rotation - T3.rotation).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((F3.translation - T3.translation).cwiseAbs().maxCoeff(), 1e-12);

  const Eigen::MatrixXd A2 = random_points(30, 2, 2);
  SimilarityTransform<2> T2;
  T2.scale = 0.4;
  T2.rotation = Eigen::Rotation2Dd(-2.2).toRotationMatrix();
  T2.translation << -7, 3;
  const SimilarityTransform<2> F2 = umeyama<2>(A2, T2.apply(A2));
  EXPECT_NEAR(F2.scale, 0.4, 1e-12);
  EXPECT_LT((F2.linear() - T2.linear()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((F2.translation - T2.translation).cwiseAbs().maxCoeff(), 1e-12);
}

// Weights: points of weight 0 do not count; an outlier of weight 0 leaves the exact answer.
TEST(SimilarityTest, ZeroWeightPointsDoNotCount) {
  const Eigen::MatrixXd A = random_points(20, 3, 3);
  SimilarityTransform<3> T;
  T.scale = 2;
  T.translation << 1, 2, 3;
  Eigen::MatrixXd B = T.apply(A);
  B.row(5) += Eigen::RowVector3d(50, -20, 9);
  Eigen::VectorXd w = Eigen::VectorXd::Ones(20);
  w(5) = 0;
  const SimilarityTransform<3> F = umeyama<3>(A, B, w);
  EXPECT_NEAR(F.scale, 2, 1e-12);
  EXPECT_LT((F.translation - T.translation).cwiseAbs().maxCoeff(), 1e-11);
  EXPECT_GT((umeyama<3>(A, B).translation - T.translation).norm(), 0.5) << "unweighted, the outlier pulls";
}

// A mirrored point set has no rotation taking it onto the original: the answer is a proper
// rotation (det +1), never a reflection.
TEST(SimilarityTest, AMirrorGivesAProperRotation) {
  const Eigen::MatrixXd A = random_points(25, 3, 4);
  Eigen::MatrixXd B = A;
  B.col(0) *= -1;
  EXPECT_NEAR(umeyama<3>(A, B).rotation.determinant(), 1, 1e-12);
  const Eigen::MatrixXd A2 = random_points(25, 2, 5);
  Eigen::MatrixXd B2 = A2;
  B2.col(1) *= -1;
  EXPECT_NEAR(umeyama<2>(A2, B2).rotation.determinant(), 1, 1e-12);
}

TEST(SimilarityTest, BadInputIsRefused) {
  const Eigen::MatrixXd A = random_points(5, 3, 6);
  EXPECT_THROW(umeyama<3>(A, A.topRows(4)), InvalidInput);
  EXPECT_THROW(umeyama<2>(A, A), InvalidInput);
  EXPECT_THROW(umeyama<3>(A, A, Eigen::VectorXd::Zero(5)), InvalidInput);
  EXPECT_THROW(umeyama<3>(A, A, Eigen::VectorXd::Ones(4)), InvalidInput);
}
