#pragma once
// Principal component analysis, one row per sample, components by descending variance.
#include <Eigen/Core>

namespace mien {

struct PcaModel {
  Eigen::RowVectorXd mean;      ///< 1×D.
  Eigen::MatrixXd basis;        ///< D×k orthonormal columns, by descending variance.
  Eigen::VectorXd variance;     ///< k variances of the kept components.
  Eigen::VectorXd spectrum;     ///< all D variances, descending (for reporting).

  int dims() const { return static_cast<int>(basis.cols()); }
  /// Fraction of the total variance the kept components explain, in [0,1].
  double variance_kept() const;
  /// Returns the coefficients of each row of X: #X×k.
  Eigen::MatrixXd project(const Eigen::MatrixXd& X) const;
  /// Returns samples from coefficients: #C×D.
  Eigen::MatrixXd reconstruct(const Eigen::MatrixXd& C) const;
  /// Returns a copy keeping only the first k components.
  PcaModel truncated(int k) const;
};

/// Fits PCA to the rows of X (#samples×D) keeping k components (k ≤ D).
/// Uses the D×D covariance's eigen-decomposition. Throws SolverError if it fails.
PcaModel fit_pca(const Eigen::MatrixXd& X, int k);

/// Returns the smallest k whose components explain at least `fraction` of the variance.
int components_for_variance(const PcaModel& full, double fraction);

}  // namespace mien
