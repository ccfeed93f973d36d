#include "mien/pca/pca.h"

#include <Eigen/Eigenvalues>
#include <algorithm>

#include "mien/core/errors.h"

namespace mien {

double PcaModel::variance_kept() const {
  const double total = spectrum.sum();
  return total > 0 ? variance.sum() / total : 1.0;
}

Eigen::MatrixXd PcaModel::project(const Eigen::MatrixXd& X) const {
  return (X.rowwise() - mean) * basis;
}

Eigen::MatrixXd PcaModel::reconstruct(const Eigen::MatrixXd& C) const {
  return (C * basis.transpose()).rowwise() + mean;
}

PcaModel PcaModel::truncated(int k) const {
  PcaModel m = *this;
  m.basis = basis.leftCols(k);
  m.variance = variance.head(k);
  return m;
}

PcaModel fit_pca(const Eigen::MatrixXd& X, int k) {
  const int D = static_cast<int>(X.cols());
  if (X.rows() < 2) throw InvalidInput("PCA needs at least 2 samples");
  if (k < 0 || k > D) throw InvalidInput("PCA: k must be in [0, D]");
  PcaModel m;
  m.mean = X.colwise().mean();
  // Covariance by blocks of rows (a symmetric rank update each): no #X×D centred copy, which at
  // 10^6 frames is a GB of page faults, and half the flops of a full product.
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(D, D);
  constexpr Eigen::Index kBlock = 4096;
  for (Eigen::Index r0 = 0; r0 < X.rows(); r0 += kBlock) {
    const Eigen::Index nb = std::min(kBlock, X.rows() - r0);
    const Eigen::MatrixXd Xc = X.middleRows(r0, nb).rowwise() - m.mean;
    C.selfadjointView<Eigen::Lower>().rankUpdate(Xc.transpose());
  }
  C = C.selfadjointView<Eigen::Lower>();
  C /= static_cast<double>(X.rows() - 1);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
  if (es.info() != Eigen::Success) throw SolverError("PCA: eigen-decomposition failed");
  // Eigen returns ascending eigenvalues; PCA wants descending.
  m.spectrum = es.eigenvalues().reverse().cwiseMax(0.0);
  m.variance = m.spectrum.head(k);
  m.basis = es.eigenvectors().rowwise().reverse().leftCols(k);
  // A deterministic sign: the largest-magnitude entry of each component is positive.
  for (int j = 0; j < k; ++j) {
    Eigen::Index i;
    m.basis.col(j).cwiseAbs().maxCoeff(&i);
    if (m.basis(i, j) < 0) m.basis.col(j) *= -1;
  }
  return m;
}

int components_for_variance(const PcaModel& full, double fraction) {
  const double total = full.spectrum.sum();
  double acc = 0;
  for (int i = 0; i < full.spectrum.size(); ++i) {
    acc += full.spectrum(i);
    if (acc >= fraction * total) return i + 1;
  }
  return static_cast<int>(full.spectrum.size());
}

}  // namespace mien
