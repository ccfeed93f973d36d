#pragma once
// The similarity (scale, rotation, translation) that best maps one point set onto another: the
// one alignment the character fit (3D), the photo panel (2D) and the tests share.
#include <Eigen/Core>

namespace mien {

/// x ↦ s·R·x + t in D dimensions.
template <int D>
struct SimilarityTransform {
  double scale = 1;
  Eigen::Matrix<double, D, D> rotation = Eigen::Matrix<double, D, D>::Identity();
  Eigen::Matrix<double, D, 1> translation = Eigen::Matrix<double, D, 1>::Zero();
  /// Returns the transform of the rows of X (#X×D).
  Eigen::MatrixXd apply(const Eigen::MatrixXd& X) const;
  /// s·R, the linear part.
  Eigen::Matrix<double, D, D> linear() const { return scale * rotation; }
};

/// Weighted Umeyama (1991): the similarity taking the rows of A onto the rows of B (both #×D)
/// in weighted least squares, with a proper rotation (a reflection is turned into the nearest
/// rotation). w: one weight per row, empty = all 1. Throws InvalidInput on mismatched sizes or
/// no positive total weight.
template <int D>
SimilarityTransform<D> umeyama(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::VectorXd& w = {});

extern template struct SimilarityTransform<2>;
extern template struct SimilarityTransform<3>;
extern template SimilarityTransform<2> umeyama<2>(const Eigen::MatrixXd&, const Eigen::MatrixXd&, const Eigen::VectorXd&);
extern template SimilarityTransform<3> umeyama<3>(const Eigen::MatrixXd&, const Eigen::MatrixXd&, const Eigen::VectorXd&);

}  // namespace mien
