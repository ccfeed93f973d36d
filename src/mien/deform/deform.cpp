#include "mien/deform/deform.h"

#include <Eigen/LU>

#include <algorithm>

#include "mien/core/errors.h"

namespace mien {

namespace {
double phi(double r, RbfKernel k) { return k == RbfKernel::Linear ? r : r * r * r; }
}  // namespace

namespace {
Eigen::MatrixXd rows_of(const Eigen::MatrixXd& V, const std::vector<int>& ids) {
  Eigen::MatrixXd X(ids.size(), 3);
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] < 0 || ids[i] >= V.rows())
      throw InvalidInput("deformer: vertex id " + std::to_string(ids[i]) + " out of range");
    X.row(i) = V.row(ids[i]);
  }
  return X;
}
}  // namespace

MarkerDeformer::MarkerDeformer(const Eigen::MatrixXd& rest, const std::vector<int>& markers,
                               const std::vector<int>& anchors, RbfKernel kernel,
                               const std::vector<int>& movable)
    : MarkerDeformer(rest, rows_of(rest, markers), anchors, kernel, movable) {}

MarkerDeformer::MarkerDeformer(const Eigen::MatrixXd& rest, const Eigen::MatrixXd& marker_points,
                               const std::vector<int>& anchors, RbfKernel kernel,
                               const std::vector<int>& movable)
    : rest_(rest), movable_(movable) {
  if (movable_.empty())
    for (int v = 0; v < rest.rows(); ++v) movable_.push_back(v);
  const int M = static_cast<int>(marker_points.rows());
  if (M < 4) throw InvalidInput("deformer: need at least 4 markers");
  if (marker_points.cols() != 3) throw InvalidInput("deformer: marker points must be M×3");
  if (!marker_points.allFinite()) throw InvalidInput("deformer: a marker point is not finite");
  const Eigen::MatrixXd P = rows_of(rest, anchors);
  const int A = static_cast<int>(anchors.size());
  // Centres: markers then anchors, positions that coincide (to 1e-9 of their extent) joined, in
  // order of first appearance (so distinct markers give exactly the interpolant of before).
  Eigen::MatrixXd all(M + A, 3);
  all << marker_points, P;
  const double tol = 1e-9 * (all.colwise().maxCoeff() - all.colwise().minCoeff()).norm();
  std::vector<int> centre_of(M + A, -1), first;
  for (int i = 0; i < M + A; ++i) {
    for (size_t c = 0; c < first.size() && centre_of[i] < 0; ++c)
      if ((all.row(i) - all.row(first[c])).norm() <= tol) centre_of[i] = static_cast<int>(c);
    if (centre_of[i] < 0) centre_of[i] = static_cast<int>(first.size()), first.push_back(i);
  }
  const int C = static_cast<int>(first.size()), n = C + 4;
  if (C < 4) throw SolverError("deformer: markers are degenerate (" + std::to_string(C) + " distinct positions)");
  Eigen::MatrixXd X(C, 3);
  for (int c = 0; c < C; ++c) X.row(c) = all.row(first[c]);
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < C; ++i) {
    for (int j = 0; j < C; ++j) S(i, j) = phi((X.row(i) - X.row(j)).norm(), kernel);
    S(i, C) = S(C, i) = 1;
    for (int d = 0; d < 3; ++d) S(i, C + 1 + d) = S(C + 1 + d, i) = X(i, d);
  }
  Eigen::FullPivLU<Eigen::MatrixXd> lu(S);
  if (!lu.isInvertible()) throw SolverError("deformer: markers are degenerate (coplanar)");
  // Right-hand sides are marker displacements only: each centre takes the mean of the markers
  // joined there (anchors count as zero); polynomial rows are zero.
  std::vector<int> members(C, 0);
  for (int i = 0; i < M + A; ++i) ++members[centre_of[i]];
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(n, M);
  for (int i = 0; i < M; ++i) rhs(centre_of[i], i) = 1.0 / members[centre_of[i]];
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
