#include "mien/draw/silhouette.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>

#include "mien/core/errors.h"
#include "mien/draw/render.h"

namespace mien {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Node {
  Eigen::Vector3d p, n;
  Eigen::Vector3d grad = Eigen::Vector3d::Zero();
  int count = 0;  // triangles whose gradient was summed into grad
};

// Chains segments (pairs of node keys) into polylines, split at nodes of degree other than 2.
std::vector<SurfaceCurve> chain(const std::vector<std::pair<int64_t, int64_t>>& segs,
                                const std::unordered_map<int64_t, Node>& nodes) {
  std::unordered_map<int64_t, std::vector<int>> adj;
  for (int s = 0; s < static_cast<int>(segs.size()); ++s) {
    adj[segs[s].first].push_back(s);
    adj[segs[s].second].push_back(s);
  }
  std::vector<bool> used(segs.size(), false);
  std::vector<SurfaceCurve> out;
  auto push = [&](SurfaceCurve& c, int64_t key) {
    const Node& nd = nodes.at(key);
    c.points.push_back(nd.p);
    c.normals.push_back(nd.n);
    if (nd.count > 0) c.gradients.push_back(nd.grad / nd.count);
  };
  auto walk = [&](int64_t start, int seg) {
    SurfaceCurve c;
    push(c, start);
    int64_t cur = start;
    while (seg >= 0) {
      used[seg] = true;
      const int64_t next = segs[seg].first == cur ? segs[seg].second : segs[seg].first;
      if (next == start) {
        c.closed = true;
        break;
      }
      push(c, next);
      cur = next;
      seg = -1;
      const auto& a = adj[cur];
      if (a.size() == 2)
        for (int t : a)
          if (!used[t]) seg = t;
    }
    return c;
  };
  // Open chains from their ends (and junctions) first, then the remaining loops.
  for (const auto& [key, a] : adj)
    if (a.size() != 2)
      for (int s : a)
        if (!used[s]) out.push_back(walk(key, s));
  for (int s = 0; s < static_cast<int>(segs.size()); ++s)
    if (!used[s]) out.push_back(walk(segs[s].first, s));
  return out;
}

int64_t edge_key(int a, int b) {
  if (a > b) std::swap(a, b);
  return (static_cast<int64_t>(a) << 32) | static_cast<int64_t>(static_cast<uint32_t>(b));
}

void check_mesh(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const char* who) {
  if (V.cols() != 3 || (F.size() > 0 && F.cols() != 3))
    throw InvalidInput(std::string(who) + ": V and F must have 3 columns");
  if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= V.rows()))
    throw InvalidInput(std::string(who) + ": F indexes past V");
}

// Polyline length in 2D.
double length_of(const std::vector<Eigen::Vector2d>& p, bool closed) {
  double L = 0;
  for (size_t i = 1; i < p.size(); ++i) L += (p[i] - p[i - 1]).norm();
  if (closed && p.size() > 2) L += (p.front() - p.back()).norm();
  return L;
}

// Splits a projected run where it turns sharply (a cusp of the contour), so that each piece
// can be outlined as a simple band. Returns index ranges [begin, end] into p.
std::vector<std::pair<size_t, size_t>> split_at_turns(const std::vector<Eigen::Vector2d>& p, double max_turn) {
  std::vector<std::pair<size_t, size_t>> out;
  size_t begin = 0;
  for (size_t i = 1; i + 1 < p.size(); ++i) {
    // Directions over two points either side, so a cusp smoothed over a few points still shows.
    const Eigen::Vector2d a = p[i] - p[i < 2 ? 0 : i - 2], b = p[std::min(i + 2, p.size() - 1)] - p[i];
    if (a.norm() < 1e-12 || b.norm() < 1e-12) continue;
    const double turn = std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0));
    if (turn > max_turn && i > begin + 1) {
      out.emplace_back(begin, i);
      begin = i;
    }
  }
  out.emplace_back(begin, p.size() - 1);
  return out;
}

