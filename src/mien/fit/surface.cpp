#include "mien/fit/surface.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <utility>

#include "mien/core/errors.h"
#include "mien/search/search.h"

namespace mien {

Eigen::Vector3d SurfacePoint::on(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) const {
  if (triangle < 0) return Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) p += bary[k] * V.row(F(triangle, k)).transpose();
  return p;
}

// Ericson, Real-Time Collision Detection §5.1.5: regions of the triangle by Voronoi tests.
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c, Eigen::Vector3d& bary) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) { bary = {1, 0, 0}; return a; }
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) { bary = {0, 1, 0}; return b; }
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    bary = {1 - v, v, 0};
    return a + v * ab;
  }
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) { bary = {0, 0, 1}; return c; }
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    bary = {1 - w, 0, w};
    return a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    bary = {0, 1 - w, w};
    return b + w * (c - b);
  }
  const double den = va + vb + vc;
  if (!(std::abs(den) > 0)) { bary = {1, 0, 0}; return a; }  // degenerate triangle
  const double v = vb / den, w = vc / den;
  bary = {1 - v - w, v, w};
  return a + v * ab + w * ac;
}

namespace {
// The corner of triangle t nearest its barycentric point (the largest weight).
int nearest_corner(const Eigen::MatrixXi& F, int t, const Eigen::Vector3d& bary) {
  Eigen::Index k = 0;
  bary.maxCoeff(&k);
  return F(t, k);
}

// Throws InvalidInput unless F is #T×3 with every index a row of V.
void check_triangles(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const char* what) {
  if (V.cols() != 3 || F.cols() != 3 || (F.size() && (F.minCoeff() < 0 || F.maxCoeff() >= V.rows())))
    throw InvalidInput(std::string(what) + ": triangles must be #T×3 indices of the #V×3 vertices");
}
}  // namespace

SurfacePoint closest_point_exhaustive(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::Vector3d& p) {
  check_triangles(V, F, "closest point");
  if (F.rows() == 0) throw InvalidInput("closest point: the mesh has no triangles");
  SurfacePoint best;
  double best_d = std::numeric_limits<double>::infinity();
  for (Eigen::Index t = 0; t < F.rows(); ++t) {
    Eigen::Vector3d w;
    const double d = (closest_on_triangle(p, V.row(F(t, 0)), V.row(F(t, 1)), V.row(F(t, 2)), w) - p).squaredNorm();
    if (d < best_d) best_d = d, best.triangle = static_cast<int>(t), best.bary = w;
  }
  best.vertex = nearest_corner(F, best.triangle, best.bary);
  return best;
}

std::optional<RayHit> first_ray_hit(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::Vector3d& from,
                                    const Eigen::Vector3d& dir) {
  check_triangles(V, F, "ray cast");
  std::optional<RayHit> best;
  for (Eigen::Index t = 0; t < F.rows(); ++t) {  // Möller–Trumbore
    const Eigen::Vector3d a = V.row(F(t, 0)), b = V.row(F(t, 1)), c = V.row(F(t, 2));
    const Eigen::Vector3d e1 = b - a, e2 = c - a, q = dir.cross(e2);
    const double det = e1.dot(q);
    // Relative to the triangle's size, so metres and centimetres behave alike.
    if (!(std::abs(det) > 1e-12 * e1.norm() * e2.norm())) continue;
    const Eigen::Vector3d s = from - a;
    const double u = s.dot(q) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d r = s.cross(e1);
    const double v = dir.dot(r) / det;
    if (v < 0 || u + v > 1) continue;
    const double d = e2.dot(r) / det;
    if (d > 0 && (!best || d < best->distance)) {
      best = RayHit{SurfacePoint{static_cast<int>(t), Eigen::Vector3d(1 - u - v, u, v), -1}, d};
    }
  }
  if (best) best->at.vertex = nearest_corner(F, best->at.triangle, best->at.bary);
  return best;
}

std::vector<bool> boundary_vertices(const Eigen::MatrixXi& F, int num_vertices) {
  std::map<std::pair<int, int>, int> count;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a > b) std::swap(a, b);
      ++count[{a, b}];
    }
  std::vector<bool> on(num_vertices, false);
  for (const auto& [e, n] : count)
    if (n == 1) on[e.first] = on[e.second] = true;
  return on;
}

