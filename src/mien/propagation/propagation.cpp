#include "mien/propagation/propagation.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>

#include "mien/core/errors.h"
#include "mien/io/binary.h"

namespace mien {

namespace {
constexpr uint32_t kFormat = kPropagationFormat;

// The node's coordinate columns of a portrait: x, y of each point in order.
std::vector<int> coords_of(const std::vector<int>& points) {
  std::vector<int> c;
  c.reserve(2 * points.size());
  for (int p : points) {
    c.push_back(2 * p);
    c.push_back(2 * p + 1);
  }
  return c;
}

Eigen::MatrixXd columns(const Eigen::MatrixXd& X, const std::vector<int>& cols) {
  Eigen::MatrixXd Y(X.rows(), static_cast<Eigen::Index>(cols.size()));
  for (size_t j = 0; j < cols.size(); ++j) Y.col(static_cast<Eigen::Index>(j)) = X.col(cols[j]);
  return Y;
}

// min ½ cᵀA c − bᵀc subject to lo ≤ c ≤ hi, A symmetric positive definite and small (k ≤ 20): a
// primal active-set method started from the clamped unconstrained minimiser c.
Eigen::VectorXd box_least_squares(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& lo,
                                  const Eigen::VectorXd& hi, Eigen::VectorXd c) {
  const int k = static_cast<int>(c.size());
  std::vector<int> state(k, 0);  // 0 free, −1 at its lower bound, +1 at its upper bound
  for (int i = 0; i < k; ++i) {
    if (c(i) <= lo(i)) c(i) = lo(i), state[i] = -1;
    else if (c(i) >= hi(i)) c(i) = hi(i), state[i] = 1;
  }
  const double eps = 1e-12 * std::max(1.0, A.diagonal().maxCoeff()) * std::max(1.0, (hi - lo).maxCoeff());
  for (int iter = 0; iter < 8 * k + 8; ++iter) {
    std::vector<int> F;
    for (int i = 0; i < k; ++i)
      if (state[i] == 0) F.push_back(i);
    if (!F.empty()) {
      // The minimiser over the free coefficients with the bound ones held.
      const int f = static_cast<int>(F.size());
      Eigen::MatrixXd Aff(f, f);
      Eigen::VectorXd rhs(f);
      for (int a = 0; a < f; ++a) {
        rhs(a) = b(F[a]);
        for (int j = 0; j < k; ++j)
          if (state[j] != 0) rhs(a) -= A(F[a], j) * c(j);
        for (int e = 0; e < f; ++e) Aff(a, e) = A(F[a], F[e]);
      }
      const Eigen::VectorXd z = Eigen::LDLT<Eigen::MatrixXd>(Aff).solve(rhs);
      // Step towards it as far as the bounds allow.
      double t = 1;
      int block = -1, side = 0;
      for (int a = 0; a < f; ++a) {
        const int i = F[a];
        const double d = z(a) - c(i);
        if (d < 0 && c(i) + d < lo(i) && (lo(i) - c(i)) / d < t) t = (lo(i) - c(i)) / d, block = i, side = -1;
        if (d > 0 && c(i) + d > hi(i) && (hi(i) - c(i)) / d < t) t = (hi(i) - c(i)) / d, block = i, side = 1;
      }
      for (int a = 0; a < f; ++a) c(F[a]) += t * (z(a) - c(F[a]));
      if (block >= 0) {
        c(block) = side < 0 ? lo(block) : hi(block);
        state[block] = side;
        continue;
      }
    }
    // At the minimiser over the free set: release the bound coefficient whose gradient points inward most.
    const Eigen::VectorXd g = A * c - b;
    int release = -1;
    double most = eps;
    for (int i = 0; i < k; ++i)
      if ((state[i] < 0 && -g(i) > most) || (state[i] > 0 && g(i) > most)) most = std::abs(g(i)), release = i;
    if (release < 0) break;
    state[release] = 0;
  }
  return c;
}

void check_points(const std::vector<int>& moved, int num_points, const char* what) {
  for (int p : moved)
    if (p < 0 || p >= num_points)
      throw InvalidInput(std::string(what) + ": point " + std::to_string(p) + " outside 0.." +
                         std::to_string(num_points - 1));
}
// The one-sided rule's side of a move (PropagationOptions::one_sided): 1 or -1 when every moved point
// lies on that side of the midline in `from` (x = 0; within kMidlineCm counts as on it), else 0.
constexpr double kMidlineCm = 0.1;
int move_side(const Eigen::RowVectorXd& from, const std::vector<int>& moved) {
  int side = 0;
  for (int p : moved) {
    const double x = from(2 * p);
    const int s = x > kMidlineCm ? 1 : x < -kMidlineCm ? -1 : 0;
    if (s == 0 || (side != 0 && s != side)) return 0;
    side = s;
  }
  return side;
}
}  // namespace

PropagationScope parse_scope(const std::string& s) {
  if (s == "region") return PropagationScope::Region;
  if (s == "half") return PropagationScope::Half;
  if (s == "face") return PropagationScope::Face;
  throw InvalidInput("unknown propagation scope '" + s + "' (region, half or face)");
}

std::string scope_name(PropagationScope s) {
  return s == PropagationScope::Region ? "region" : s == PropagationScope::Half ? "half" : "face";
}

std::string propagation_format_lacks(uint32_t format) {
  // What each format added (PropagationModel::deserialize reads an older one without it).
  static const std::vector<std::pair<uint32_t, std::string>> added = {
      {6, "the upper lip's junctions (a drag of the upper lip's middle does not predict the lower lip)"},
      {5, "the captured extent (propagation is not kept within the data)"},
      {4, "the linked leaves (a mouth corner does not move both lips)"},
      {3, "the propagation scope (it spreads over the whole face)"},
  };
  std::string lacks;
  for (const auto& [f, what] : added)
    if (format < f) lacks += (lacks.empty() ? "" : "; ") + what;
  return lacks;
}

std::string older_propagation_format(const std::string& path, uint32_t format) {
  return path + " was written by an older mien (propagation format " + std::to_string(format) + " of " +
         std::to_string(kPropagationFormat) + "): it lacks " + propagation_format_lacks(format);
}

std::vector<MiddleNode> default_hierarchy() {
  return {{"upper_face", {"left_eye", "left_brow", "right_eye", "right_brow"}},
          {"lower_face", {"nose", "upper_lip", "lower_lip"}}};
}

PropagationModel PropagationModel::fit(const Eigen::MatrixXd& portraits, const Layout& portrait, int leaf_k,
                                       int mid_k, int root_k, const std::vector<MiddleNode>& middle) {
  if (portraits.cols() != 2 * portrait.size())
    throw InvalidInput("propagation: portraits have " + std::to_string(portraits.cols() / 2) +
                       " points, the layout " + std::to_string(portrait.size()));
  if (portraits.rows() < 2) throw InvalidInput("propagation: need at least 2 portraits");
  if (leaf_k < 1 || mid_k < 1 || root_k < 1) throw InvalidInput("propagation: component counts must be >= 1");
  PropagationModel m;
  const std::vector<std::string> regions = portrait.regions();
  std::map<std::string, int> leaf_of;
  for (const auto& r : regions) {
    PropagationNode n;
    n.name = r;
    n.points = portrait.in_region(r);
    leaf_of[r] = static_cast<int>(m.nodes.size());
    m.nodes.push_back(n);
  }
  std::map<std::string, int> owner;
  for (const auto& mid : middle) {
    PropagationNode n;
    n.name = mid.name;
    const int self = static_cast<int>(m.nodes.size());
    for (const auto& r : mid.regions) {
      auto it = leaf_of.find(r);
      if (it == leaf_of.end()) throw InvalidInput("propagation: middle node " + mid.name + " names unknown region " + r);
      if (owner.count(r)) throw InvalidInput("propagation: region " + r + " is in two middle nodes");
      owner[r] = self;
      n.children.push_back(it->second);
      m.nodes[it->second].parent = self;
      n.points.insert(n.points.end(), m.nodes[it->second].points.begin(), m.nodes[it->second].points.end());
    }
    std::sort(n.points.begin(), n.points.end());
    m.nodes.push_back(n);
  }
  for (const auto& r : regions)
    if (!owner.count(r)) throw InvalidInput("propagation: region " + r + " belongs to no middle node");
  PropagationNode root;
  root.name = "face";
  const int root_index = static_cast<int>(m.nodes.size());
  for (int i = static_cast<int>(regions.size()); i < root_index; ++i) {
    root.children.push_back(i);
    m.nodes[i].parent = root_index;
  }
  for (int p = 0; p < portrait.size(); ++p) root.points.push_back(p);
  m.nodes.push_back(root);

  // Leaves a curve joins (the lips' outlines run through both lip regions).
  {
    std::map<std::string, std::set<int>> curve_leaves;
    for (int p = 0; p < portrait.size(); ++p)
      curve_leaves[portrait.points[p].curve].insert(leaf_of.at(portrait.points[p].region));
    for (const auto& [curve, leaves] : curve_leaves)
      for (int a : leaves)
        for (int b : leaves)
          if (a != b && std::find(m.nodes[a].linked.begin(), m.nodes[a].linked.end(), b) == m.nodes[a].linked.end())
            m.nodes[a].linked.push_back(b);
    for (auto& n : m.nodes) std::sort(n.linked.begin(), n.linked.end());
    // A curve's neighbours in layout order (a closed curve wraps): a point next to another leaf's.
    std::map<std::string, std::vector<int>> curve_points;
    for (int p = 0; p < portrait.size(); ++p) curve_points[portrait.points[p].curve].push_back(p);
    for (const auto& [curve, pts] : curve_points) {
      const int n = static_cast<int>(pts.size());
      const bool closed = n > 2 && portrait.points[pts[0]].closed;
      for (int j = 0; j < n; ++j) {
        const int a = pts[j], la = leaf_of.at(portrait.points[a].region);
        for (int k : {j - 1, j + 1}) {
          if (closed) k = (k + n) % n;
          if (k < 0 || k >= n) continue;
          if (leaf_of.at(portrait.points[pts[k]].region) != la) m.nodes[la].junctions.push_back(a);
        }
      }
    }
    for (auto& n : m.nodes) {
      std::sort(n.junctions.begin(), n.junctions.end());
      n.junctions.erase(std::unique(n.junctions.begin(), n.junctions.end()), n.junctions.end());
    }
  }
  for (int i = 0; i < static_cast<int>(m.nodes.size()); ++i) {
    PropagationNode& n = m.nodes[i];
    const Eigen::MatrixXd X = columns(portraits, coords_of(n.points));
    const int want = n.children.empty() ? leaf_k : (n.parent < 0 ? root_k : mid_k);
    const int k = std::min<int>(want, static_cast<int>(X.cols()));
    n.pca = fit_pca(X, static_cast<int>(X.cols())).truncated(k);
    const Eigen::MatrixXd scores = n.pca.project(X);
    n.score_min = scores.colwise().minCoeff().transpose();
    n.score_max = scores.colwise().maxCoeff().transpose();
  }
  return m;
}

int PropagationModel::num_points() const { return empty() ? 0 : static_cast<int>(nodes.back().points.size()); }

int PropagationModel::find(const std::string& name) const {
  for (int i = 0; i < static_cast<int>(nodes.size()); ++i)
    if (nodes[i].name == name) return i;
  return -1;
}

std::vector<int> PropagationModel::region_leaves(const std::vector<int>& moved) const {
  std::vector<int> leaves;
  for (int p : moved)
    for (int i = 0; i < static_cast<int>(nodes.size()); ++i)
      if (nodes[i].children.empty() && std::binary_search(nodes[i].points.begin(), nodes[i].points.end(), p)) {
        leaves.push_back(i);
        if (options.scope == PropagationScope::Region && options.link_leaves) leaves.insert(leaves.end(), nodes[i].linked.begin(), nodes[i].linked.end());
        break;
      }
  std::sort(leaves.begin(), leaves.end());
  leaves.erase(std::unique(leaves.begin(), leaves.end()), leaves.end());
  return leaves;
}

std::vector<int> PropagationModel::visit_order(const std::vector<int>& moved) const {
  std::vector<int> order;
  if (empty()) return order;
  check_points(moved, num_points(), "propagate");
  std::vector<char> seen(nodes.size(), 0);
  // Depth of a node: 0 at the root, 1 for middle nodes, 2 for leaves; the scope's lowest allowed.
  auto depth = [&](int n) {
    int d = 0;
    for (int p = nodes[n].parent; p >= 0; p = nodes[p].parent) ++d;
    return d;
  };
  if (options.scope == PropagationScope::Region) {
    // The leaves (and linked leaves) in the order their points were moved; first their common
    // ancestor when there are several.
    const std::vector<int> leaves = region_leaves(moved);
    if (leaves.size() > 1) {
      int a = leaves[0];
      auto contains = [&](int anc, int n) {
        for (; n >= 0; n = nodes[n].parent)
          if (n == anc) return true;
        return false;
      };
      while (a >= 0 && !std::all_of(leaves.begin(), leaves.end(), [&](int l) { return contains(a, l); })) a = nodes[a].parent;
      if (a >= 0) order.push_back(a);
    }
    for (int l : leaves) order.push_back(l);
    return order;
  }
  const int top = options.scope == PropagationScope::Half ? 1 : 0;
  std::function<void(int)> visit = [&](int n) {
    if (n < 0 || seen[n] || depth(n) < top) return;
    seen[n] = 1;
    order.push_back(n);
    visit(nodes[n].parent);            // up before down
    for (int c : nodes[n].children) visit(c);
  };
  for (int p : moved)
    for (int i = 0; i < static_cast<int>(nodes.size()); ++i)
      if (nodes[i].children.empty() && std::binary_search(nodes[i].points.begin(), nodes[i].points.end(), p)) {
        visit(i);
        break;
      }
  return order;
}

Eigen::RowVectorXd PropagationModel::project_node(int n, const Eigen::RowVectorXd& x,
                                                  const Eigen::RowVectorXd& base,
                                                  const std::vector<char>& fixed) const {
  return project_node(n, x, base, fixed, options.relative);
}

Eigen::RowVectorXd PropagationModel::project_node(int n, const Eigen::RowVectorXd& x,
                                                  const Eigen::RowVectorXd& base, const std::vector<char>& fixed,
                                                  bool relative) const {
  const PropagationNode& node = nodes.at(n);
  const PcaModel& pca = node.pca;
  const int k = pca.dims();
  Eigen::RowVectorXd out = x;
  if (k == 0) return out;
  const std::vector<int> cols = coords_of(node.points);
  const int D = static_cast<int>(cols.size());
  bool constrained = false;
  for (int p : node.points) constrained = constrained || fixed[p];
  Eigen::VectorXd d(D), w(D);
  for (int j = 0; j < D; ++j) {
    d(j) = x(cols[j]) - (relative ? base(cols[j]) : pca.mean(j));
    w(j) = !constrained || fixed[cols[j] / 2] ? 1.0 : options.free_weight;
  }
  // Weighted least squares with a Gaussian prior on the coefficients:
  //   min_c Σ_j w_j (B c − d)_j² + λ Σ_i c_i² / σ_i²,  λ = prior · (unexplained variance per coordinate).
  const Eigen::MatrixXd& B = pca.basis;
  Eigen::MatrixXd A = B.transpose() * w.asDiagonal() * B;
  const double tau2 = std::max(0.0, (pca.spectrum.sum() - pca.variance.sum()) / D);
  const double lambda = std::max(options.prior * tau2, options.drag_noise_cm * options.drag_noise_cm);
  const double ridge = 1e-12 * std::max(1.0, A.trace());
  for (int i = 0; i < k; ++i) A(i, i) += lambda / std::max(pca.variance(i), 1e-12) + ridge;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
  if (ldlt.info() != Eigen::Success) throw SolverError("propagation: node " + node.name + " solve failed");
  const Eigen::VectorXd rhs = B.transpose() * w.asDiagonal() * d;
  Eigen::VectorXd c = ldlt.solve(rhs);
  if (options.bounded && node.score_min.size() == k && node.score_max.size() == k) {
    // The captured extent, as coefficients of δV (relative: shifted by the base's own scores, and
    // always holding 0, so that no displacement still changes nothing for any base).
    Eigen::VectorXd lo = node.score_min, hi = node.score_max;
    if (relative) {
      Eigen::VectorXd b0(D);
      for (int j = 0; j < D; ++j) b0(j) = base(cols[j]) - pca.mean(j);
      const Eigen::VectorXd s0 = B.transpose() * b0;
      lo = (lo - s0).cwiseMin(0.0), hi = (hi - s0).cwiseMax(0.0);
    }
    if ((c.array() < lo.array()).any() || (c.array() > hi.array()).any()) c = box_least_squares(A, rhs, lo, hi, c);
  }
  if (!c.allFinite()) throw SolverError("propagation: node " + node.name + " solve gave non-finite coefficients");
  const Eigen::VectorXd r = B * c;
  for (int j = 0; j < D; ++j)
    if (!fixed[cols[j] / 2]) out(cols[j]) = (relative ? base(cols[j]) : pca.mean(j)) + r(j);
  return out;
}

Eigen::RowVectorXd move_points(const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                               const std::vector<int>& moved) {
  if (from.size() != to.size() || from.size() % 2)
    throw InvalidInput("move_points: portraits of " + std::to_string(from.size()) + " and " +
                       std::to_string(to.size()) + " coordinates");
  check_points(moved, static_cast<int>(from.size() / 2), "move_points");
  Eigen::RowVectorXd x = from;
  for (int p : moved) x.segment<2>(2 * p) = to.segment<2>(2 * p);
  return x;
}

std::vector<char> PropagationModel::fixed_points(const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                                                const std::vector<int>& moved, const std::vector<int>& pinned) const {
  if (empty()) throw InvalidInput("propagate: empty propagation model (rebuild the database with mien build-db)");
  const int P = num_points();
  if (from.size() != 2 * P || to.size() != 2 * P)
    throw InvalidInput("propagate: portraits must have " + std::to_string(P) + " points (got " +
                       std::to_string(from.size() / 2) + " and " + std::to_string(to.size() / 2) + ")");
  check_points(moved, P, "propagate");
  check_points(pinned, P, "propagate (pinned)");
  std::vector<char> fixed(P, 0);
  for (int p : moved) fixed[p] = 1;
  for (int p : pinned) fixed[p] = 1;
  if (options.one_sided && options.scope != PropagationScope::Face && !moved.empty()) {
    // Sides from the start portrait (x = 0 is the midline; within 1 mm counts as on it). The
    // other side and the midline are held.
    const int side = move_side(from, moved);
    if (side != 0)
      for (int p = 0; p < P; ++p)
        if (side * from(2 * p) < kMidlineCm) fixed[p] = 1;
  }
  return fixed;
}

Eigen::RowVectorXd PropagationModel::propagate(const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                                               const std::vector<int>& moved, const std::vector<int>& pinned) const {
  const std::vector<char> fixed = fixed_points(from, to, moved, pinned);
  const int P = num_points();
  Eigen::RowVectorXd x = move_points(from, to, moved);
  const std::vector<int> order = visit_order(moved);
  const std::vector<int> leaves = region_leaves(moved);  // the move's leaves, sorted
  std::vector<char> held = fixed;  // at a common parent in the Region scope: the points of leaves not in the move
  if (options.scope == PropagationScope::Region) {
    std::vector<char> in_move(P, 0);
    for (int l : leaves)
      for (int p : nodes[l].points) in_move[p] = 1;
    for (int p = 0; p < P; ++p) held[p] = held[p] || !in_move[p];
  }
  // The move's relative leaves (options.relative_leaves: the lower lip) are fitted last, as displacements
  // from the start, and the leaves linked to them (the upper lip) after them in their common parent
  // (lower_face), every other point held.
  // Only while the leaf and its linked leaves hold no pinned point (a first drag of an untouched mouth):
  // once points are placed there they, not the start, say where the rest goes.
  std::vector<int> rel;
  auto holds = [&](int l, const std::vector<int>& pts) {
    return std::any_of(pts.begin(), pts.end(),
                       [&](int p) { return std::binary_search(nodes[l].points.begin(), nodes[l].points.end(), p); });
  };
  if (options.scope == PropagationScope::Region)
    for (int l : leaves)
      if (std::find(options.relative_leaves.begin(), options.relative_leaves.end(), nodes[l].name) !=
              options.relative_leaves.end() &&
          holds(l, moved) && !holds(l, pinned) &&  // a moved point (not in the move only as a linked leaf)
          std::none_of(nodes[l].linked.begin(), nodes[l].linked.end(), [&](int k) { return holds(k, pinned); }))
        rel.push_back(l);
  for (int n : order)
    if (std::find(rel.begin(), rel.end(), n) == rel.end())
      x = project_node(n, x, from, nodes[n].children.empty() ? fixed : held);
  for (int l : rel) x = project_node(l, x, from, fixed, true);
  for (int l : rel)
    for (int k : nodes[l].linked) {
      if (std::binary_search(leaves.begin(), leaves.end(), k)) continue;  // in the move: fitted above
      int a = nodes[l].parent;  // the lowest node holding both
      while (a >= 0 && !std::includes(nodes[a].points.begin(), nodes[a].points.end(), nodes[k].points.begin(),
                                      nodes[k].points.end()))
        a = nodes[a].parent;
      if (a < 0) continue;
      std::vector<char> others(P, 1);
      for (int p : nodes[k].points) others[p] = fixed[p];
      x = project_node(a, x, from, others, true);
    }
  return x;
}

Eigen::RowVectorXd PropagationModel::propagate_local(const Eigen::MatrixXd& frames, int K, double noise_cm,
                                                     const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                                                     const std::vector<int>& moved,
                                                     const std::vector<int>& pinned) const {
  const std::vector<char> fixed = fixed_points(from, to, moved, pinned);
  const int P = num_points();
  if (frames.cols() != 2 * P || frames.rows() < 2)
    throw InvalidInput("propagate: need at least 2 frames of " + std::to_string(P) + " points");
  if (K < 2) throw InvalidInput("propagate: the local prediction needs K >= 2 frames");
  // NaN distances would break partial_sort's ordering (undefined behaviour), a NaN ridge the solve.
  if (!from.allFinite() || !to.allFinite()) throw InvalidInput("propagate: a point is not finite");
  if (!std::isfinite(noise_cm) || noise_cm < 0) throw InvalidInput("propagate: the local prediction's noise must be >= 0");
  if (!std::isfinite(options.local_other_side) || options.local_other_side < 0)
    throw InvalidInput("propagate: the local prediction's other-side weight must be >= 0");
  Eigen::RowVectorXd x = move_points(from, to, moved);
  // The points propagate() would change: those of the visited nodes (with their parents' in the
  // Region scope only the move's leaves), not fixed.
  std::vector<char> free(P, 0), scope(P, 0);
  std::vector<int> visit = visit_order(moved);
  std::vector<int> linked_leaves;  // the leaves only a link brought in (the lower lip's upper lip)
  if (options.scope == PropagationScope::Region) {
    // The leaves linked from a moved leaf of local_link_from (the jaw's lower lip moves the upper),
    // or of local_link_from_middle moved elsewhere than at its junctions (the upper lip's middle).
    auto named = [&](const std::vector<std::string>& names, int l) {
      return std::find(names.begin(), names.end(), nodes[l].name) != names.end();
    };
    for (int l : region_leaves(moved)) {
      const bool middle = named(options.local_link_from_middle, l);
      if (!nodes[l].children.empty() || (!named(options.local_link_from, l) && !middle)) continue;
      const auto& pts = nodes[l].points;
      const auto& junctions = nodes[l].junctions;
      auto links = [&](int p) {
        return std::binary_search(pts.begin(), pts.end(), p) &&
               (!middle || named(options.local_link_from, l) ||
                (!junctions.empty() && !std::binary_search(junctions.begin(), junctions.end(), p)));
      };
      if (std::none_of(moved.begin(), moved.end(), links))
        continue;  // in the move only as a linked leaf itself (link_leaves), or at its junctions only
      for (int k : nodes[l].linked)
        if (std::find(visit.begin(), visit.end(), k) == visit.end()) {
          visit.push_back(k);
          // local_link_hold: the lower lip's link only (held on the upper-lip middle's, the ghost-watching
          // user's error after 5 drags rose on StudyTest's 8 targets, 0.171 → 0.207 mm).
          if (named(options.local_link_from, l)) linked_leaves.push_back(k);
        }
    }
  }
  for (int n : visit)
    if (options.scope != PropagationScope::Region || nodes[n].children.empty())
      for (int p : nodes[n].points) free[p] = !fixed[p], scope[p] = 1;
  // PropagationOptions::local_other_side: a one-sided move's other side (held by one_sided) weighed in
  // the search and the regression, its coordinates scaled by the weight's root; at 0 left out.
  std::vector<double> scale(P, 1.0);
  if (options.local_other_side != 1 && options.one_sided && options.scope != PropagationScope::Face) {
    const int side = move_side(from, moved);
    if (side != 0)
      for (int p = 0; p < P; ++p)
        if (side * from(2 * p) <= -kMidlineCm && scope[p] && !free[p]) {
          if (options.local_other_side == 0) scope[p] = 0;
          scale[p] = std::sqrt(options.local_other_side);
        }
  }
  // Conditioned on the fixed points of the scope only: the rest of the face (held where it is,
  // mostly at rest) would pick frames that look like it, not like the move.
  std::vector<int> kc, fc;  // known (fixed) and free coordinates
  for (int p = 0; p < P; ++p) {
    if (fixed[p] && scope[p]) kc.push_back(2 * p), kc.push_back(2 * p + 1);
    if (free[p]) fc.push_back(2 * p), fc.push_back(2 * p + 1);
  }
  if (fc.empty() || kc.empty()) return x;
  const int F = static_cast<int>(frames.rows());
  K = std::min(K, F);
  // The K frames nearest on the known coordinates (squared distance; ties by index, so the
  // answer does not depend on the sort), and weighed by local_link_hold on where a linked leaf's free
  // points are now (PropagationOptions::local_link_hold: of the frames alike on the drag, those that
  // move the other lip least).
  std::vector<int> hc;
  if (options.local_link_hold > 0)
    for (int l : linked_leaves)
      for (int p : nodes[l].points)
        if (free[p]) hc.push_back(2 * p), hc.push_back(2 * p + 1);
  std::vector<std::pair<double, int>> dist(F);
  for (int i = 0; i < F; ++i) {
    double s = 0, h = 0;
    for (int c : kc) s += scale[c / 2] * scale[c / 2] * (frames(i, c) - x(c)) * (frames(i, c) - x(c));
    for (int c : hc) h += (frames(i, c) - x(c)) * (frames(i, c) - x(c));
    dist[i] = {s + options.local_link_hold * h, i};
  }
  std::partial_sort(dist.begin(), dist.begin() + K, dist.end());
  const int dk = static_cast<int>(kc.size()), df = static_cast<int>(fc.size());
  Eigen::MatrixXd Xk(K, dk), Xf(K, df);
  for (int r = 0; r < K; ++r) {
    const int i = dist[r].second;
    for (int j = 0; j < dk; ++j) Xk(r, j) = scale[kc[j] / 2] * frames(i, kc[j]);
    for (int j = 0; j < df; ++j) Xf(r, j) = frames(i, fc[j]);
  }
  const Eigen::RowVectorXd mk = Xk.colwise().mean(), mf = Xf.colwise().mean();
  Xk.rowwise() -= mk;
  Xf.rowwise() -= mf;
  Eigen::VectorXd z(dk);
  for (int j = 0; j < dk; ++j) z(j) = scale[kc[j] / 2] * x(kc[j]) - mk(j);
  // x_f = m_f + Σ_fk (Σ_kk + s²I)⁻¹ z with Σ = XᵀX/(K−1), in the K×K (dual) form: the known
  // coordinates outnumber the frames once many points are placed.
  Eigen::MatrixXd G = Xk * Xk.transpose();
  G.diagonal().array() += (K - 1) * std::max(noise_cm * noise_cm, 1e-12);
  const Eigen::VectorXd a = Eigen::LDLT<Eigen::MatrixXd>(G).solve(Xk * z);
  const Eigen::VectorXd pf = mf.transpose() + Xf.transpose() * a;
  if (!pf.allFinite()) throw SolverError("propagation: the local prediction gave non-finite points");
  for (int j = 0; j < df; ++j) x(fc[j]) = pf(j);
  return x;
}

std::string PropagationModel::serialize() const {
  BinaryWriter w;
  w.u32(kFormat);
  w.f64(options.free_weight);
  w.f64(options.prior);
  w.u32(options.relative ? 1 : 0);
  w.u32(static_cast<uint32_t>(options.scope));
  w.u32(options.one_sided ? 1 : 0);
  w.u64(nodes.size());
  for (const auto& n : nodes) {
    w.str(n.name);
    w.ints(n.points);
    w.i32(n.parent);
    w.ints(n.children);
    w.ints(n.linked);
    w.ints(n.junctions);
    w.matrix(n.pca.mean);
    w.matrix(n.pca.basis);
    w.matrix(n.pca.variance);
    w.matrix(n.pca.spectrum);
    w.matrix(n.score_min);
    w.matrix(n.score_max);
  }
  return w.bytes();
}

PropagationModel PropagationModel::deserialize(const std::string& bytes) {
  BinaryReader r(bytes, "propagation model");
  const uint32_t format = r.u32();
  if (format < 1 || format > kFormat) r.fail("unknown format (rebuild the database with mien build-db)");
  PropagationModel m;
  m.format = format;
  m.options.free_weight = r.f64();
  m.options.prior = r.f64();
  if (format >= 2) m.options.relative = r.u32() != 0;  // format 1 had no flag (absolute)
  if (format >= 3) {  // formats 1 and 2 had no scope: the whole face, as the paper
    const uint32_t sc = r.u32();
    if (sc > 2) r.fail("unknown propagation scope");
    m.options.scope = static_cast<PropagationScope>(sc);
    m.options.one_sided = r.u32() != 0;
  }
  const uint64_t count = r.u64();
  if (count > 1000) r.fail("too many nodes");
  for (uint64_t i = 0; i < count; ++i) {
    PropagationNode n;
    n.name = r.str();
    n.points = r.ints();
    n.parent = r.i32();
    n.children = r.ints();
    if (format >= 4) n.linked = r.ints();  // older formats: no linked leaves
    if (format >= 6) n.junctions = r.ints();  // older formats: none (the upper lip's middle links nothing)
    const Eigen::MatrixXd mean = r.matrix(), basis = r.matrix(), variance = r.matrix(), spectrum = r.matrix();
    const auto D = static_cast<Eigen::Index>(2 * n.points.size());
    if (mean.rows() != 1 || mean.cols() != D || basis.rows() != D || variance.cols() != 1 ||
        variance.rows() != basis.cols() || spectrum.cols() != 1 || spectrum.rows() != D)
      r.fail("node " + n.name + " has inconsistent sizes");
    n.pca.mean = mean;
    n.pca.basis = basis;
    n.pca.variance = variance;
    n.pca.spectrum = spectrum;
    if (format >= 5) {  // older formats: no captured extent (unbounded)
      const Eigen::MatrixXd lo = r.matrix(), hi = r.matrix();
      if (lo.cols() != 1 || hi.cols() != 1 || lo.rows() != basis.cols() || hi.rows() != basis.cols() ||
          (lo.array() > hi.array()).any())
        r.fail("node " + n.name + " has an inconsistent captured extent");
      n.score_min = lo;
      n.score_max = hi;
    }
    m.nodes.push_back(std::move(n));
  }
  if (!r.done()) r.fail("trailing bytes");
  const int N = static_cast<int>(m.nodes.size());
  for (int i = 0; i < N; ++i) {
    const auto& n = m.nodes[i];
    if ((n.parent < 0) != (i == N - 1) || n.parent >= N || n.parent == i) r.fail("bad parent of node " + n.name);
    for (int c : n.children)
      if (c < 0 || c >= N || m.nodes[c].parent != i) r.fail("bad child of node " + n.name);
    for (int l : n.linked)
      if (l < 0 || l >= N || l == i || !m.nodes[l].children.empty() || !n.children.empty())
        r.fail("bad linked leaf of node " + n.name);
    for (int p : n.points)
      if (p < 0 || p >= static_cast<int>(m.nodes.back().points.size())) r.fail("bad point in node " + n.name);
    for (int p : n.junctions)
      if (!std::binary_search(n.points.begin(), n.points.end(), p)) r.fail("bad junction of node " + n.name);
  }
  return m;
}

std::vector<PropagationScore> evaluate_propagation(const MotionFrames& frames, const Eigen::RowVectorXd& start,
                                                   const Layout& portrait, int stride,
                                                   const PropagationOptions& opt, int leaf_k, int mid_k,
                                                   int root_k, const std::vector<MiddleNode>& middle) {
  const int T = static_cast<int>(frames.take_names.size());
  if (T < 2) throw InvalidInput("propagation eval: need at least 2 takes for leave-one-out");
  if (stride < 1) throw InvalidInput("propagation eval: stride must be >= 1");
  if (start.size() != frames.portraits.cols())
    throw InvalidInput("propagation eval: start portrait has the wrong size");
  std::vector<PropagationScore> rows;
  PropagationScore all;
  all.region = "all";
  for (int t = 0; t < T; ++t) {
    PropagationModel model =
        PropagationModel::fit(frames.select_take(t, false).portraits, portrait, leaf_k, mid_k, root_k, middle);
    model.options = opt;
    if (rows.empty())
      for (const auto& n : model.nodes)
        if (n.children.empty()) rows.push_back({n.name});
    const int P = model.num_points();
    int seen = 0;
    for (int i = 0; i < frames.size(); ++i) {
      if (frames.take[i] != t || seen++ % stride) continue;
      const Eigen::RowVectorXd target = frames.portraits.row(i);
      for (size_t r = 0; r < rows.size(); ++r) {
        const auto& moved = model.nodes[model.find(rows[r].region)].points;
        const Eigen::RowVectorXd on = model.propagate(start, target, moved);
        const Eigen::RowVectorXd off = move_points(start, target, moved);
        std::vector<char> fixed(P, 0);
        for (int p : moved) fixed[p] = 1;
        const Eigen::RowVectorXd flat = model.project_node(model.root(), off, start, fixed);
        const Eigen::RowVectorXd mean = move_points(model.nodes[model.root()].pca.mean, target, moved);
        double e_on = 0, e_off = 0, e_root = 0, e_mean = 0;
        int others = 0;
        for (int p = 0; p < P; ++p) {
          if (std::binary_search(moved.begin(), moved.end(), p)) continue;
          e_on += (on.segment<2>(2 * p) - target.segment<2>(2 * p)).norm();
          e_off += (off.segment<2>(2 * p) - target.segment<2>(2 * p)).norm();
          e_root += (flat.segment<2>(2 * p) - target.segment<2>(2 * p)).norm();
          e_mean += (mean.segment<2>(2 * p) - target.segment<2>(2 * p)).norm();
          ++others;
        }
        // Running means, in mm.
        for (PropagationScore* s : {&rows[r], &all}) {
          s->trials++;
          s->error_on_mm += (10.0 * e_on / others - s->error_on_mm) / s->trials;
          s->error_off_mm += (10.0 * e_off / others - s->error_off_mm) / s->trials;
          s->error_root_mm += (10.0 * e_root / others - s->error_root_mm) / s->trials;
          s->error_mean_mm += (10.0 * e_mean / others - s->error_mean_mm) / s->trials;
        }
      }
    }
  }
  rows.push_back(all);
  return rows;
}

}  // namespace mien
