#include "mien/deform/deform.h"

#include <Eigen/LU>

#include <algorithm>

#include "mien/core/errors.h"

namespace mien {

namespace {
double phi(double r, RbfKernel k) { return k == RbfKernel::Linear ? r : r * r * r; }
}  // namespace

MarkerDeformer::MarkerDeformer(const Eigen::MatrixXd& rest, const std::vector<int>& markers,
                               const std::vector<int>& anchors, RbfKernel kernel,
                               const std::vector<int>& movable)
    : rest_(rest), movable_(movable) {
  if (movable_.empty())
    for (int v = 0; v < rest.rows(); ++v) movable_.push_back(v);
  const int M = static_cast<int>(markers.size()), A = static_cast<int>(anchors.size());
  const int C = M + A, n = C + 4;
  if (M < 4) throw InvalidInput("deformer: need at least 4 markers");
  Eigen::MatrixXd X(C, 3);
  for (int i = 0; i < C; ++i) {
    const int v = i < M ? markers[i] : anchors[i - M];
    if (v < 0 || v >= rest.rows()) throw InvalidInput("deformer: vertex id " + std::to_string(v) + " out of range");
    X.row(i) = rest.row(v);
  }
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < C; ++i) {
    for (int j = 0; j < C; ++j) S(i, j) = phi((X.row(i) - X.row(j)).norm(), kernel);
    S(i, C) = S(C, i) = 1;
    for (int d = 0; d < 3; ++d) S(i, C + 1 + d) = S(C + 1 + d, i) = X(i, d);
  }
  Eigen::FullPivLU<Eigen::MatrixXd> lu(S);
  if (!lu.isInvertible()) throw SolverError("deformer: markers are degenerate (coincident or coplanar)");
  // Right-hand sides are marker displacements only: anchors and polynomial rows are zero.
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, M);
  rhs.topRows(M).setIdentity();
  const Eigen::MatrixXd coef = lu.solve(rhs);  // n×M
  op_.resize(movable_.size(), M);
  Eigen::RowVectorXd k(n);
  for (size_t r = 0; r < movable_.size(); ++r) {
    const int v = movable_[r];
    if (v < 0 || v >= rest.rows()) throw InvalidInput("deformer: movable vertex out of range");
    for (int i = 0; i < C; ++i) k(i) = phi((rest.row(v) - X.row(i)).norm(), kernel);
    k(C) = 1;
    k.tail<3>() = rest.row(v);
    op_.row(r) = (k * coef).cast<float>();
  }
}

Eigen::MatrixXd MarkerDeformer::displacements(const Eigen::MatrixXd& dM) const {
  if (dM.rows() != op_.cols() || dM.cols() != 3) throw InvalidInput("deformer: displacements must be M×3");
  const Eigen::MatrixXf D = op_ * dM.cast<float>();
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(rest_.rows(), 3);
  for (size_t r = 0; r < movable_.size(); ++r) out.row(movable_[r]) = D.row(r).cast<double>();
  return out;
}

Eigen::MatrixXd MarkerDeformer::deform(const Eigen::MatrixXd& dM) const {
  Eigen::MatrixXd V;
  deform_into(dM, V);
  return V;
}

void MarkerDeformer::deform_into(const Eigen::Ref<const Eigen::MatrixXd>& dM, Eigen::MatrixXd& V) const {
  if (dM.rows() != op_.cols() || dM.cols() != 3) throw InvalidInput("deformer: displacements must be M×3");
  // One product reads the operator once; then scatter onto the rest shape.
  thread_local Eigen::Matrix<float, Eigen::Dynamic, 3> D;
  D.noalias() = op_ * dM.cast<float>();
  V = rest_;
  for (size_t r = 0; r < movable_.size(); ++r) {
    const int v = movable_[r];
    V(v, 0) += D(r, 0);
    V(v, 1) += D(r, 1);
    V(v, 2) += D(r, 2);
  }
}

std::vector<int> farthest_point_sample(const Eigen::MatrixXd& V, const std::vector<int>& cand, int n) {
  std::vector<int> out;
  if (cand.empty() || n <= 0) return out;
  std::vector<double> d(cand.size(), std::numeric_limits<double>::infinity());
  size_t cur = 0;
  for (int k = 0; k < n && k < static_cast<int>(cand.size()); ++k) {
    out.push_back(cand[cur]);
    for (size_t i = 0; i < cand.size(); ++i)
      d[i] = std::min(d[i], (V.row(cand[i]) - V.row(cand[cur])).squaredNorm());
    cur = std::max_element(d.begin(), d.end()) - d.begin();
  }
  return out;
}

}  // namespace mien
