#include "mien/fit/nicp.h"

#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <algorithm>
#include <cmath>

#include "mien/core/errors.h"
#include "mien/draw/render.h"
#include "mien/fit/surface.h"

namespace mien {

NicpResult nicp(const NicpProblem& P, const SurfaceSearch& target, const std::function<bool(double)>& progress) {
  using Sp = Eigen::SparseMatrix<double>;
  using T = Eigen::Triplet<double>;
  const int n = static_cast<int>(P.X.rows());
  if (n == 0 || P.X.cols() != 3) throw InvalidInput("nicp: empty source");
  const int L = static_cast<int>(P.landmark_vertex.size());
  if (P.landmark_target.rows() != L || P.landmark_weight.size() != L) throw InvalidInput("nicp: landmark sizes differ");

  // Scale-free units: centre on the source centroid, divide by its RMS radius, so α and γ
  // mean the same for a MediaPipe mask as for a whole head.
  const Eigen::RowVector3d centre = P.X.colwise().mean();
  const double R = std::sqrt((P.X.rowwise() - centre).rowwise().squaredNorm().mean());
  if (!(R > 0)) throw InvalidInput("nicp: degenerate source");
  const Eigen::MatrixXd X0 = (P.X.rowwise() - centre) / R;

  // Stiffness: ‖(M ⊗ G) X‖², M the edge-vertex incidence, G = diag(1,1,1,γ), γ = 1.
  const Eigen::MatrixXi E = mesh_edges(P.F);
  std::vector<T> kt;
  kt.reserve(E.rows() * 16);
  for (Eigen::Index e = 0; e < E.rows(); ++e) {
    const int a = E(e, 0), b = E(e, 1);
    for (int j = 0; j < 4; ++j) {
      kt.emplace_back(4 * a + j, 4 * a + j, 1.0);
      kt.emplace_back(4 * b + j, 4 * b + j, 1.0);
      kt.emplace_back(4 * a + j, 4 * b + j, -1.0);
      kt.emplace_back(4 * b + j, 4 * a + j, -1.0);
    }
  }
  Sp K(4 * n, 4 * n);
  K.setFromTriplets(kt.begin(), kt.end());

  Eigen::MatrixXd Xaff(4 * n, 3);  // per-vertex affine transforms, identity to start
  for (int i = 0; i < n; ++i) Xaff.block<4, 3>(4 * i, 0) << Eigen::Matrix3d::Identity(), Eigen::RowVector3d::Zero();
  auto deformed = [&]() {
    Eigen::MatrixXd Y(n, 3);
    for (int i = 0; i < n; ++i) {
      Eigen::RowVector4d h(X0(i, 0), X0(i, 1), X0(i, 2), 1.0);
      Y.row(i) = h * Xaff.block<4, 3>(4 * i, 0);
    }
    return Y;
  };
  Eigen::MatrixXd LT = (P.landmark_target.rowwise() - centre) / R;
  const double max_d = P.max_distance / R, cos_max = std::cos(P.max_normal_angle * M_PI / 180.0);

  NicpResult out;
  std::vector<bool> matched(n, false);
  std::vector<double> dist(n, 0);
  Eigen::SimplicialLDLT<Sp> solver;
  bool analysed = false;
  const int steps = static_cast<int>(P.stiffness.size()) * P.iterations;
  int step = 0;
  const double alpha0 = P.stiffness.empty() ? 1 : P.stiffness.front();
  for (double alpha : P.stiffness)
    for (int it = 0; it < P.iterations; ++it, ++step) {
      if (progress && !progress(static_cast<double>(step) / steps)) {
        out.X = (deformed() * R).rowwise() + centre;
        return out;
      }
      const Eigen::MatrixXd Y = deformed();
      const Eigen::MatrixXd N = vertex_normals(Y, P.F);
      Eigen::MatrixXd U = Eigen::MatrixXd::Zero(n, 3);
      std::vector<double> w(n, 0.0);
      for (int i = 0; i < n; ++i) {
        matched[i] = false;
        if (!P.data_allowed.empty() && !P.data_allowed[i]) continue;
        const ClosestPoint c = target.query((Y.row(i) * R + centre).transpose());
        dist[i] = c.distance;
        if (c.on_boundary || c.distance / R > max_d) continue;
        if (N.row(i).squaredNorm() > 0 && N.row(i).dot(c.normal.transpose()) < cos_max) continue;
        w[i] = 1.0;
        matched[i] = true;
        U.row(i) = (c.point.transpose() - centre) / R;
      }
      // Normal equations: α²K + Dᵀ W D + β² D_Lᵀ W_L D_L (every 4×4 vertex block kept in the
      // pattern, zeros included, so the symbolic analysis is done once).
      const double beta = P.landmark_beta * std::sqrt(alpha / alpha0);
      std::vector<double> lw(n, 0.0);
      Eigen::MatrixXd LU = Eigen::MatrixXd::Zero(n, 3);
      for (int l = 0; l < L; ++l) {
        const int v = P.landmark_vertex[l];
        const double b2 = beta * beta * P.landmark_weight[l] * P.landmark_weight[l];
        lw[v] += b2;
        LU.row(v) += b2 * LT.row(l);
      }
      std::vector<T> dt;
      dt.reserve(16 * n);
      Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(4 * n, 3);
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector4d h(X0(i, 0), X0(i, 1), X0(i, 2), 1.0);
        const double s = w[i] + lw[i];
        // A faint pull toward the identity keeps parts with no data and no edges determined.
        const Eigen::Matrix4d B = s * h * h.transpose() + 1e-6 * Eigen::Matrix4d::Identity();
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) dt.emplace_back(4 * i + r, 4 * i + c, B(r, c));
        rhs.block<4, 3>(4 * i, 0) = h * (w[i] * U.row(i) + LU.row(i));
        rhs.block<3, 3>(4 * i, 0) += 1e-6 * Eigen::Matrix3d::Identity();
      }
      Sp A(4 * n, 4 * n);
      A.setFromTriplets(dt.begin(), dt.end());
      A += (alpha * alpha) * K;
      if (!analysed) {
        solver.analyzePattern(A);
        analysed = true;
      }
      solver.factorize(A);
      if (solver.info() != Eigen::Success) throw SolverError("nicp: the sparse factorisation failed");
      Xaff = solver.solve(rhs);
      if (solver.info() != Eigen::Success) throw SolverError("nicp: the sparse solve failed");
    }
  out.X = (deformed() * R).rowwise() + centre;
  out.matched = matched;
  std::vector<double> d;
  for (int i = 0; i < n; ++i)
    if (matched[i]) d.push_back(target.query(out.X.row(i).transpose()).distance);
  if (!d.empty()) {
    double s = 0;
    for (double x : d) s += x;
    out.mean_distance = s / d.size();
    std::sort(d.begin(), d.end());
    out.p95_distance = d[static_cast<size_t>(0.95 * (d.size() - 1))];
  }
  return out;
}

}  // namespace mien