// Projected visible runs of a surface curve, as strokes of `kind`.
void add_strokes(const SurfaceCurve& c, const FrontalImage* image, const SilhouetteOptions& opt,
                 const LevelLine* line, std::vector<Stroke>& out) {
  const double peak = line ? line->width : opt.width;
  const std::string kind = line ? line->kind : "silhouette";
  const size_t n = c.points.size();
  std::vector<bool> keep(n, true);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = c.points[i];
    if (p.y() < opt.min_y) keep[i] = false;
    for (const auto& poly : opt.exclude)
      if (keep[i] && near_polygon(p.head<2>(), poly, opt.exclude_margin)) keep[i] = false;
    if (line && line->facing.squaredNorm() > 0 && c.normals[i].dot(line->facing) < line->min_facing) keep[i] = false;
    if (line && line->rising != LevelLine::Rising::Any && i < c.gradients.size()) {
      const Eigen::Vector3d& gr = c.gradients[i];
      const double along = line->rising == LevelLine::Rising::Up ? gr.y() : -gr.x() * p.x();
      if (along <= 0) keep[i] = false;
    }
    if (!keep[i] || image == nullptr) continue;
    const Eigen::Vector2d q = image->to_pixel(p.head<2>());
    const int x = static_cast<int>(std::lround(q.x())), y = static_cast<int>(std::lround(q.y()));
    // Hidden when every pixel around it sees a surface clearly in front of it (z toward the
    // viewer): the farthest surface seen in the 3×3 neighbourhood is still nearer.
    float farthest_seen = std::numeric_limits<float>::infinity();
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (image->inside(x + dx, y + dy))
          farthest_seen = std::min(farthest_seen, image->depth[image->index(x + dx, y + dy)]);
    if (farthest_seen > p.z() + 0.15) keep[i] = false;
  }
  const bool all = std::all_of(keep.begin(), keep.end(), [](bool b) { return b; });
  std::vector<std::vector<size_t>> runs;
  if (all && c.closed) {
    runs.emplace_back();
    for (size_t i = 0; i < n; ++i) runs.back().push_back(i);
  } else {
    // Start right after a dropped point so a closed curve's run that wraps stays whole.
    size_t start = 0;
    if (c.closed)
      for (size_t i = 0; i < n; ++i)
        if (!keep[i]) start = (i + 1) % n;
    std::vector<size_t> run;
    for (size_t k = 0; k < n; ++k) {
      const size_t i = (start + k) % n;
      if (keep[i]) {
        run.push_back(i);
      } else if (!run.empty()) {
        runs.push_back(run);
        run.clear();
      }
    }
    if (!run.empty()) runs.push_back(run);
  }
  const Eigen::Vector2d light = Eigen::Vector2d(-0.4, 0.5).normalized();
  for (const auto& run : runs) {
    if (run.size() < 2) continue;
    const bool closed = all && c.closed;
    std::vector<Eigen::Vector2d> p;
    for (size_t i : run) p.push_back(c.points[i].head<2>());
    for (int it = 0; it < opt.smoothing; ++it) {
      std::vector<Eigen::Vector2d> q = p;
      const size_t m = p.size();
      for (size_t i = 0; i < m; ++i) {
        if (!closed && (i == 0 || i + 1 == m)) continue;
        q[i] = 0.5 * p[i] + 0.25 * (p[(i + m - 1) % m] + p[(i + 1) % m]);
      }
      p = std::move(q);
    }
    if (closed) {
      Eigen::AlignedBox2d b;
      for (const auto& q : p) b.extend(q);
      if (b.diagonal().norm() < opt.min_loop_size) continue;
    }
    const auto pieces = closed ? std::vector<std::pair<size_t, size_t>>{{0, p.size() - 1}}
                               : split_at_turns(p, opt.max_turn);
    for (const auto& [b0, b1] : pieces) {
      std::vector<Eigen::Vector2d> piece(p.begin() + b0, p.begin() + b1 + 1);
      if (piece.size() < 2 || length_of(piece, closed) < opt.min_length) continue;
      Stroke s;
      s.kind = kind;
      s.name = line ? line->name : kind;
      s.closed = closed;
      s.points = piece;
      // Arc-length taper (open strokes) times a heavier line on the side away from the light.
      std::vector<double> t(piece.size(), 0.0);
      for (size_t i = 1; i < piece.size(); ++i) t[i] = t[i - 1] + (piece[i] - piece[i - 1]).norm();
      const double L = std::max(t.back(), 1e-12);
      for (size_t k = 0; k < piece.size(); ++k) {
        const Eigen::Vector3d& nn = c.normals[run[b0 + k]];
        const Eigen::Vector2d n2(nn.x(), nn.y());
        const double dark = n2.norm() > 1e-9 ? 0.5 * (1.0 - n2.normalized().dot(light)) : 0.5;
        const double end = closed ? 1.0 : std::sqrt(std::max(0.0, std::sin(kPi * std::min(1.0, t[k] / L))));
        s.widths.push_back(peak * (0.25 + 0.75 * end) * (0.6 + 0.4 * dark));
      }
      out.push_back(std::move(s));
    }
  }
}

}  // namespace