Eigen::MatrixXi mesh_edges(const Eigen::MatrixXi& F) {
  std::vector<std::pair<int, int>> e;
  e.reserve(F.rows() * 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) {
      int a = F(f, k), b = F(f, (k + 1) % 3);
      if (a > b) std::swap(a, b);
      e.emplace_back(a, b);
    }
  std::sort(e.begin(), e.end());
  e.erase(std::unique(e.begin(), e.end()), e.end());
  Eigen::MatrixXi E(e.size(), 2);
  for (size_t i = 0; i < e.size(); ++i) E.row(i) << e[i].first, e[i].second;
  return E;
}

struct SurfaceSearch::Impl {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  Eigen::MatrixXd normal;                 // #T×3 unit
  std::vector<std::vector<int>> around;   // triangles around each vertex
  std::vector<bool> boundary_vertex;
  std::map<std::pair<int, int>, int> edge_use;
  int k = 8;
  KdTree tree;
  Impl(const Eigen::MatrixXd& V_, const Eigen::MatrixXi& F_, int k_) : V(V_), F(F_), k(k_), tree(V_) {}
  bool boundary_edge(int a, int b) const {
    if (a > b) std::swap(a, b);
    auto it = edge_use.find({a, b});
    return it != edge_use.end() && it->second == 1;
  }
};

SurfaceSearch::SurfaceSearch(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int k) {
  if (V.cols() != 3 || F.cols() != 3 || V.rows() == 0 || F.rows() == 0)
    throw InvalidInput("surface search: need #V×3 vertices and #T×3 triangles");
  if (F.minCoeff() < 0 || F.maxCoeff() >= V.rows()) throw InvalidInput("surface search: triangles index past the vertices");
  impl_ = std::make_unique<Impl>(V, F, std::max(1, std::min<int>(k, V.rows())));
  impl_->around.resize(V.rows());
  impl_->normal.resize(F.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    for (int c = 0; c < 3; ++c) {
      impl_->around[F(f, c)].push_back(static_cast<int>(f));
      int a = F(f, c), b = F(f, (c + 1) % 3);
      if (a > b) std::swap(a, b);
      ++impl_->edge_use[{a, b}];
    }
    const Eigen::Vector3d n = (Eigen::Vector3d(V.row(F(f, 1)) - V.row(F(f, 0))))
                                  .cross(Eigen::Vector3d(V.row(F(f, 2)) - V.row(F(f, 0))));
    impl_->normal.row(f) = n.norm() > 0 ? Eigen::RowVector3d(n.normalized().transpose()) : Eigen::RowVector3d::Zero();
  }
  impl_->boundary_vertex = boundary_vertices(F, static_cast<int>(V.rows()));
}

SurfaceSearch::~SurfaceSearch() = default;
SurfaceSearch::SurfaceSearch(SurfaceSearch&&) noexcept = default;
SurfaceSearch& SurfaceSearch::operator=(SurfaceSearch&&) noexcept = default;
const Eigen::MatrixXd& SurfaceSearch::vertices() const { return impl_->V; }
const Eigen::MatrixXi& SurfaceSearch::triangles() const { return impl_->F; }

ClosestPoint SurfaceSearch::query(const Eigen::Vector3d& p) const {
  const Impl& m = *impl_;
  const Neighbors nb = m.tree.query(p.transpose(), m.k);
  ClosestPoint best;
  best.distance = std::numeric_limits<double>::infinity();
  for (int v : nb.index)
    for (int f : m.around[v]) {
      Eigen::Vector3d bary;
      const Eigen::Vector3d q = closest_on_triangle(p, m.V.row(m.F(f, 0)), m.V.row(m.F(f, 1)), m.V.row(m.F(f, 2)), bary);
      const double d = (q - p).norm();
      if (d < best.distance) {
        best.distance = d;
        best.point = q;
        best.at.triangle = f;
        best.at.bary = bary;
      }
    }
  if (best.at.triangle < 0) return best;
  const int f = best.at.triangle;
  int corner = 0;
  best.at.bary.maxCoeff(&corner);
  best.at.vertex = m.F(f, corner);
  best.normal = m.normal.row(f).transpose();
  // On a border: the point sits on an edge (its opposite weight ≈ 0) that one triangle uses.
  const double eps = 1e-9;
  for (int c = 0; c < 3; ++c)
    if (best.at.bary[c] < eps && m.boundary_edge(m.F(f, (c + 1) % 3), m.F(f, (c + 2) % 3))) best.on_boundary = true;
  for (int c = 0; c < 3; ++c)
    if (best.at.bary[c] > 1 - eps && m.boundary_vertex[m.F(f, c)]) best.on_boundary = true;
  return best;
}

}  // namespace mien
