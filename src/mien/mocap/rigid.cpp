#include "mien/mocap/rigid.h"

#include <Eigen/LU>
#include <Eigen/SVD>

#include "mien/core/errors.h"

namespace mien {

Eigen::MatrixXd RigidTransform::apply(const Eigen::MatrixXd& X) const {
  return (X * R.transpose()).rowwise() + t;
}

RigidTransform kabsch(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  if (A.rows() != B.rows() || A.cols() != 3 || B.cols() != 3 || A.rows() < 3)
    throw InvalidInput("kabsch: need two matching #×3 point sets with at least 3 points");
  const Eigen::RowVector3d ca = A.colwise().mean(), cb = B.colwise().mean();
  const Eigen::Matrix3d H = (A.rowwise() - ca).transpose() * (B.rowwise() - cb);
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  // A reflection is not a head motion: flip the smallest singular direction instead.
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
  RigidTransform T;
  T.R = svd.matrixV() * D * svd.matrixU().transpose();
  T.t = cb - ca * T.R.transpose();
  return T;
}

Eigen::MatrixXd remove_head_motion(const Eigen::MatrixXd& frames, const Eigen::RowVectorXd& reference,
                                   const std::vector<int>& stable) {
  const Eigen::Index M = reference.size() / 3;
  if (frames.cols() != reference.size() || reference.size() % 3) throw InvalidInput("head motion: frame width mismatch");
  if (stable.size() < 3) throw InvalidInput("head motion: need at least 3 stable markers");
  auto as_points = [&](const Eigen::RowVectorXd& r) {
    return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(r.data(), M, 3).eval();
  };
  Eigen::MatrixXd ref_s(stable.size(), 3);
  const Eigen::MatrixXd ref = as_points(reference);
  for (size_t i = 0; i < stable.size(); ++i) ref_s.row(i) = ref.row(stable[i]);
  Eigen::MatrixXd out(frames.rows(), frames.cols());
  for (Eigen::Index f = 0; f < frames.rows(); ++f) {
    const Eigen::MatrixXd X = as_points(frames.row(f));
    Eigen::MatrixXd xs(stable.size(), 3);
    for (size_t i = 0; i < stable.size(); ++i) xs.row(i) = X.row(stable[i]);
    const Eigen::MatrixXd Y = kabsch(xs, ref_s).apply(X);
    for (Eigen::Index m = 0; m < M; ++m) out.row(f).segment<3>(3 * m) = Y.row(m);
  }
  return out;
}

}  // namespace mien