std::vector<SurfaceCurve> contour_edges(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  check_mesh(V, F, "contour_edges");
  const Eigen::MatrixXd N = vertex_normals(V, F);
  std::vector<bool> front(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    front[f] = (b - a).cross(c - a).z() > 0;
  }
  std::unordered_map<int64_t, std::vector<int>> faces_of;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int k = 0; k < 3; ++k) faces_of[edge_key(F(f, k), F(f, (k + 1) % 3))].push_back(static_cast<int>(f));
  std::vector<std::pair<int64_t, int64_t>> segs;
  std::unordered_map<int64_t, Node> nodes;
  for (const auto& [key, fs] : faces_of) {
    if (fs.size() != 2 || front[fs[0]] == front[fs[1]]) continue;
    const int a = static_cast<int>(key >> 32), b = static_cast<int>(key & 0xffffffff);
    segs.emplace_back(a, b);
    nodes[a] = {V.row(a).transpose(), N.row(a).transpose()};
    nodes[b] = {V.row(b).transpose(), N.row(b).transpose()};
  }
  return chain(segs, nodes);
}

std::vector<SurfaceCurve> level_curves(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::VectorXd& g,
                                       const Eigen::MatrixXd& N, const std::vector<bool>& mask) {
  check_mesh(V, F, "level_curves");
  if (g.size() != V.rows() || N.rows() != V.rows() || N.cols() != 3)
    throw InvalidInput("level_curves: g and N need one entry per vertex");
  if (!mask.empty() && mask.size() != static_cast<size_t>(F.rows()))
    throw InvalidInput("level_curves: mask needs one entry per triangle");
  std::vector<std::pair<int64_t, int64_t>> segs;
  std::unordered_map<int64_t, Node> nodes;
  auto crossing = [&](int a, int b) {
    const int64_t key = edge_key(a, b);
    if (!nodes.count(key)) {
      const double t = g(a) / (g(a) - g(b));
      Eigen::Vector3d n = (1 - t) * N.row(a) + t * N.row(b);
      if (n.norm() > 0) n.normalize();
      nodes[key] = {((1 - t) * V.row(a) + t * V.row(b)).transpose(), n};
    }
    return key;
  };
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (!mask.empty() && !mask[f]) continue;
    int64_t ends[3];
    int m = 0;
    for (int k = 0; k < 3; ++k) {
      const int a = F(f, k), b = F(f, (k + 1) % 3);
      // Strict sign change with "≥ 0" as positive, so a zero vertex is crossed consistently.
      if ((g(a) >= 0) != (g(b) >= 0)) ends[m++] = crossing(a, b);
    }
    if (m != 2) continue;
    segs.emplace_back(ends[0], ends[1]);
    // ∇g of the linear interpolant: Σ g_i (n × e_i) / (2A), e_i the edge opposite corner i.
    const Eigen::Vector3d p0 = V.row(F(f, 0)), p1 = V.row(F(f, 1)), p2 = V.row(F(f, 2));
    const Eigen::Vector3d cr = (p1 - p0).cross(p2 - p0);
    const double a2 = cr.norm();
    if (a2 <= 0) continue;
    const Eigen::Vector3d nrm = cr / a2;
    const Eigen::Vector3d grad =
        (g(F(f, 0)) * nrm.cross(p2 - p1) + g(F(f, 1)) * nrm.cross(p0 - p2) + g(F(f, 2)) * nrm.cross(p1 - p0)) / a2;
    for (int e = 0; e < 2; ++e) {
      nodes[ends[e]].grad += grad;
      nodes[ends[e]].count += 1;
    }
  }
  return chain(segs, nodes);
}

std::vector<Stroke> silhouette_strokes(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                       const SilhouetteOptions& opt) {
  check_mesh(V, F, "silhouette_strokes");
  std::vector<Stroke> out;
  if (F.rows() == 0) return out;
  const Eigen::MatrixXd N = vertex_normals(V, F);
  FrontalImage image;
  if (opt.visibility) {
    Eigen::AlignedBox2d box;
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k) box.extend(V.row(F(f, k)).head<2>().transpose());
    box.extend(box.min() - Eigen::Vector2d(3 * opt.pixel, 3 * opt.pixel));
    box.extend(box.max() + Eigen::Vector2d(3 * opt.pixel, 3 * opt.pixel));
    image = render_frontal(V, F, box, opt.pixel);
  }
  const FrontalImage* im = opt.visibility ? &image : nullptr;
  const std::vector<SurfaceCurve> curves =
      opt.interpolated ? level_curves(V, F, N.col(2), N) : contour_edges(V, F);
  for (const SurfaceCurve& c : curves) add_strokes(c, im, opt, nullptr, out);
  for (const LevelLine& line : opt.lines) {
    std::vector<bool> mask(F.rows(), true);
    if (!line.box.isEmpty())
      for (Eigen::Index f = 0; f < F.rows(); ++f)
        for (int k = 0; k < 3; ++k) mask[f] = mask[f] && line.box.contains(V.row(F(f, k)).head<2>().transpose());
    const Eigen::VectorXd g = N.col(2).array() - line.level;
    for (const SurfaceCurve& c : level_curves(V, F, g, N, mask)) add_strokes(c, im, opt, &line, out);
  }
  return out;
}

}  // namespace mien
