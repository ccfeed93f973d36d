#include "mien/core/similarity.h"

#include <Eigen/LU>
#include <Eigen/SVD>

#include "mien/core/errors.h"

namespace mien {

template <int D>
Eigen::MatrixXd SimilarityTransform<D>::apply(const Eigen::MatrixXd& X) const {
  return ((scale * X * rotation.transpose()).rowwise() + translation.transpose()).eval();
}

template <int D>
SimilarityTransform<D> umeyama(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::VectorXd& weights) {
  using Mat = Eigen::Matrix<double, D, D>;
  using Row = Eigen::Matrix<double, 1, D>;
  if (A.cols() != D || B.cols() != D || A.rows() != B.rows() || A.rows() == 0)
    throw InvalidInput("similarity: need two matching non-empty point sets of dimension " + std::to_string(D));
  const Eigen::VectorXd w = weights.size() ? weights : Eigen::VectorXd::Ones(A.rows());
  if (w.size() != A.rows()) throw InvalidInput("similarity: one weight per point needed");
  const double W = w.sum();
  if (!(W > 0)) throw InvalidInput("similarity: the weights do not sum to a positive number");
  const Row ma = (w.asDiagonal() * A).colwise().sum() / W;
  const Row mb = (w.asDiagonal() * B).colwise().sum() / W;
  const Eigen::MatrixXd a = A.rowwise() - ma, b = B.rowwise() - mb;
  const Mat C = b.transpose() * w.asDiagonal() * a / W;
  Eigen::JacobiSVD<Mat> svd(C, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat S = Mat::Identity();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) S(D - 1, D - 1) = -1;
  SimilarityTransform<D> T;
  T.rotation = svd.matrixU() * S * svd.matrixV().transpose();
  const double var_a = (w.asDiagonal() * a.rowwise().squaredNorm()).sum() / W;
  T.scale = var_a > 0 ? (svd.singularValues().asDiagonal() * S).trace() / var_a : 1.0;
  T.translation = mb.transpose() - T.scale * T.rotation * ma.transpose();
  return T;
}

template struct SimilarityTransform<2>;
template struct SimilarityTransform<3>;
template SimilarityTransform<2> umeyama<2>(const Eigen::MatrixXd&, const Eigen::MatrixXd&, const Eigen::VectorXd&);
template SimilarityTransform<3> umeyama<3>(const Eigen::MatrixXd&, const Eigen::MatrixXd&, const Eigen::VectorXd&);

}  // namespace mien
