#include "mien/refine/refine.h"

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>

#include "mien/core/errors.h"

namespace mien {

namespace {
// r += d·h, the inner step of the bounded solve (most of its time: ~60 sweeps of 53 columns). Also
// compiled for AVX, chosen at load time; no FMA, so both give the same bits.
[[gnu::target_clones("avx", "default")]] void add_scaled(double* r, const double* h, double d, Eigen::Index n) {
  for (Eigen::Index j = 0; j < n; ++j) r[j] += d * h[j];
}

// A weight is the edit's own when its reach exceeds this (RefineOptions::reach_gain): its prior is
// split from the others' and, with propagation off, its precision is not floored (unreached_floor).
constexpr double kOwnReach = 0.2;

// The side of the face a neutral portrait's x (cm) lies on: +1, −1, or 0 within 1 mm of the
// midline (split_sides: such points belong to neither side).
int side_of(double x) { return x > 0.1 ? 1 : x < -0.1 ? -1 : 0; }

// The blend of the K nearest frames' weights with the kit's rest pose (every weight 0) as one more
// candidate at distance d_rest, in the place of the farthest neighbour when it is nearer.
Eigen::RowVectorXd blend_with_rest(const Eigen::MatrixXd& weights, Neighbors nb, double d_rest) {
  const bool rest = !nb.distance.empty() && d_rest < nb.distance.back();
  if (rest) nb.distance.back() = d_rest;
  std::vector<double> w = idw_weights(nb.distance);
  if (rest) nb.index.pop_back(), w.pop_back();  // the rest's weights are all 0: its share adds nothing
  return blend_rows(weights, nb.index, w);
}

}  // namespace

SolverKind parse_solver(const std::string& s) {
  if (s == "paper") return SolverKind::Paper;
  if (s == "refine") return SolverKind::Refine;
  throw InvalidInput("unknown solver '" + s + "' (paper or refine)");
}

RefineSolver::RefineSolver(const Database& db, const FaceKit& kit, RefineOptions opt)
    : db_(db), kit_(kit), opt_(opt), group_knn_(db.frames.portraits) {
  if (db.weight_names != kit.expression_names())
    throw InvalidInput("refine: the database was built with a different face kit");
  // The points' fit weights (mien probes takes them from the command line): a negative one makes
  // the fit's matrix indefinite and a NaN poisons every weight, with no error.
  // The other edit terms likewise: a negative penalty rewards what it should cost, and a zero
  // placed_prior scales a weight's prior precision to nothing (the fit loses its definiteness).
  for (const auto& [name, v] : {std::pair<const char*, double>{"placed_weight", opt_.placed_weight},
                                {"stale_weight", opt_.stale_weight}, {"predicted_weight", opt_.predicted_weight},
                                {"prior_weight", opt_.prior_weight}, {"ridge", opt_.ridge},
                                {"reach_gain", opt_.reach_gain}, {"gaze_conjugate", opt_.gaze_conjugate},
                                {"antagonist_weight", opt_.antagonist_weight}, {"unseen_weight", opt_.unseen_weight},
                                {"unseen_jaw_predicted", opt_.unseen_jaw_predicted}})
    if (!(v >= 0) || !std::isfinite(v)) throw InvalidInput(std::string("refine: ") + name + " must be finite and >= 0, not " + std::to_string(v));
  if (!(opt_.unreached_floor >= 0) || !std::isfinite(opt_.unreached_floor))
    throw InvalidInput("refine: unreached_floor must be finite and >= 0, not " + std::to_string(opt_.unreached_floor));
  if (!(opt_.hold_weight >= 0) || !std::isfinite(opt_.hold_weight))
    throw InvalidInput("refine: hold_weight must be finite and >= 0, not " + std::to_string(opt_.hold_weight));
  if (!(opt_.hold_free_mm >= 0) || !std::isfinite(opt_.hold_free_mm))
    throw InvalidInput("refine: hold_free_mm must be finite and >= 0, not " + std::to_string(opt_.hold_free_mm));
  {
    const auto& nm = kit.expression_names();
    const auto f = std::find(nm.begin(), nm.end(), opt_.hold_free_shape);
    hold_free_ = f == nm.end() ? -1 : static_cast<int>(f - nm.begin());
    // A misspelt shape would silently hold the whole area: refuse it (empty: no shape freed).
    if (hold_free_ < 0 && !opt_.hold_free_shape.empty())
      throw InvalidInput("refine: hold_free_shape '" + opt_.hold_free_shape + "' is not one of the kit's shapes");
  }
  if (!(opt_.placed_prior > 0) || !std::isfinite(opt_.placed_prior))
    throw InvalidInput("refine: placed_prior must be finite and > 0, not " + std::to_string(opt_.placed_prior));
  const Layout& P = db.portrait_layout;
  const Eigen::MatrixXd B3 = kit.expression_basis(P.vertices());
  Bp_.resize(2 * P.size(), B3.cols());
  for (int i = 0; i < P.size(); ++i) Bp_.middleRows(2 * i, 2) = B3.middleRows(3 * i, 2);
  p0_ = portrait_of(kit.neutral().V, P);
  c0_ = db.pca.project(p0_);
  Bm_ = kit.expression_basis(db.marker_layout.vertices());
  m0_ = markers_of(kit.neutral().V, db.marker_layout);
  const Eigen::Index E = Bp_.cols();
  P_ = Eigen::MatrixXd::Identity(E, E);
  if (opt_.prior_covariance && db.frames.take_names.size() > 1) {
    // Residuals of the blend for frames matched against the other takes only.
    std::vector<Eigen::RowVectorXd> res;
    for (int i = 0; i < db.size(); i += std::max(1, db.size() / 3000)) {
      const Neighbors nb = db.tree().query(db.coeffs.row(i), 96);
      Neighbors other;
      for (size_t j = 0; j < nb.index.size() && static_cast<int>(other.index.size()) < opt_.K; ++j)
        if (db.frames.take[nb.index[j]] != db.frames.take[i]) {
          other.index.push_back(nb.index[j]);
          other.distance.push_back(nb.distance[j]);
        }
      if (static_cast<int>(other.index.size()) < opt_.K) continue;
      res.push_back(db.frames.weights.row(i) - blend_rows(db.frames.weights, other.index, idw_weights(other.distance)));
    }
    if (res.size() > 2 * static_cast<size_t>(E)) {
      Eigen::MatrixXd R(res.size(), E);
      for (size_t r = 0; r < res.size(); ++r) R.row(r) = res[r];
      Eigen::MatrixXd S = (R.transpose() * R) / static_cast<double>(R.rows());
      S /= S.trace() / E;
      S.diagonal().array() += 1e-3;  // weights the data never moves stay well held
      Eigen::LDLT<Eigen::MatrixXd> ldlt(S);
      if (ldlt.info() != Eigen::Success) throw SolverError("refine: prior covariance is not positive definite");
      P_ = ldlt.solve(Eigen::MatrixXd::Identity(E, E));
      P_ /= P_.trace() / E;
    }
  }
  H_ = Bp_.transpose() * Bp_ + opt_.prior_weight * P_;
  H_.diagonal().array() += opt_.ridge;
  for (Eigen::Index e = 0; e < E; ++e) {
    bool keep = false;
    for (const auto& k : opt_.keep_prior) keep = keep || kit.expression_names()[e].rfind(k, 0) == 0;
    keep_.push_back(keep);
  }
  {
    const auto& nm = kit.expression_names();
    auto at = [&](const std::string& n) { return static_cast<int>(std::find(nm.begin(), nm.end(), n) - nm.begin()); };
    for (const char* g : {"eyeLookDown", "eyeLookUp"}) {
      const int l = at(std::string(g) + "_L"), r = at(std::string(g) + "_R");
      if (l < E && r < E) gaze_pairs_.emplace_back(l, r);
    }
    for (const auto& [a, b] : opt_.antagonists)
      for (const char* side : {"_L", "_R", ""}) {
        const int i = at(a + side), j = at(b + side);
        if (i < E && j < E && i != j) antagonist_pairs_.emplace_back(i, j);
      }
    for (const auto& [a, b] : opt_.unseen_pairs) {
      const int i = at(a), j = at(b);
      if (i < E && j < E && i != j) unseen_pairs_.emplace_back(i, j), unseen_jaw_pair_.push_back(a == "jawOpen" || b == "jawOpen");
    }
  }
  // Each unseen pair's joint motion (both weights 1): its share per point, as motion_share_ (the
  // pair moves together what each moves apart, so its own weights' shares do not tell).
  unseen_share_.resize(P.size(), unseen_pairs_.size());
  for (size_t k = 0; k < unseen_pairs_.size(); ++k) {
    const Eigen::VectorXd j = Bp_.col(unseen_pairs_[k].first) + Bp_.col(unseen_pairs_[k].second);
    for (int i = 0; i < P.size(); ++i) unseen_share_(i, k) = j.segment<2>(2 * i).squaredNorm();
    if (unseen_share_.col(k).sum() > 0) unseen_share_.col(k) /= unseen_share_.col(k).sum();
  }
  influence_.resize(P.size(), E);
  for (int i = 0; i < P.size(); ++i)
    for (Eigen::Index e = 0; e < E; ++e) influence_(i, e) = Bp_.block(2 * i, e, 2, 1).norm();
  motion_share_ = influence_.array().square().matrix();
  for (Eigen::Index e = 0; e < E; ++e) {
    if (motion_share_.col(e).sum() > 0) motion_share_.col(e) /= motion_share_.col(e).sum();
    if (influence_.col(e).maxCoeff() > 0) influence_.col(e) /= influence_.col(e).maxCoeff();
  }
  for (Eigen::Index e = 0; e < E; ++e) {
    double pos = 0, neg = 0, ignored = 0;
    for (int i = 0; i < P.size(); ++i) {
      const int si = side_of(p0_(2 * i));
      (si > 0 ? pos : si < 0 ? neg : ignored) += influence_(i, e) * influence_(i, e);
    }
    side_.push_back(pos > 3 * neg ? 1 : neg > 3 * pos ? -1 : 0);
  }
  // Local-prior groups: the layout's regions, the lips as a whole and each half of them.
  {
    const double tol = 1e-3;
    std::vector<std::vector<int>> pts;
    std::vector<std::string> names;
    for (const std::string& r : P.regions())
      if (r != "upper_lip" && r != "lower_lip") pts.push_back(P.in_region(r)), names.push_back(r);
    std::vector<int> lips, lips_l, lips_r;
    for (int i = 0; i < P.size(); ++i) {
      if (P.points[i].region != "upper_lip" && P.points[i].region != "lower_lip") continue;
      lips.push_back(i);
      if (p0_(2 * i) > -tol) lips_l.push_back(i);
      if (p0_(2 * i) < tol) lips_r.push_back(i);
    }
    const int g_lips = static_cast<int>(pts.size());
    if (!lips.empty()) pts.insert(pts.end(), {lips, lips_l, lips_r});
    for (const auto& g : pts) {
      std::vector<int> cols;
      for (int i : g) cols.insert(cols.end(), {2 * i, 2 * i + 1});
      group_cols_.push_back(cols);
      if (opt_.local_prior) group_knn_.prepare(cols);
    }
    // Each region's mirror region (the left eye's is the right eye), by the layout's mirror points.
    for (size_t g = 0; g < pts.size(); ++g) {
      int m = -1;
      const int q = pts[g].empty() ? -1 : P.points[pts[g][0]].mirror;
      if (g < static_cast<size_t>(g_lips) && q >= 0)
        for (size_t h = 0; h < static_cast<size_t>(g_lips); ++h)
          if (h != g && std::find(pts[h].begin(), pts[h].end(), q) != pts[h].end()) m = static_cast<int>(h);
      group_mirror_.push_back(m);
    }
    point_groups_.resize(P.size());
    for (size_t g = 0; g < pts.size(); ++g)
      for (int i : pts[g]) point_groups_[i].push_back(static_cast<int>(g));
    for (Eigen::Index e = 0; e < E; ++e) {
      int best = -1;
      double best_s = 1e-6;
      for (int g = 0; g < static_cast<int>(pts.size()) && g <= g_lips; ++g) {
        double sum = 0;
        for (int i : pts[g]) sum += influence_(i, e) * influence_(i, e);
        if (sum > best_s) best_s = sum, best = g;
      }
      if (best == g_lips && !lips.empty()) {
        // A lip weight: its side's half when it moves one side 3× more than the other.
        double l = 0, r = 0;
        for (int i : lips) (p0_(2 * i) > 0 ? l : r) += std::abs(p0_(2 * i)) < tol ? 0 : influence_(i, e);
        best = l > 3 * r ? g_lips + 1 : r > 3 * l ? g_lips + 2 : g_lips;
      }
      shape_group_.push_back(best);
    }
  }
  // Upper/lower partners of the eyelids and the inner lips, paired by x on the rest portrait.
  for (const std::string curve : {"eye_left", "eye_right", "lip_inner"}) {
    std::vector<int> up, lo;
    for (int i = 0; i < P.size(); ++i) {
      if (P.points[i].curve != curve) continue;
      if (P.points[i].name.find("upper") != std::string::npos) up.push_back(i);
      if (P.points[i].name.find("lower") != std::string::npos) lo.push_back(i);
    }
    for (int u : up) {
      int best = -1;
      for (int l : lo)
        if (best < 0 || std::abs(p0_(2 * l) - p0_(2 * u)) < std::abs(p0_(2 * best) - p0_(2 * u))) best = l;
      if (best >= 0) pairs_.emplace_back(u, best);
    }
  }
  // Real faces never self-intersect, so a gap as small as the data's is allowed and no smaller
  // (lips that roll in can cross in projection). A convex blend of frames always satisfies it.
  for (auto [u, l] : pairs_)
    bound_.push_back((db.frames.portraits.col(2 * u + 1) - db.frames.portraits.col(2 * l + 1)).minCoeff());
}

Eigen::RowVectorXd RefineSolver::portrait_of_weights(const Eigen::VectorXd& w) const {
  return p0_ + (Bp_ * w).transpose();
}

double RefineSolver::crossing(const Eigen::RowVectorXd& p) const {
  double worst = -1e9;
  for (size_t k = 0; k < pairs_.size(); ++k) {
    const auto [u, l] = pairs_[k];
    worst = std::max(worst, bound_[k] - (p(2 * u + 1) - p(2 * l + 1)));
  }
  return worst;
}

std::vector<int> stale_points(const Layout& P, const std::vector<int>& placed) {
  std::vector<std::string> edited;
  for (int i : placed) {
    if (i < 0 || i >= P.size()) throw InvalidInput("stale points: placed point " + std::to_string(i) + " out of range");
    edited.push_back(P.points[i].region);
  }
  std::vector<int> out;
  for (int i = 0; i < P.size(); ++i)
    if (std::find(edited.begin(), edited.end(), P.points[i].region) != edited.end() &&
        std::find(placed.begin(), placed.end(), i) == placed.end())
      out.push_back(i);
  return out;
}

Eigen::VectorXd RefineSolver::refine_weights(const Eigen::RowVectorXd& q, const Eigen::VectorXd& prior,
                                             const std::vector<int>& placed, double prior_scale,
                                             const std::vector<int>& stale, const std::vector<int>& predicted,
                                             const FaceHold& hold) const {
  const Eigen::Index E = Bp_.cols();
  if (prior.size() != E) throw InvalidInput("refine: prior has the wrong number of weights");
  check_query(q, placed, stale, predicted);
  check_hold(hold);
  Eigen::MatrixXd H;
  Eigen::VectorXd g;
  if (placed.empty() && prior_scale == 1.0) {
    H = H_;
    g = Bp_.transpose() * (q - p0_).transpose() + opt_.prior_weight * (P_ * prior);
  } else {
    // Placed points weigh more in the fit; the prior of each weight that moves them is scaled
    // toward placed_prior (D·P·D keeps the precision positive definite).
    Eigen::VectorXd a = Eigen::VectorXd::Ones(q.size());
    // A weight's reach: four times the share of its portrait motion (squared) on placed points, at
    // most 1: the edit's own shapes, not those that merely touch the edited part.
    Eigen::VectorXd reach = reach_of(placed);
    for (int i : stale) a.segment<2>(2 * i).setConstant(opt_.stale_weight);
    for (int i : predicted) a.segment<2>(2 * i).setConstant(opt_.predicted_weight);
    for (int i : placed) a.segment<2>(2 * i).setConstant(opt_.placed_weight);
    for (Eigen::Index e = 0; e < E; ++e)
      if (keep_[e]) reach(e) = 0;
    const Eigen::VectorXd d = (1.0 - (1.0 - std::sqrt(std::max(0.0, opt_.placed_prior))) * reach.array()).matrix();
    // Split the precision into the edited weights' block and the rest's (both principal
    // submatrices of a positive definite matrix, so the result stays positive definite).
    Eigen::MatrixXd Pb = P_;
    if (opt_.placed_prior < 1.0)
      for (Eigen::Index i = 0; i < E; ++i)
        for (Eigen::Index j = 0; j < E; ++j)
          if ((reach(i) > kOwnReach) != (reach(j) > kOwnReach)) Pb(i, j) = 0;
    if (opt_.split_sides) {
      // Placed points on one side only: the other side's weights become a block of their own (a
      // principal submatrix again, so Pb stays positive definite).
      int side = 0;
      bool one = true;
      for (int i : placed) {
        const int si = side_of(p0_(2 * i));
        if (si != 0 && side != 0 && si != side) one = false;
        if (si != 0) side = si;
      }
      if (one && side != 0) {
        for (Eigen::Index i = 0; i < E; ++i)
          for (Eigen::Index j = 0; j < E; ++j)
            if ((side_[i] == -side) != (side_[j] == -side)) Pb(i, j) = 0;
        // The edited weights (reach > 0.2, this side or the midline) are held by their marginal prior
        // over the mirror region's weights M, not by their prior given M (P's block): Q = P_KK −
        // P_KM P_MM⁻¹ P_MK is the precision of the rest K with M unknown, positive definite, and so is
        // its edited block.
        std::vector<char> twin(group_mirror_.size(), 0);
        for (int i : placed)
          for (int g : point_groups_[i])
            if (group_mirror_[g] >= 0) twin[group_mirror_[g]] = 1;
        std::vector<Eigen::Index> K, M;
        for (Eigen::Index e = 0; e < E; ++e)
          (side_[e] == -side && shape_group_[e] >= 0 && twin[shape_group_[e]] ? M : K).push_back(e);
        if (!M.empty() && opt_.placed_prior < 1.0) {
          Eigen::MatrixXd PKM(K.size(), M.size()), PMM(M.size(), M.size());
          for (size_t a = 0; a < K.size(); ++a)
            for (size_t b = 0; b < M.size(); ++b) PKM(a, b) = P_(K[a], M[b]);
          for (size_t a = 0; a < M.size(); ++a)
            for (size_t b = 0; b < M.size(); ++b) PMM(a, b) = P_(M[a], M[b]);
          const Eigen::MatrixXd C = PKM * Eigen::LLT<Eigen::MatrixXd>(PMM).solve(PKM.transpose());
          for (size_t a = 0; a < K.size(); ++a)
            for (size_t b = 0; b < K.size(); ++b)
              if (reach(K[a]) > kOwnReach && reach(K[b]) > kOwnReach && side_[K[a]] != -side && side_[K[b]] != -side)
                Pb(K[a], K[b]) = P_(K[a], K[b]) - C(a, b);
        }
      }
    }
    Eigen::MatrixXd Pd = prior_scale * (d.asDiagonal() * Pb * d.asDiagonal());
    // With propagation off, the weights the drag does not reach keep at least the floor's precision
    // (a non-negative diagonal added: Pd stays positive definite).
    if (!stale.empty() && opt_.unreached_floor > 0)
      for (Eigen::Index e = 0; e < E; ++e)
        if (reach(e) <= kOwnReach) Pd(e, e) += prior_scale * std::max(0.0, opt_.unreached_floor - P_(e, e));
    H = Bp_.transpose() * a.asDiagonal() * Bp_ + opt_.prior_weight * Pd;
    H.diagonal().array() += opt_.ridge;
    g = Bp_.transpose() * a.asDiagonal() * (q - p0_).transpose() + opt_.prior_weight * (Pd * prior);
    if (!placed.empty() && opt_.gaze_conjugate > 0)
      for (auto [l, r] : gaze_pairs_) {  // ρ (w_l − w_r)²: positive semidefinite, keeps H positive definite
        H(l, l) += opt_.gaze_conjugate, H(r, r) += opt_.gaze_conjugate;
        H(l, r) -= opt_.gaze_conjugate, H(r, l) -= opt_.gaze_conjugate;
      }
  }
  // The sweeps below stop after max_sweeps, short of the minimum on this ill-conditioned H (smallest
  // eigenvalue ~0.01), so they start from the prior and stay near it. The options above were tuned on
  // them: the exact minimum of the same objective did less of what was meant (19 of 30 probes from the
  // neutral instead of 28: the gaze drifts under a closing lid; docs/ACCURACY.md, probes' ninth round).
  // The edit's pairs that must not co-activate, each with its penalty ρ (ρ·w_a·w_b): the antagonists,
  // and the unseen pairs as far as the placed and predicted points do not see their joint motion.
  std::vector<std::pair<int, int>> pairs;
  std::vector<double> rho;
  if (!placed.empty()) {
    if (opt_.antagonist_weight > 0)
      for (auto ab : antagonist_pairs_) pairs.push_back(ab), rho.push_back(opt_.antagonist_weight);
    for (size_t k = 0; k < unseen_pairs_.size(); ++k) {
      double seen = 0;
      for (int i : placed) seen += unseen_share_(i, k);
      // A predicted point sees the jaw's pair (lips closed over a dropped jaw) only in part
      // (unseen_jaw_predicted); the other pairs in full.
      const double f = unseen_jaw_pair_[k] ? opt_.unseen_jaw_predicted : 1.0;
      for (int i : predicted) seen += f * unseen_share_(i, k);
      const double r = opt_.unseen_weight * (1 - std::min(1.0, opt_.reach_gain * seen));
      if (r > 0) pairs.push_back(unseen_pairs_[k]), rho.push_back(r);
    }
  }
  for (size_t k = 0; k < pairs.size(); ++k) {
    const auto [a, b] = pairs[k];
    H(a, b) += rho[k], H(b, a) += rho[k];
  }
  // The held points' faces (FaceHold): hold_weight · (w − w_h)ᵀ G_p (w − w_h) for each, G_p positive
  // semidefinite, so H stays positive definite.
  if (opt_.hold_weight > 0)
    for (size_t k = 0; k < hold.points.size(); ++k) {
      const Eigen::MatrixXd& G = holds().G[hold.points[k]];
      const double wk = opt_.hold_weight * (hold.scale.empty() ? 1.0 : hold.scale[k]);
      if (wk == 0) continue;
      H += wk * G;
      g += wk * (G * hold.weights[hold.weights.size() == 1 ? 0 : k]);
    }
  Eigen::VectorXd w = prior.cwiseMax(0.0).cwiseMin(1.0);
  std::vector<double> penalty(pairs_.size(), 0.0);
  for (int round = 0; round < 4; ++round) {
    // Projected Gauss–Seidel on ½wᵀHw − gᵀw (+ ρ·w_a·w_b for each antagonist pair in an edit: it adds
    // ρ to H's two off-diagonal entries and leaves each weight's own curvature, so each step still
    // minimises exactly along its weight) over the box [0,1]^E; r = Hw − g kept current.
    Eigen::VectorXd r = H * w - g;
    for (int sweep = 0; sweep < opt_.max_sweeps; ++sweep) {
      double change = 0;
      for (Eigen::Index i = 0; i < E; ++i) {
        const double wi = std::clamp(w(i) - r(i) / H(i, i), 0.0, 1.0);
        const double d = wi - w(i);
        if (d != 0) {
          add_scaled(r.data(), H.col(i).data(), d, E);
          w(i) = wi;
          change = std::max(change, std::abs(d));
        }
      }
      if (change < 1e-7) break;
    }
    // Penalise each eyelid or lip pair that crosses (harder each round), and solve again.
    const Eigen::RowVectorXd p = portrait_of_weights(w);
    bool added = false;
    for (size_t k = 0; k < pairs_.size(); ++k) {
      const auto [u, l] = pairs_[k];
      if (p(2 * u + 1) - p(2 * l + 1) >= bound_[k]) continue;
      // gap(w) = c + aᵀw ≥ bound  →  penalty ρ (aᵀw − (bound − c))².
      const Eigen::VectorXd a = (Bp_.row(2 * u + 1) - Bp_.row(2 * l + 1)).transpose();
      const double c = p0_(2 * u + 1) - p0_(2 * l + 1);
      const double rho = penalty[k] == 0 ? 1e2 : 9 * penalty[k];  // total ρ grows 10× a round
      penalty[k] += rho;
      H += rho * a * a.transpose();
      g += rho * (bound_[k] - c) * a;
      added = true;
    }
    if (!added) break;
  }
  // Whatever is left, move toward the prior just enough: gaps are linear in w and the prior
  // (a convex blend of real frames) satisfies every bound.
  const Eigen::VectorXd w0 = prior.cwiseMax(0.0).cwiseMin(1.0);
  const Eigen::RowVectorXd p = portrait_of_weights(w), p_prior = portrait_of_weights(w0);
  double t = 0;
  for (size_t k = 0; k < pairs_.size(); ++k) {
    const auto [u, l] = pairs_[k];
    const double gw = p(2 * u + 1) - p(2 * l + 1), gp = p_prior(2 * u + 1) - p_prior(2 * l + 1);
    if (gw < bound_[k] && gp > gw) t = std::max(t, std::min(1.0, (bound_[k] - gw) / (gp - gw)));
  }
  if (t > 0) w = (1 - t) * w + t * w0;
  return w;
}

Eigen::VectorXd RefineSolver::reach_of(const std::vector<int>& placed) const {
  Eigen::VectorXd reach = Eigen::VectorXd::Zero(Bp_.cols());
  for (int i : placed) reach += motion_share_.row(i).transpose();
  return (opt_.reach_gain * reach).cwiseMin(1.0);
}

Eigen::VectorXd RefineSolver::local(const Eigen::RowVectorXd& q, Eigen::VectorXd prior, const std::vector<int>& placed,
                                    const std::vector<int>& predicted, const std::vector<int>& stale) const {
  std::vector<char> is_placed(q.size() / 2, 0), is_predicted(q.size() / 2, 0), is_stale(q.size() / 2, 0);
  for (int i : placed) is_placed[i] = 1;
  for (int i : predicted) is_predicted[i] = 1;
  for (int i : stale) is_stale[i] = 1;
  const Eigen::VectorXd reach = opt_.unreached_local_prior && !stale.empty() ? reach_of(placed) : Eigen::VectorXd();
  // The K frames nearest to q on some of group g's coordinates (positions `use` in its columns).
  // Whether the edit touched group g (a point of it placed or predicted).
  auto touched = [&](int g) {
    for (int c : group_cols_[g])
      if (is_placed[c / 2] || is_predicted[c / 2]) return true;
    return false;
  };
  // The rest pose is a candidate only where the edit has not touched (rest_in_prior): a touched part
  // is being shaped toward an expression, and its prior is the data's.
  auto nearest_blend = [&](int g, const std::vector<int>& use) {
    std::vector<int> cols;
    for (int k : use) cols.push_back(group_cols_[g][k]);
    const Neighbors nb = group_knn_.query(q, cols, opt_.K);
    if (!opt_.rest_in_prior || touched(g)) return Eigen::RowVectorXd(blend_rows(db_.frames.weights, nb.index, idw_weights(nb.distance)));
    double d2 = 0;  // on the same coordinates, summed as the search sums them
    for (int c : cols) d2 += (q(c) - p0_(c)) * (q(c) - p0_(c));
    return blend_with_rest(db_.frames.weights, nb, std::sqrt(d2));
  };
  for (int g = 0; g < static_cast<int>(group_cols_.size()); ++g) {
    bool any = false, any_kept = false;
    for (size_t e = 0; e < shape_group_.size(); ++e)
      if (shape_group_[e] == g) (keep_[e] ? any_kept : any) = true;
    if (any) {
      std::vector<int> all(group_cols_[g].size());
      for (size_t k = 0; k < all.size(); ++k) all[k] = static_cast<int>(k);
      const Eigen::RowVectorXd w = nearest_blend(g, all);
      for (size_t e = 0; e < shape_group_.size(); ++e)
        if (shape_group_[e] == g && !keep_[e]) prior(e) = w(e);
      if (reach.size() > 0) {
        // With propagation off, a weight the drag does not reach (unreached_local_prior) takes its prior
        // from the group's points the edit left untouched, when the group has stale points and 2 such.
        std::vector<int> untouched;
        bool has_stale = false;
        for (size_t k = 0; k < group_cols_[g].size(); ++k) {
          const int i = group_cols_[g][k] / 2;
          has_stale = has_stale || is_stale[i];
          if (!is_placed[i] && !is_predicted[i] && !is_stale[i]) untouched.push_back(static_cast<int>(k));
        }
        if (has_stale && untouched.size() >= 4) {  // columns: 2 points
          const Eigen::RowVectorXd wu = nearest_blend(g, untouched);
          for (size_t e = 0; e < shape_group_.size(); ++e)
            if (shape_group_[e] == g && !keep_[e] && reach(e) <= kOwnReach) prior(e) = wu(e);
        }
      }
    }
    if (any_kept) {
      // Weights the portrait cannot tell apart from the edit (gaze from a lid): from the
      // group's points the user did not place, so a lid dragged shut does not look down.
      // Points propagation predicted from the placed ones say no more than those: they are left out too.
      std::vector<int> use;
      for (size_t k = 0; k < group_cols_[g].size(); ++k)
        if (!is_placed[group_cols_[g][k] / 2] && !is_predicted[group_cols_[g][k] / 2]) use.push_back(static_cast<int>(k));
      int from = g;
      if (use.size() < 4 && group_mirror_[g] >= 0) {
        // Nothing of this eye is left untouched: gaze is conjugate, so take it from the mirror
        // region's untouched points (the other eye), when it has enough.
        const int m = group_mirror_[g];
        std::vector<int> use_m;
        for (size_t k = 0; k < group_cols_[m].size(); ++k)
          if (!is_placed[group_cols_[m][k] / 2] && !is_predicted[group_cols_[m][k] / 2]) use_m.push_back(static_cast<int>(k));
        if (use_m.size() >= 4) from = m, use = use_m;
      }
      bool fallback = false;
      if (use.size() < 4) {
        // Both eyes placed or predicted: the gaze is what frames like this eye show, from all of its
        // points. Not the whole face's prior: its nearest frames change with every edit of the
        // mouth, and would move a finished eye's gaze (and with it its lids) each time.
        use.resize(group_cols_[g].size());
        for (size_t k = 0; k < use.size(); ++k) use[k] = static_cast<int>(k);
        from = g;
        // Most of such an eye may be propagation's guess, with the gaze of the frames it came from (a lid
        // dragged 85% down: blink 0.5 + look down 0.5, as those frames are); the rest gaze in its place
        // cost the study's users more than it gave (docs/ACCURACY.md, probes' thirteenth and fourteenth rounds).
        fallback = true;
      }
      // Except for an eye drawn shut: with the lids together the portrait shows no gaze, and the
      // frames nearest to a closed eye look down (eyeLookDown 0.5 for both lids dragged shut with
      // Symmetric on, blinks 0.66). At most kShut of the rest portrait's lid gap the prior is the
      // rest gaze (0); up to kOpen it blends into the eye's own (docs/ACCURACY.md, eighth round).
      double scale = 1;
      if (fallback) {
        constexpr double kShut = 0.08, kOpen = 0.12;
        double open = 0;
        int n = 0;
        for (auto [u, l] : pairs_) {
          const double rest = p0_(2 * u + 1) - p0_(2 * l + 1);
          if (rest <= 1e-9 || std::find(group_cols_[g].begin(), group_cols_[g].end(), 2 * u + 1) == group_cols_[g].end())
            continue;
          open += (q(2 * u + 1) - q(2 * l + 1)) / rest;
          ++n;
        }
        if (n > 0) scale = std::clamp((open / n - kShut) / (kOpen - kShut), 0.0, 1.0);
      }
      const Eigen::RowVectorXd w = scale > 0 ? nearest_blend(from, use) : Eigen::RowVectorXd::Zero(prior.size());
      for (size_t e = 0; e < shape_group_.size(); ++e)
        if (shape_group_[e] == g && keep_[e]) prior(e) = scale * w(e);
    }
  }
  return prior;
}

void RefineSolver::check_query(const Eigen::RowVectorXd& q, const std::vector<int>& placed,
                               const std::vector<int>& stale, const std::vector<int>& predicted) const {
  if (q.size() != p0_.size() || !q.allFinite()) throw InvalidInput("refine: portrait has the wrong size or a non-finite value");
  auto in_range = [&](const std::vector<int>& points, const char* what) {
    for (int i : points)
      if (i < 0 || 2 * i >= q.size()) throw InvalidInput(std::string("refine: ") + what + " point " + std::to_string(i) + " out of range");
  };
  in_range(placed, "placed"), in_range(stale, "stale"), in_range(predicted, "predicted");
}

const RefineSolver::HoldAreas& RefineSolver::holds() const {
  // Built on the first FaceHold (most solvers never see one): each portrait point's face, the
  // face-region vertices nearest to it at rest within 1 cm (the study's face area of a region is the
  // union of its points'), and its mean BᵀB there. call_once: a solver shared across threads builds it once.
  std::call_once(holds_once_, [this] {
    const Layout& P = db_.portrait_layout;
    const Eigen::MatrixXd& V = kit_.neutral().V;
    const std::vector<int> pv = P.vertices();
    const Eigen::Index E = Bp_.cols();
    holds_.area.resize(P.size());
    for (int v : kit_.face_region()) {
      int best = -1;
      double bd = 1.0;  // cm²
      for (int p = 0; p < P.size(); ++p) {
        const double d = (V.row(v) - V.row(pv[p])).squaredNorm();
        if (d <= bd && (best < 0 || d < bd)) bd = d, best = p;
      }
      if (best >= 0) holds_.area[best].push_back(v);
    }
    holds_.G.assign(P.size(), Eigen::MatrixXd::Zero(E, E));
    for (int p = 0; p < P.size(); ++p) {
      if (holds_.area[p].empty()) continue;
      const Eigen::MatrixXd B = kit_.expression_basis(holds_.area[p]);
      for (Eigen::Index r = 0; r < B.rows(); ++r) {
        // hold_free_shape: the skin it moves far is left free (a lower-lip drag opens the jaw).
        if (hold_free_ >= 0 && opt_.hold_free_mm > 0 && 10.0 * B.block(3 * (r / 3), hold_free_, 3, 1).norm() > opt_.hold_free_mm)
          continue;
        if (!opt_.hold_depth_only || r % 3 == 2) holds_.G[p].noalias() += B.row(r).transpose() * B.row(r);
      }
      holds_.G[p] /= static_cast<double>(holds_.area[p].size());
    }
  });
  return holds_;
}

const std::vector<int>& RefineSolver::hold_area(int point) const { return holds().area.at(point); }

void RefineSolver::check_hold(const FaceHold& h) const {
  if (h.points.empty()) return;
  if (h.weights.size() != 1 && h.weights.size() != h.points.size())
    throw InvalidInput("refine: hold: " + std::to_string(h.weights.size()) + " weight vectors for " +
                       std::to_string(h.points.size()) + " points (one, or one per point)");
  for (int i : h.points)
    if (i < 0 || 2 * i >= Bp_.rows()) throw InvalidInput("refine: held point " + std::to_string(i) + " out of range");
  if (!h.scale.empty() && h.scale.size() != h.points.size())
    throw InvalidInput("refine: hold: " + std::to_string(h.scale.size()) + " scales for " + std::to_string(h.points.size()) +
                       " points (none, or one per point)");
  for (double c : h.scale)
    if (!(c >= 0) || !std::isfinite(c)) throw InvalidInput("refine: hold: a point's scale must be finite and >= 0, not " + std::to_string(c));
  for (const Eigen::VectorXd& w : h.weights)
    if (w.size() != Bp_.cols() || !w.allFinite())
      throw InvalidInput("refine: hold: weights must be " + std::to_string(Bp_.cols()) + " finite values");
}

Match RefineSolver::solve(const Eigen::RowVectorXd& q, const std::vector<int>& placed,
                          const std::vector<int>& stale, const std::vector<int>& predicted, const FaceHold& hold) const {
  check_query(q, placed, stale, predicted);  // before local(), which indexes by the points
  check_hold(hold);
  Match m = match_portrait(db_, q, opt_.K);
  if (opt_.rest_in_prior)  // the whole-face search is in PCA coefficients: the rest's distance there too
    m.expression = blend_with_rest(db_.frames.weights, {m.frames, m.distances}, (db_.pca.project(q) - c0_).norm());
  if (opt_.local_prior && !placed.empty()) {
    m.expression = local(q, m.expression.transpose(), placed, predicted, stale).transpose();
  }
  double scale = 1.0;
  if (opt_.follow_past_data && m.far && m.distance_to_data > 0)
    scale = std::pow(db_.far_distance / m.distance_to_data, 2);
  const std::vector<int> none;
  const Eigen::VectorXd w =
      refine_weights(q, m.expression.transpose(), placed, scale, placed.empty() ? none : stale, placed.empty() ? none : predicted, hold);
  m.expression = w.transpose();
  m.markers = m0_ + (Bm_ * w).transpose();
  return m;
}

Match match_local_ridge(const Database& db, const Eigen::RowVectorXd& q, int K, double alpha) {
  Match m = match_portrait(db, q, K);
  const Eigen::RowVectorXd c = db.pca.project(q);
  const Eigen::Index k = c.size(), n = static_cast<Eigen::Index>(m.frames.size());
  if (n < 2) return m;
  // Centre on the neighbourhood so the ridge does not shrink the constant term.
  Eigen::MatrixXd X(n, k), Y(n, db.frames.markers.cols());
  for (Eigen::Index i = 0; i < n; ++i) {
    X.row(i) = db.coeffs.row(m.frames[i]);
    Y.row(i) = db.frames.markers.row(m.frames[i]);
  }
  const Eigen::RowVectorXd xm = X.colwise().mean(), ym = Y.colwise().mean();
  X.rowwise() -= xm;
  Y.rowwise() -= ym;
  Eigen::MatrixXd A = X.transpose() * X;
  A.diagonal().array() += alpha * std::max(1e-12, A.trace() / k);
  Eigen::LDLT<Eigen::MatrixXd> ldlt(A);
  if (ldlt.info() != Eigen::Success) throw SolverError("local ridge: normal equations failed");
  const Eigen::MatrixXd beta = ldlt.solve(X.transpose() * Y);
  m.markers = ym + (c - xm) * beta;
  return m;
}

}  // namespace mien
