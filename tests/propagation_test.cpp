// Tests of motion propagation: the hierarchy, Algorithm 1's visit order, the constrained
// projection, serialisation, and on the real default data: propagation beats no propagation.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <random>
#include <set>

#include "default_data.h"
#include "mien/core/errors.h"
#include "mien/database/database.h"
#include "mien/io/binary.h"
#include "mien/io/layout.h"
#include "mien/propagation/propagation.h"

namespace mien {
namespace {

Layout shipped_portrait_layout() { return read_layout(default_layout_dir() + "/portrait.csv"); }

// The paper's Algorithm 1: the whole face, no one-sided hold.
PropagationModel paper_mode(PropagationModel m) {
  m.options.scope = PropagationScope::Face;
  m.options.one_sided = false;
  return m;
}

// Portraits of exactly `rank` latent modes around a base: every node's PCA holds them exactly.
Eigen::MatrixXd low_rank_portraits(int n, int dims, int rank, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd modes(rank, dims), Z(n, rank);
  Eigen::RowVectorXd base(dims);
  for (int j = 0; j < dims; ++j) base(j) = 3.0 * g(rng);
  for (int i = 0; i < rank; ++i)
    for (int j = 0; j < dims; ++j) modes(i, j) = 0.2 * g(rng);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < rank; ++j) Z(i, j) = g(rng);
  return (Z * modes).rowwise() + base;
}

// Noisy portraits: low-rank plus small isotropic noise (nodes keep most, not all, variance).
Eigen::MatrixXd noisy_portraits(int n, int dims, unsigned seed) {
  Eigen::MatrixXd X = low_rank_portraits(n, dims, 6, seed);
  std::mt19937 rng(seed + 100);
  std::normal_distribution<double> g(0.0, 0.01);
  for (Eigen::Index i = 0; i < X.size(); ++i) X.data()[i] += g(rng);
  return X;
}

// The points `out` moved from `from` (any change: propagation copies the points it leaves).
std::set<int> moved_points(const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& out) {
  std::set<int> r;
  for (Eigen::Index p = 0; p < from.size() / 2; ++p)
    if ((out.segment<2>(2 * p) - from.segment<2>(2 * p)).norm() > 1e-12) r.insert(static_cast<int>(p));
  return r;
}

// The conditional mean of the `unknown` points given the `known` ones (where x has them) over the K
// frames of X nearest on the known points, and weighed by `hold` on the `held` points where x has them
// (PropagationOptions::local_link_hold): brute force (full sort, primal form), one point each (x, y) in
// the order given.
std::vector<Eigen::Vector2d> nearest_frames_conditional_mean(const Eigen::MatrixXd& X, int K, double noise,
                                                             const Eigen::RowVectorXd& x, const std::vector<int>& known,
                                                             const std::vector<int>& unknown,
                                                             const std::vector<int>& held = {}, double hold = 0) {
  std::vector<std::pair<double, int>> d;
  for (int i = 0; i < X.rows(); ++i) {
    double s2 = 0, h2 = 0;
    for (int p : known) s2 += (X.row(i).segment<2>(2 * p) - x.segment<2>(2 * p)).squaredNorm();
    for (int p : held) h2 += (X.row(i).segment<2>(2 * p) - x.segment<2>(2 * p)).squaredNorm();
    d.push_back({s2 + hold * h2, i});
  }
  std::sort(d.begin(), d.end());
  const int dk = 2 * static_cast<int>(known.size()), du = 2 * static_cast<int>(unknown.size());
  Eigen::MatrixXd A(K, dk), U(K, du);
  for (int r = 0; r < K; ++r) {
    for (size_t j = 0; j < known.size(); ++j) A.row(r).segment<2>(2 * j) = X.row(d[r].second).segment<2>(2 * known[j]);
    for (size_t j = 0; j < unknown.size(); ++j) U.row(r).segment<2>(2 * j) = X.row(d[r].second).segment<2>(2 * unknown[j]);
  }
  const Eigen::RowVectorXd ma = A.colwise().mean(), mu = U.colwise().mean();
  const Eigen::MatrixXd Ac = A.rowwise() - ma, Uc = U.rowwise() - mu;
  Eigen::MatrixXd Skk = Ac.transpose() * Ac / (K - 1);
  Skk.diagonal().array() += noise * noise;
  const Eigen::MatrixXd Suk = Uc.transpose() * Ac / (K - 1);
  Eigen::VectorXd z(dk);
  for (size_t j = 0; j < known.size(); ++j) z.segment<2>(2 * j) = (x.segment<2>(2 * known[j]) - ma.segment<2>(2 * j)).transpose();
  const Eigen::VectorXd want = mu.transpose() + Suk * Skk.ldlt().solve(z);
  std::vector<Eigen::Vector2d> out;
  for (size_t j = 0; j < unknown.size(); ++j) out.push_back(want.segment<2>(2 * j));
  return out;
}

TEST(PropagationTest, HierarchyHasSevenLeavesTwoMiddlesAndRoot) {
  const Layout L = shipped_portrait_layout();
  const PropagationModel m = PropagationModel::fit(noisy_portraits(300, 2 * L.size(), 1), L);
  ASSERT_EQ(m.nodes.size(), 10u);
  int leaves = 0;
  std::vector<int> covered(L.size(), 0);
  for (const auto& n : m.nodes) {
    if (n.children.empty()) {
      ++leaves;
      EXPECT_EQ(n.pca.dims(), kLeafComponents) << n.name;
      for (int p : n.points) covered[p]++;
      EXPECT_EQ(n.points, L.in_region(n.name));
    }
  }
  EXPECT_EQ(leaves, 7);
  for (int c : covered) EXPECT_EQ(c, 1);  // the leaves partition the portrait
  EXPECT_EQ(m.nodes[m.root()].name, "face");
  EXPECT_EQ(m.nodes[m.root()].pca.dims(), 20);
  EXPECT_EQ(static_cast<int>(m.nodes[m.root()].points.size()), L.size());
  EXPECT_EQ(m.nodes[m.find("upper_face")].pca.dims(), 10);
  EXPECT_EQ(m.nodes[m.find("lower_face")].pca.dims(), 10);
  // A middle node holds exactly the union of its children's points.
  for (const auto& n : m.nodes) {
    if (n.children.empty() || n.parent < 0) continue;
    std::vector<int> u;
    for (int c : n.children) u.insert(u.end(), m.nodes[c].points.begin(), m.nodes[c].points.end());
    std::sort(u.begin(), u.end());
    EXPECT_EQ(u, n.points) << n.name;
  }
}

TEST(PropagationTest, VisitOrderGoesUpBeforeDownAndVisitsEachNodeOnce) {
  const Layout L = shipped_portrait_layout();
  const PropagationModel m = paper_mode(PropagationModel::fit(noisy_portraits(300, 2 * L.size(), 2), L));
  const int eye = m.find("left_eye"), upper = m.find("upper_face"), lower = m.find("lower_face");
  const std::vector<int> order = m.visit_order({L.in_region("left_eye")[2]});
  ASSERT_EQ(order.size(), m.nodes.size());
  EXPECT_EQ(order[0], eye);
  EXPECT_EQ(order[1], upper);
  EXPECT_EQ(order[2], m.root());
  EXPECT_EQ(order[3], lower);
  EXPECT_EQ(std::set<int>(order.begin(), order.end()).size(), order.size());
  // Every node after the ascent comes after its parent (descent).
  for (size_t i = 3; i < order.size(); ++i) {
    const auto pos = std::find(order.begin(), order.end(), m.nodes[order[i]].parent) - order.begin();
    EXPECT_LT(pos, static_cast<long>(i));
  }
  // Moving points in two leaves starts at each; still each node once.
  const std::vector<int> two = m.visit_order({L.in_region("left_eye")[0], L.in_region("lower_lip")[0]});
  EXPECT_EQ(two.size(), m.nodes.size());
  EXPECT_EQ(two[0], eye);
  EXPECT_EQ(std::set<int>(two.begin(), two.end()).size(), two.size());
  EXPECT_TRUE(m.visit_order({}).empty());
}

TEST(PropagationTest, MovedPointsStayPut) {
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = noisy_portraits(400, 2 * L.size(), 3);
  const PropagationModel m = PropagationModel::fit(X, L);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> pick(0, L.size() - 1);
  for (int trial = 0; trial < 20; ++trial) {
    std::vector<int> moved;
    for (int j = 0; j < 1 + trial % 5; ++j) moved.push_back(pick(rng));
    const Eigen::RowVectorXd from = X.row(trial), to = X.row(trial + 100) + Eigen::RowVectorXd::Constant(X.cols(), 0.3);
    const Eigen::RowVectorXd out = m.propagate(from, to, moved);
    for (int p : moved) {
      EXPECT_EQ(out(2 * p), to(2 * p));
      EXPECT_EQ(out(2 * p + 1), to(2 * p + 1));
    }
    // And the others moved: propagation did something.
    EXPECT_GT((out - move_points(from, to, moved)).norm(), 1e-6);
  }
}

TEST(PropagationTest, PortraitInThePcaSpaceIsUnchanged) {
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = low_rank_portraits(200, 2 * L.size(), 3, 4);
  const PropagationModel m = paper_mode(PropagationModel::fit(X, L));
  for (int r = 0; r < 5; ++r) {
    // "Moving" points to where they already are violates no constraint: nothing changes.
    const Eigen::RowVectorXd x = X.row(150 + r);
    const std::vector<int> moved = {L.in_region("right_brow")[1], L.in_region("upper_lip")[3]};
    const Eigen::RowVectorXd out = m.propagate(x, x, moved);
    // Within 1 µm (the solve's tiny ridge against the free points' tie-breaking weight).
    EXPECT_LT((out - x).cwiseAbs().maxCoeff(), 1e-4) << "row " << r;
    // A real move does change the other points (the test is not vacuous).
    EXPECT_GT((m.propagate(x, X.row(10), moved) - x).cwiseAbs().maxCoeff(), 1e-3);
  }
}

TEST(PropagationTest, RelativeModeLeavesAnyPortraitUnchangedWhenNothingMoves) {
  // Relative δV is the displacement from the start: zero displacement, zero change, even for a
  // portrait far outside the PCA space (the absolute mode would pull it into the space).
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = noisy_portraits(300, 2 * L.size(), 10);
  PropagationModel m = PropagationModel::fit(X, L);
  m.options.relative = true;
  const Eigen::RowVectorXd odd = X.row(0) + 0.5 * test::gaussian(1, X.cols(), 3);
  const std::vector<int> moved = {27, 50};
  EXPECT_LT((m.propagate(odd, odd, moved) - odd).cwiseAbs().maxCoeff(), 1e-9);
  m.options.relative = false;
  EXPECT_GT((m.propagate(odd, odd, moved) - odd).cwiseAbs().maxCoeff(), 0.05);
}

TEST(PropagationTest, HardConstraintsRecoverALowRankTargetFromOneRegion) {
  // Rank-3 data: one eye's 20 coordinates determine the 3 latent coefficients, so with hard
  // constraints propagation must rebuild the whole target portrait from that eye alone.
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = low_rank_portraits(300, 2 * L.size(), 3, 6);
  PropagationModel m = paper_mode(PropagationModel::fit(X, L));
  m.options.free_weight = 1e-9;
  const Eigen::RowVectorXd from = X.row(0), to = X.row(1);
  const Eigen::RowVectorXd out = m.propagate(from, to, L.in_region("left_eye"));
  EXPECT_LT((out - to).cwiseAbs().maxCoeff(), 1e-4);
  EXPECT_GT((from - to).cwiseAbs().maxCoeff(), 0.1);
}

TEST(PropagationTest, ScopeLimitsTheNodesVisitedAndThePointsThatMove) {
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = noisy_portraits(400, 2 * L.size(), 12);
  PropagationModel m = paper_mode(PropagationModel::fit(X, L));
  const std::vector<int> moved = {L.in_region("left_brow")[0], L.in_region("left_brow")[3]};
  const Eigen::RowVectorXd from = X.row(0), to = X.row(200) + Eigen::RowVectorXd::Constant(X.cols(), 0.2);
  auto changed = [&](const Eigen::RowVectorXd& out) {
    std::set<std::string> r;
    for (int p = 0; p < L.size(); ++p)
      if ((out.segment<2>(2 * p) - from.segment<2>(2 * p)).norm() > 1e-9) r.insert(L.points[p].region);
    return r;
  };
  m.options.scope = PropagationScope::Region;
  EXPECT_EQ(m.visit_order(moved), std::vector<int>{m.find("left_brow")});
  EXPECT_EQ(changed(m.propagate(from, to, moved)), std::set<std::string>{"left_brow"});
  m.options.scope = PropagationScope::Half;
  const std::vector<int> half = m.visit_order(moved);
  EXPECT_EQ(half.size(), 5u);  // the leaf, upper_face, its other three leaves; not the root
  EXPECT_EQ(std::count(half.begin(), half.end(), m.root()), 0);
  EXPECT_EQ(changed(m.propagate(from, to, moved)),
            (std::set<std::string>{"left_brow", "right_brow", "left_eye", "right_eye"}));
  m.options.scope = PropagationScope::Face;
  EXPECT_EQ(m.visit_order(moved).size(), m.nodes.size());
  EXPECT_EQ(changed(m.propagate(from, to, moved)).size(), 7u);
  EXPECT_EQ(parse_scope("half"), PropagationScope::Half);
  EXPECT_EQ(scope_name(PropagationScope::Region), "region");
  EXPECT_THROW(parse_scope("everything"), InvalidInput);
}

// The local prediction moves the points propagate() would move, in every scope (a brow drag in
// the Region scope moves the brow only), and its answer is the conditional mean over the K
// nearest frames, computed here directly (full sort, primal form).
// Synthetic portraits on the shipped layout and a model fitted on them with the default options (the
// Region scope) but the one-sided hold: synthetic portraits have no midline.
struct RegionModel {
  Layout L;
  Eigen::MatrixXd X;
  PropagationModel m;
};
RegionModel region_model(unsigned seed) {
  RegionModel r{shipped_portrait_layout(), {}, {}};
  r.X = noisy_portraits(400, 2 * r.L.size(), seed);
  r.m = PropagationModel::fit(r.X, r.L);
  r.m.options.one_sided = false;
  EXPECT_EQ(r.m.options.scope, PropagationScope::Region) << "the default";
  return r;
}

TEST(PropagationTest, TheLocalPredictionMovesWhatTheScopeMovesAndIsTheNearestFramesConditionalMean) {
  auto [L, X, m] = region_model(21);
  const std::vector<int> brow = L.in_region("left_brow");
  const std::vector<int> moved = {brow[0], brow[3]}, pinned = {brow[5], L.in_region("nose")[0]};
  const Eigen::RowVectorXd from = X.row(0), to = X.row(200);
  auto changed = [&](const Eigen::RowVectorXd& out) { return moved_points(from, out); };
  const int K = 25;
  const double noise = 0.02;
  for (PropagationScope sc : {PropagationScope::Region, PropagationScope::Half, PropagationScope::Face}) {
    m.options.scope = sc;
    const Eigen::RowVectorXd local = m.propagate_local(X, K, noise, from, to, moved, pinned);
    EXPECT_EQ(changed(local), changed(m.propagate(from, to, moved, pinned))) << scope_name(sc);
    for (int p : moved) EXPECT_EQ(local.segment<2>(2 * p), to.segment<2>(2 * p));
    for (int p : pinned) EXPECT_EQ(local.segment<2>(2 * p), from.segment<2>(2 * p));
    // Brute force: which points move and which are known (the fixed ones the scope holds).
    std::set<int> scope_points;
    for (int n : m.visit_order(moved))
      if (sc != PropagationScope::Region || m.nodes[n].children.empty())
        scope_points.insert(m.nodes[n].points.begin(), m.nodes[n].points.end());
    std::vector<int> known, unknown;
    for (int p : scope_points) {
      const bool fixed = std::count(moved.begin(), moved.end(), p) || std::count(pinned.begin(), pinned.end(), p);
      (fixed ? known : unknown).push_back(p);
    }
    Eigen::RowVectorXd x = from;
    for (int p : moved) x.segment<2>(2 * p) = to.segment<2>(2 * p);
    const std::vector<Eigen::Vector2d> want = nearest_frames_conditional_mean(X, K, noise, x, known, unknown);
    for (size_t j = 0; j < unknown.size(); ++j)
      EXPECT_LT((local.segment<2>(2 * unknown[j]).transpose() - want[j]).norm(), 1e-9) << scope_name(sc);
  }
  EXPECT_THROW(m.propagate_local(X, 1, noise, from, to, moved), InvalidInput);
  EXPECT_THROW(m.propagate_local(X.leftCols(10), K, noise, from, to, moved), InvalidInput);
  EXPECT_THROW(m.propagate_local(X, K, noise, from, to, {L.size()}), InvalidInput);
}

// A one-sided move's other side, which one_sided holds where it is, weighs in the local prediction's search
// and regression by PropagationOptions::local_other_side (its coordinates scaled by the weight's root; 0: left
// out): the brute force on frames so scaled, for 1 (bit for bit the default), 0.1 and 0; the points that move
// are the same for every weight (the other side stays held), and a weight below 0 is refused.
TEST(PropagationTest, AOneSidedMovesOtherSideWeighsInTheLocalSearchAsTold) {
  auto [L, X, m] = region_model(31);
  m.options.one_sided = true;
  m.options.scope = PropagationScope::Half;
  const Eigen::RowVectorXd from = X.row(0), to = X.row(200);
  constexpr double kMid = 0.1;  // the one-sided rule's midline: within 1 mm of x = 0
  int q = -1;
  for (int p : L.in_region("left_brow"))
    if (std::abs(from(2 * p)) > 2 * kMid) q = p;
  ASSERT_GE(q, 0);
  const int side = from(2 * q) > 0 ? 1 : -1;
  const std::vector<int> moved = {q};
  const int K = 25;
  const double noise = 0.02;
  std::set<int> scope_points;
  for (int n : m.visit_order(moved))
    scope_points.insert(m.nodes[n].points.begin(), m.nodes[n].points.end());
  const Eigen::RowVectorXd base = m.propagate_local(X, K, noise, from, to, moved);
  std::set<int> changed_at_1;
  int other_known = 0;
  for (double w : {1.0, 0.1, 0.0}) {
    m.options.local_other_side = w;
    const Eigen::RowVectorXd local = m.propagate_local(X, K, noise, from, to, moved);
    if (w == 1) {
      EXPECT_EQ(PropagationOptions{}.local_other_side, 1.0) << "weight 1 is the default";
      changed_at_1 = moved_points(from, local);
    } else {
      EXPECT_EQ(moved_points(from, local), changed_at_1) << "the other side stays held, weight " << w;
    }
    std::vector<int> known, unknown;
    Eigen::MatrixXd Xs = X;
    Eigen::RowVectorXd x = from;
    x.segment<2>(2 * q) = to.segment<2>(2 * q);
    for (int p : scope_points) {
      const bool held = p == q || side * from(2 * p) < kMid;
      const bool other = side * from(2 * p) <= -kMid;
      if (!held) {
        unknown.push_back(p);
        continue;
      }
      if (other) {
        other_known += w == 1;
        if (w == 0) continue;
        Xs.middleCols(2 * p, 2) *= std::sqrt(w);
        x.segment<2>(2 * p) *= std::sqrt(w);
      }
      known.push_back(p);
    }
    const std::vector<Eigen::Vector2d> want = nearest_frames_conditional_mean(Xs, K, noise, x, known, unknown);
    for (size_t j = 0; j < unknown.size(); ++j)
      EXPECT_LT((local.segment<2>(2 * unknown[j]).transpose() - want[j]).norm(), 1e-9)
          << "weight " << w << ", point " << unknown[j];
    if (w == 0) EXPECT_GT((local - base).norm(), 1e-6) << "leaving the other side out changes the prediction";
  }
  EXPECT_GT(other_known, 0) << "the move holds some of the other side";
  m.options.local_other_side = -0.5;
  EXPECT_THROW(m.propagate_local(X, K, noise, from, to, moved), InvalidInput);
}

// In the Region scope the local prediction also moves the upper lip with a lower-lip move (the jaw
// pulls the upper lip and the corners along; PropagationOptions::local_link_from {"lower_lip"}), conditioned on
// both lips' fixed points, and not the other way for a corner: a corner, an upper-lip point, moves the upper lip
// only, as propagate() does. With local_link_from empty the lower lip moves alone. (The upper lip's middle:
// TheUpperLipsMiddleMovesTheLowerLipItsCornersDoNot.)
TEST(PropagationTest, TheLocalPredictionMovesTheUpperLipWithTheLowerNotTheOtherWayForACorner) {
  auto [L, X, m] = region_model(23);
  m.options.local_link_from = {"lower_lip"};
  const std::vector<int> upper = L.in_region("upper_lip"), lower = L.in_region("lower_lip");
  const Eigen::RowVectorXd from = X.row(0), to = X.row(300);
  auto changed = [&](const Eigen::RowVectorXd& out) { return moved_points(from, out); };
  const int K = 25;
  const double noise = 0.02;
  const std::vector<int> moved = {lower[2]}, pinned = {upper[4], lower[6]};
  const Eigen::RowVectorXd local = m.propagate_local(X, K, noise, from, to, moved, pinned);
  std::vector<int> known, unknown;
  for (const auto* region : {&upper, &lower})
    for (int p : *region)
      (std::count(moved.begin(), moved.end(), p) || std::count(pinned.begin(), pinned.end(), p) ? known : unknown).push_back(p);
  std::sort(known.begin(), known.end());
  std::sort(unknown.begin(), unknown.end());
  std::set<int> both(unknown.begin(), unknown.end());
  both.insert(lower[2]);
  EXPECT_EQ(changed(local), both) << "both lips but the pinned points";
  Eigen::RowVectorXd x = from;
  x.segment<2>(2 * lower[2]) = to.segment<2>(2 * lower[2]);
  // The linked lip's free points weigh in the search where they are (PropagationOptions::local_link_hold).
  std::vector<int> linked_free;
  for (int p : unknown)
    if (std::count(upper.begin(), upper.end(), p)) linked_free.push_back(p);
  const std::vector<Eigen::Vector2d> want =
      nearest_frames_conditional_mean(X, K, noise, x, known, unknown, linked_free, m.options.local_link_hold);
  for (size_t j = 0; j < unknown.size(); ++j)
    EXPECT_LT((local.segment<2>(2 * unknown[j]).transpose() - want[j]).norm(), 1e-9) << "point " << unknown[j];
  for (int p : pinned) EXPECT_EQ(local.segment<2>(2 * p), from.segment<2>(2 * p));
  // An upper-lip point (the corner) moves the upper lip only, as the hierarchy's Region scope does.
  const std::vector<int> corner = {upper[0]};
  EXPECT_EQ(changed(m.propagate_local(X, K, noise, from, to, corner)), changed(m.propagate(from, to, corner)));
  for (int p : changed(m.propagate_local(X, K, noise, from, to, corner)))
    EXPECT_TRUE(std::count(upper.begin(), upper.end(), p)) << "point " << p;
  // Without the link the lower lip moves alone (the hierarchy's then moves the upper lip too, by
  // relative_leaves: ALowerLipMoveIsADisplacementFromTheStartAndMovesTheUpperLip).
  m.options.local_link_from.clear();
  const std::set<int> alone = changed(m.propagate_local(X, K, noise, from, to, moved, pinned));
  EXPECT_EQ(alone.size(), lower.size() - 1) << "the lower lip but its pinned point";
  for (int p : alone) EXPECT_TRUE(std::count(lower.begin(), lower.end(), p)) << "point " << p;
}

// A lower-lip drag is a near tie for many frames; of those alike on the dragged point, the local prediction
// takes the ones that move the linked lip least (PropagationOptions::local_link_hold): frames in pairs
// alike but for the upper lip, one at the start's, one 1 cm up, the B frame first (ties go by index),
// the dragged point 0.1 mm farther in each pair (a wide ridge: the prediction is about the frames' mean).
// With the hold the predicted upper lip is nearer the start than without, and the answer is the brute
// force's on the weighed distance; with it 0 the search is on the fixed points only. A move in one leaf
// (a brow) links nothing and is the same with or without the hold.
TEST(PropagationTest, TheLocalPredictionsLinkedLipFollowsTheFramesThatMoveItLeast) {
  auto [L, X0, m] = region_model(37);
  m.options.local_link_hold = 0.002;  // the value measured
  const std::vector<int> upper = L.in_region("upper_lip"), lower = L.in_region("lower_lip");
  const Eigen::RowVectorXd from = X0.row(0);
  const int pairs = 40, K = 25;
  const double noise = 10;
  const std::vector<int> moved = {lower[2]};
  const Eigen::RowVectorXd to = X0.row(300);
  Eigen::MatrixXd X(2 * pairs, X0.cols());
  for (int i = 0; i < pairs; ++i) {
    X.row(2 * i) = X.row(2 * i + 1) = X0.row(1 + i);
    for (int r : {2 * i, 2 * i + 1}) {
      X(r, 2 * lower[2]) = to(2 * lower[2]) + 0.01 * i;
      X(r, 2 * lower[2] + 1) = to(2 * lower[2] + 1);
    }
    for (int p : upper) {
      X.row(2 * i + 1).segment<2>(2 * p) = from.segment<2>(2 * p);  // A: the upper lip where the start has it
      X(2 * i, 2 * p + 1) = from(2 * p + 1) + 1.0;                  // B: 1 cm up, first
      X(2 * i, 2 * p) = from(2 * p);
    }
  }
  std::vector<int> known = moved, unknown;
  for (const auto* region : {&upper, &lower})
    for (int p : *region)
      if (p != lower[2]) unknown.push_back(p);
  std::sort(unknown.begin(), unknown.end());
  Eigen::RowVectorXd x = from;
  x.segment<2>(2 * lower[2]) = to.segment<2>(2 * lower[2]);
  auto upper_off = [&](const Eigen::RowVectorXd& out) {  // mean distance of the predicted upper lip from the start, cm
    double s = 0;
    for (int p : upper) s += (out.segment<2>(2 * p) - from.segment<2>(2 * p)).norm();
    return s / upper.size();
  };
  const Eigen::RowVectorXd held = m.propagate_local(X, K, noise, from, to, moved);
  const std::vector<Eigen::Vector2d> want =
      nearest_frames_conditional_mean(X, K, noise, x, known, unknown, upper, m.options.local_link_hold);
  for (size_t j = 0; j < unknown.size(); ++j)
    EXPECT_LT((held.segment<2>(2 * unknown[j]).transpose() - want[j]).norm(), 1e-9) << "point " << unknown[j];
  PropagationModel plain = m;
  plain.options.local_link_hold = 0;
  const Eigen::RowVectorXd free_search = plain.propagate_local(X, K, noise, from, to, moved);
  const std::vector<Eigen::Vector2d> want0 = nearest_frames_conditional_mean(X, K, noise, x, known, unknown);
  for (size_t j = 0; j < unknown.size(); ++j)
    EXPECT_LT((free_search.segment<2>(2 * unknown[j]).transpose() - want0[j]).norm(), 1e-9) << "point " << unknown[j];
  EXPECT_LT(upper_off(held) + 0.2, upper_off(free_search)) << "cm: the hold did not prefer the frames whose upper lip stayed";
  // A brow: no link, no hold.
  const std::vector<int> brow = {L.in_region("left_brow")[1]};
  EXPECT_EQ(m.propagate_local(X, K, noise, from, to, brow), plain.propagate_local(X, K, noise, from, to, brow));
}

// The upper lip's junctions are its four corners, where the lip outlines run on into the lower lip
// (the layout's curves), the lower lip's the four points beside them; no other leaf has one. A drag of the upper lip's middle predicts the lower lip
// too (PropagationOptions::local_link_from_middle), the nearest frames' conditional mean on both lips'
// fixed points; a drag of the corners alone, or of both corners, still moves the upper lip only, and
// without the option the middle moves the upper lip only, as propagate() does.
TEST(PropagationTest, TheUpperLipsMiddleMovesTheLowerLipItsCornersDoNot) {
  auto [L, X, m] = region_model(29);
  ASSERT_EQ(m.options.local_link_from_middle, std::vector<std::string>{"upper_lip"}) << "the default";
  auto point = [&](const std::string& name) {
    const auto j = L.index_of(name);
    if (!j) ADD_FAILURE() << name;
    return j.value_or(-1);
  };
  std::vector<int> corners = {point("lip_outer_corner_left"), point("lip_outer_corner_right"),
                              point("lip_inner_corner_left"), point("lip_inner_corner_right")};
  std::sort(corners.begin(), corners.end());
  std::vector<int> beside = {point("lip_outer_lower_1"), point("lip_outer_lower_5"), point("lip_inner_lower_1"),
                             point("lip_inner_lower_5")};
  std::sort(beside.begin(), beside.end());
  for (const auto& n : m.nodes)
    EXPECT_EQ(n.junctions, n.name == "upper_lip" ? corners : n.name == "lower_lip" ? beside : std::vector<int>{}) << n.name;
  const std::vector<int> upper = L.in_region("upper_lip"), lower = L.in_region("lower_lip");
  const Eigen::RowVectorXd from = X.row(0), to = X.row(300);
  auto changed = [&](const Eigen::RowVectorXd& out) { return moved_points(from, out); };
  const int K = 25;
  const double noise = 0.02;
  const int middle = point("lip_outer_upper_4");
  const std::vector<int> moved = {middle}, pinned = {lower[3]};
  const Eigen::RowVectorXd local = m.propagate_local(X, K, noise, from, to, moved, pinned);
  std::vector<int> known, unknown;
  for (const auto* region : {&upper, &lower})
    for (int p : *region) (p == middle || p == lower[3] ? known : unknown).push_back(p);
  std::sort(known.begin(), known.end());
  std::set<int> both(unknown.begin(), unknown.end());
  both.insert(middle);
  EXPECT_EQ(changed(local), both) << "both lips but the pinned point";
  Eigen::RowVectorXd x = from;
  x.segment<2>(2 * middle) = to.segment<2>(2 * middle);
  // (PropagationOptions::local_link_hold is the lower lip's link only: the search is on the fixed points.)
  const std::vector<Eigen::Vector2d> want = nearest_frames_conditional_mean(X, K, noise, x, known, unknown);
  for (size_t j = 0; j < unknown.size(); ++j)
    EXPECT_LT((local.segment<2>(2 * unknown[j]).transpose() - want[j]).norm(), 1e-9) << "point " << unknown[j];
  // The corners, one or all four (a corner is one handle; with Symmetric both), move the upper lip only.
  for (const std::vector<int>& c : {std::vector<int>{corners[0]}, corners}) {
    const std::set<int> got = changed(m.propagate_local(X, K, noise, from, to, c));
    EXPECT_EQ(got, changed(m.propagate(from, to, c)));
    for (int p : got) EXPECT_TRUE(std::count(upper.begin(), upper.end(), p)) << "point " << p;
  }
  // Without the option the middle moves the upper lip only.
  m.options.local_link_from_middle.clear();
  EXPECT_EQ(changed(m.propagate_local(X, K, noise, from, to, moved, pinned)), changed(m.propagate(from, to, moved, pinned)));
}

// A lower-lip move (PropagationOptions::relative_leaves {"lower_lip"}, the default) predicts the rest of the
// lower lip as a displacement from the start, and the upper lip too, in their common parent (lower_face)
// with the nose and the fixed points held: the conditional mean of the displacement under that node's PCA
// prior, checked against the normal equations written out on the known rows. The local prediction does not
// use it, nor does a move with a point of either lip pinned. Without the option the hierarchy moves the lower
// lip alone, from the data's mean. (A lower-lip point dragged down
// 19.2 mm smiled 0.42 beside the jaw: probe lip_point_down, docs/ACCURACY.md.)
TEST(PropagationTest, ALowerLipMoveIsADisplacementFromTheStartAndMovesTheUpperLip) {
  auto [L, X, m] = region_model(31);
  ASSERT_EQ(m.options.relative_leaves, std::vector<std::string>{"lower_lip"}) << "the default";
  m.options.free_weight = 0;  // the dragged and held points only, exactly (the prior keeps the fit unique)
  m.options.bounded = false;  // the brute force below is unbounded
  const std::vector<int> upper = L.in_region("upper_lip"), lower = L.in_region("lower_lip");
  // A start off the data's PCA space: an absolute fit would move the lower lip even for a zero drag.
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0.0, 0.05);
  Eigen::RowVectorXd from = X.row(0);
  for (Eigen::Index j = 0; j < from.size(); ++j) from(j) += g(rng);
  const Eigen::RowVectorXd to = X.row(300);
  const std::vector<int> moved = {lower[2]}, pinned = {L.in_region("nose")[0]};
  auto changed = [&](const Eigen::RowVectorXd& out) { return moved_points(from, out); };
  // The conditional mean of node n's displacement from `from` given the rows of `known` points (x there),
  // as the normal equations of the PCA prior: (B_kᵀB_k + λ diag(1/σ²)) c = B_kᵀ d_k; the others take B c.
  auto conditional = [&](const std::string& node, const Eigen::RowVectorXd& x, const std::set<int>& known) {
    const PropagationNode& n = m.nodes[m.find(node)];
    const PcaModel& pca = n.pca;
    const int k = pca.dims(), D = 2 * static_cast<int>(n.points.size());
    std::vector<int> rows;
    for (int j = 0; j < D; ++j)
      if (known.count(n.points[j / 2])) rows.push_back(j);
    Eigen::MatrixXd Bk(rows.size(), k);
    Eigen::VectorXd dk(rows.size());
    for (size_t r = 0; r < rows.size(); ++r) {
      Bk.row(r) = pca.basis.row(rows[r]);
      const int col = 2 * n.points[rows[r] / 2] + rows[r] % 2;
      dk(r) = x(col) - from(col);
    }
    const double lambda = m.options.prior * (pca.spectrum.sum() - pca.variance.sum()) / D;
    Eigen::MatrixXd A = Bk.transpose() * Bk;
    for (int i = 0; i < k; ++i) A(i, i) += lambda / pca.variance(i);
    const Eigen::VectorXd c = A.ldlt().solve(Bk.transpose() * dk);
    Eigen::RowVectorXd out = x;
    const Eigen::VectorXd r = pca.basis * c;
    for (int j = 0; j < D; ++j)
      if (!known.count(n.points[j / 2])) out(2 * n.points[j / 2] + j % 2) = from(2 * n.points[j / 2] + j % 2) + r(j);
    return out;
  };
  const Eigen::RowVectorXd got = m.propagate(from, to, moved, pinned);
  // The lower lip given its dragged point, then the upper lip given the whole lower lip and the nose.
  Eigen::RowVectorXd want = from;
  want.segment<2>(2 * lower[2]) = to.segment<2>(2 * lower[2]);
  want = conditional("lower_lip", want, {lower[2]});
  std::set<int> held(lower.begin(), lower.end());
  for (int p : L.in_region("nose")) held.insert(p);
  want = conditional("lower_face", want, held);
  EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-6);  // cm; project_node's 1e-12 ridge leaves ~3e-8
  std::set<int> both(upper.begin(), upper.end());
  both.insert(lower.begin(), lower.end());
  EXPECT_EQ(changed(got), both) << "both lips";
  // From the start: no drag, no change (an absolute fit moves the lower lip of a start off the data).
  EXPECT_EQ(m.propagate(from, from, moved), from);
  // The local prediction does not use it: the same answer without the option.
  const int K = 25;
  const double noise = 0.02;
  PropagationModel plain = m;
  plain.options.relative_leaves.clear();
  EXPECT_EQ(m.propagate_local(X, K, noise, from, to, moved, pinned), plain.propagate_local(X, K, noise, from, to, moved, pinned));
  // A point placed on either lip (pinned) turns it off: the placed points, not the start, say where the rest goes.
  for (int pin : {upper[4], lower[6]})
    EXPECT_EQ(m.propagate(from, to, moved, {pin}), plain.propagate(from, to, moved, {pin})) << "pinned " << pin;
  EXPECT_NE(m.propagate(from, to, moved, pinned), plain.propagate(from, to, moved, pinned));
  // An upper-lip move leaves the lower lip to the rules before (a corner: the upper lip only).
  const std::vector<int> corner = {upper[0]};
  for (int p : changed(m.propagate(from, to, corner))) EXPECT_TRUE(std::count(upper.begin(), upper.end(), p)) << "point " << p;
  // Without the option: the lower lip alone, fitted from the data's mean (a zero drag moves it).
  m.options.relative_leaves.clear();
  const std::set<int> alone = changed(m.propagate(from, to, moved, pinned));
  for (int p : alone) EXPECT_TRUE(std::count(lower.begin(), lower.end(), p)) << "point " << p;
  EXPECT_FALSE(alone.empty());
  EXPECT_NE(m.propagate(from, from, moved), from);
}

TEST(PropagationTest, InTheRegionScopeAMouthCornerMovesBothLipsAndNothingElse) {
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = noisy_portraits(400, 2 * L.size(), 14);
  PropagationModel m = paper_mode(PropagationModel::fit(X, L));
  m.options.scope = PropagationScope::Region;
  m.options.one_sided = false;
  m.options.link_leaves = true;
  // The lip outlines run through both lip regions: the lips are linked, nothing else is.
  const int up = m.find("upper_lip"), lo = m.find("lower_lip");
  EXPECT_EQ(m.nodes[up].linked, std::vector<int>{lo});
  EXPECT_EQ(m.nodes[lo].linked, std::vector<int>{up});
  EXPECT_TRUE(m.nodes[m.find("left_brow")].linked.empty());
  EXPECT_TRUE(m.nodes[m.find("nose")].linked.empty());
  const int corner = L.index_of("lip_outer_corner_left").value_or(-1);
  ASSERT_GE(corner, 0);
  // Visit: the lips' common parent first (lower_face, the nose held), then both lips.
  EXPECT_EQ(m.visit_order({corner}), (std::vector<int>{m.find("lower_face"), std::min(up, lo), std::max(up, lo)}));
  const Eigen::RowVectorXd from = X.row(0), to = X.row(200) + Eigen::RowVectorXd::Constant(X.cols(), 0.2);
  const Eigen::RowVectorXd out = m.propagate(from, to, {corner});
  std::set<std::string> changed;
  for (int p = 0; p < L.size(); ++p)
    if ((out.segment<2>(2 * p) - from.segment<2>(2 * p)).norm() > 1e-9) changed.insert(L.points[p].region);
  EXPECT_EQ(changed, (std::set<std::string>{"upper_lip", "lower_lip"}));
  EXPECT_EQ(out.segment<2>(2 * corner), to.segment<2>(2 * corner));
  // Off (the default): the corner's own leaf only.
  m.options.link_leaves = false;
  EXPECT_EQ(m.visit_order({corner}), std::vector<int>{up});
}

TEST(PropagationTest, BothCornersLiftedUpAndOutDoNotCrossTheLips) {
  MIEN_REQUIRE_DATA();
  const Layout& L = test::default_portrait();
  PropagationModel m = PropagationModel::fit(test::default_frames().portraits, L);  // default options: region scope
  const Eigen::RowVectorXd from = portrait_of(test::default_kit().neutral().V, L);
  const int cl = L.index_of("lip_outer_corner_left").value_or(-1), cr = L.index_of("lip_outer_corner_right").value_or(-1);
  const int up = L.index_of("lip_inner_upper_3").value_or(-1), lo = L.index_of("lip_inner_lower_3").value_or(-1);
  ASSERT_TRUE(cl >= 0 && cr >= 0 && up >= 0 && lo >= 0);
  // The studio's smile: both outer corners 2.9 mm up and out.
  Eigen::RowVectorXd to = from;
  to(2 * cl) += 0.29, to(2 * cl + 1) += 0.29, to(2 * cr) -= 0.29, to(2 * cr + 1) += 0.29;
  const std::vector<int> moved = {std::min(cl, cr), std::max(cl, cr)};
  const Eigen::RowVectorXd out = m.propagate(from, to, moved);
  // The lower lip does not rise past the upper (the lips' centres keep their order).
  EXPECT_GT(out(2 * up + 1) - out(2 * lo + 1), from(2 * up + 1) - from(2 * lo + 1) - 0.1);
  EXPECT_LT(out(2 * lo + 1) - from(2 * lo + 1), 0.3);  // nor by more than 3 mm at all
  // With the lips linked, the under-constrained lower-face fit lifts the lower lip far (why
  // link_leaves is off by default; docs/ACCURACY.md). The check can fail.
  m.options.link_leaves = true;
  const Eigen::RowVectorXd linked = m.propagate(from, to, moved);
  EXPECT_GT(linked(2 * lo + 1) - from(2 * lo + 1), 0.5);
}

TEST(PropagationTest, OneSidedMoveHoldsTheOtherSide) {
  MIEN_REQUIRE_DATA();  // sides need a real portrait (x = 0 the midline)
  const Layout& L = test::default_portrait();
  const Eigen::MatrixXd& X = test::default_frames().portraits;
  PropagationModel m = paper_mode(PropagationModel::fit(X, L));
  m.options.scope = PropagationScope::Region;
  // The +x mouth corners (a smirk): the lip leaf's −x and midline points stay, its +x ones follow.
  std::vector<int> moved;
  for (int i : L.in_region("upper_lip"))
    if (L.points[i].name.find("corner_left") != std::string::npos) moved.push_back(i);
  ASSERT_EQ(moved.size(), 2u);
  const Eigen::RowVectorXd from = portrait_of(test::default_kit().neutral().V, L);
  const Eigen::RowVectorXd to = from + Eigen::RowVectorXd::Constant(X.cols(), 0.3);
  // sign −1: the other side, 0: the midline (|x| ≤ 1 mm), +1: the moved side.
  auto moved_minus = [&](const Eigen::RowVectorXd& out, int sign) {
    double most = 0;
    for (int p : L.in_region("upper_lip"))
      if ((sign == 0 ? std::abs(from(2 * p)) <= 0.1 : sign * from(2 * p) > 0.1) &&
          std::find(moved.begin(), moved.end(), p) == moved.end())
        most = std::max(most, (out.segment<2>(2 * p) - from.segment<2>(2 * p)).norm());
    return most;
  };
  m.options.one_sided = true;
  const Eigen::RowVectorXd one = m.propagate(from, to, moved);
  EXPECT_EQ(moved_minus(one, -1), 0.0);
  // The midline stays too: one corner pulled does not shift the mouth's middle sideways.
  EXPECT_EQ(moved_minus(one, 0), 0.0);
  EXPECT_GT(moved_minus(one, +1), 1e-4);
  m.options.one_sided = false;  // the leaf's PCA then moves the other side and the midline too
  EXPECT_GT(moved_minus(m.propagate(from, to, moved), -1), 1e-4);
  EXPECT_GT(moved_minus(m.propagate(from, to, moved), 0), 1e-4);
  // Both sides moved (Symmetric on): no hold.
  m.options.one_sided = true;
  std::vector<int> both = moved;
  for (int i : moved) both.push_back(L.points[i].mirror);
  std::sort(both.begin(), both.end());
  PropagationModel two_sided = m;
  two_sided.options.one_sided = false;
  EXPECT_EQ(m.propagate(from, to, both), two_sided.propagate(from, to, both));
}

TEST(PropagationTest, PinnedPointsHoldInEveryScope) {
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = noisy_portraits(400, 2 * L.size(), 13);
  PropagationModel m = paper_mode(PropagationModel::fit(X, L));
  // A smile placed earlier (the mouth corners pinned), then a brow moved: the corners stay.
  const std::vector<int> pinned = {45, 53, 59, 65};
  const std::vector<int> moved = L.in_region("left_brow");
  const Eigen::RowVectorXd from = X.row(1), to = X.row(300) + Eigen::RowVectorXd::Constant(X.cols(), 0.3);
  for (auto scope : {PropagationScope::Region, PropagationScope::Half, PropagationScope::Face}) {
    m.options.scope = scope;
    const Eigen::RowVectorXd out = m.propagate(from, to, moved, pinned);
    for (int p : pinned) EXPECT_EQ(out.segment<2>(2 * p), from.segment<2>(2 * p)) << scope_name(scope) << " " << p;
    for (int p : moved) EXPECT_EQ(out.segment<2>(2 * p), to.segment<2>(2 * p));
  }
  // Without the pins the whole-face propagation does move the corners (the test can fail).
  const Eigen::RowVectorXd free = m.propagate(from, to, moved);
  double most = 0;
  for (int p : pinned) most = std::max(most, (free.segment<2>(2 * p) - from.segment<2>(2 * p)).norm());
  EXPECT_GT(most, 1e-3);
  // A pinned point that is also moved goes where it was moved; bad pins throw.
  const Eigen::RowVectorXd both = m.propagate(from, to, {45}, {45});
  EXPECT_EQ(both.segment<2>(90), to.segment<2>(90));
  EXPECT_THROW(m.propagate(from, to, moved, {L.size()}), InvalidInput);
}

// Issue 9: a user closing the right eye point by point with propagation on (the studio's
// default, Symmetric off). Each upper-lid point is dragged, one after another, onto the lower
// lid below it (its current height, or its neutral height), and the points placed before stay
// pinned, as the studio pins them. The pinned lid soon takes shapes the data never shows, and
// the eye leaf's fit met them with coefficients far past the data along modes of tiny variance:
// the unpinned lower lid rose up to 3.6 cm. Bounded to the captured extent it stays within the
// data's range (and the test checks it ran away without the bound).
TEST(PropagationTest, AnEyeClosedPointByPointKeepsTheLowerLidInTheDataRange) {
  MIEN_REQUIRE_DATA();
  const Layout& L = test::default_portrait();
  const Eigen::MatrixXd& X = test::default_frames().portraits;
  PropagationModel m = PropagationModel::fit(X, L);  // default options: region scope, one-sided
  ASSERT_TRUE(m.options.bounded);
  const Eigen::RowVectorXd neutral = portrait_of(test::default_kit().neutral().V, L);
  auto named = [&](const std::string& n) { return L.index_of(n).value_or(-1); };
  std::vector<int> upper, lower;
  for (int k = 1; k <= 4; ++k) {
    upper.push_back(named("eye_right_upper_" + std::to_string(k)));
    lower.push_back(named("eye_right_lower_" + std::to_string(k)));
    ASSERT_GE(upper.back(), 0);
    ASSERT_GE(lower.back(), 0);
  }
  // The points the drags never place: the lower lid and the corners.
  std::vector<int> free_points;
  for (int p : L.in_region("right_eye"))
    if (std::find(upper.begin(), upper.end(), p) == upper.end()) free_points.push_back(p);
  ASSERT_EQ(free_points.size(), 6u);
  // The largest rise of the lower lid over its neutral height, and of any unplaced eye point's
  // distance past the data's extent (its coordinates' range over the frames), cm.
  struct Outcome {
    double rise = 0, past_extent = 0;
  };
  auto close_point_by_point = [&](const PropagationModel& model, bool onto_current) {
    Eigen::RowVectorXd cur = neutral;
    std::vector<int> pinned;
    for (int k = 0; k < 4; ++k) {
      Eigen::RowVectorXd to = cur;
      to(2 * upper[k] + 1) = (onto_current ? cur : neutral)(2 * lower[k] + 1);
      cur = model.propagate(cur, to, {upper[k]}, pinned);
      EXPECT_EQ(cur.segment<2>(2 * upper[k]), to.segment<2>(2 * upper[k]));
      for (int p : pinned) EXPECT_EQ(cur.segment<2>(2 * p), to.segment<2>(2 * p)) << "pinned " << p;
      pinned.push_back(upper[k]);
      std::sort(pinned.begin(), pinned.end());
    }
    Outcome o;
    for (int p : lower) o.rise = std::max(o.rise, cur(2 * p + 1) - neutral(2 * p + 1));
    for (int p : free_points)
      for (int c = 2 * p; c <= 2 * p + 1; ++c)
        o.past_extent = std::max({o.past_extent, cur(c) - X.col(c).maxCoeff(), X.col(c).minCoeff() - cur(c)});
    return o;
  };
  // The data's own largest rise of the lower lid (squints), cm.
  double data_rise = 0;
  for (int p : lower) data_rise = std::max(data_rise, X.col(2 * p + 1).maxCoeff() - neutral(2 * p + 1));
  PropagationModel unbounded = m;
  unbounded.options.bounded = false;
  for (bool onto_current : {true, false}) {
    const Outcome b = close_point_by_point(m, onto_current), u = close_point_by_point(unbounded, onto_current);
    const char* what = onto_current ? "onto the lower lid's current height" : "onto the lower lid's neutral height";
    // Within the data's extent (a bounded box of coefficients need not keep every coordinate
    // inside the coordinates' box, but no more than half a millimetre past it).
    EXPECT_LE(b.past_extent, 0.05) << what;
    EXPECT_LE(b.rise, data_rise + 0.05) << what;
    EXPECT_LT(b.rise, 0.2) << what << ": a lid is about 1 cm tall";
    // Without the bound the lower lid ran away (the test can fail).
    EXPECT_GT(u.rise, 2 * b.rise + 0.1) << what;
    std::printf("%s: lower lid rise %.2f mm bounded, %.2f mm unbounded (the data's largest %.2f mm); past the "
                "extent %.2f / %.2f mm\n",
                what, 10 * b.rise, 10 * u.rise, 10 * data_rise, 10 * b.past_extent, 10 * u.past_extent);
  }
}

TEST(PropagationTest, OffMovesOnlyTheMovedPoints) {
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = noisy_portraits(50, 2 * L.size(), 7);
  const std::vector<int> moved = {3, 40, 70};
  const Eigen::RowVectorXd out = move_points(X.row(0), X.row(1), moved);
  for (int p = 0; p < L.size(); ++p) {
    const bool m = std::find(moved.begin(), moved.end(), p) != moved.end();
    EXPECT_EQ(out.segment<2>(2 * p), (m ? X.row(1) : X.row(0)).segment<2>(2 * p)) << p;
  }
}

TEST(PropagationTest, SerializeRoundTripsAndRejectsGarbage) {
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = noisy_portraits(300, 2 * L.size(), 8);
  PropagationModel m = PropagationModel::fit(X, L);
  m.options.free_weight = 0.42;
  m.options.relative = true;
  m.options.scope = PropagationScope::Half;
  const std::string bytes = m.serialize();
  const PropagationModel b = PropagationModel::deserialize(bytes);
  EXPECT_EQ(b.options.free_weight, 0.42);
  EXPECT_TRUE(b.options.relative);
  EXPECT_EQ(b.options.scope, PropagationScope::Half);
  ASSERT_EQ(b.nodes.size(), m.nodes.size());
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    EXPECT_EQ(b.nodes[i].linked, m.nodes[i].linked) << m.nodes[i].name;
    EXPECT_EQ(b.nodes[i].junctions, m.nodes[i].junctions) << m.nodes[i].name;
    ASSERT_EQ(m.nodes[i].score_min.size(), m.nodes[i].pca.dims()) << m.nodes[i].name;
    EXPECT_EQ(b.nodes[i].score_min, m.nodes[i].score_min) << m.nodes[i].name;
    EXPECT_EQ(b.nodes[i].score_max, m.nodes[i].score_max) << m.nodes[i].name;
  }
  const std::vector<int> moved = {20, 21};
  EXPECT_EQ(b.propagate(X.row(3), X.row(4), moved), m.propagate(X.row(3), X.row(4), moved));
  EXPECT_THROW(PropagationModel::deserialize(bytes.substr(0, bytes.size() / 2)), InvalidInput);
  EXPECT_THROW(PropagationModel::deserialize(bytes + "x"), InvalidInput);
  EXPECT_THROW(PropagationModel::deserialize(""), InvalidInput);
}

// A database written before format 6 (Session 14's mien) has no junctions: it still reads, and says
// its format, so the studio rebuilds its default database rather than propagate as the older mien did.
TEST(PropagationTest, AnOlderFormatReadsWithoutJunctionsAndSaysItsFormat) {
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = noisy_portraits(300, 2 * L.size(), 8);
  const PropagationModel m = PropagationModel::fit(X, L);
  EXPECT_EQ(PropagationModel::deserialize(m.serialize()).format, kPropagationFormat);
  EXPECT_EQ(propagation_format_lacks(kPropagationFormat), "") << "this mien's format lacks nothing";
  EXPECT_EQ(propagation_format_lacks(5).find("the upper lip's junctions"), 0u) << "format 5 lacks the junctions only";
  EXPECT_EQ(propagation_format_lacks(5).find(';'), std::string::npos);
  EXPECT_NE(propagation_format_lacks(3).find("linked leaves"), std::string::npos) << "format 3 also lacks format 4's";
  EXPECT_EQ(older_propagation_format("a.db", 5),
            "a.db was written by an older mien (propagation format 5 of 6): it lacks " + propagation_format_lacks(5));
  ASSERT_EQ(kPropagationFormat, 6u);  // this writer is format 5's layout: format 6 only added the junctions
  BinaryWriter w;  // format 5, written as serialize() wrote it then
  w.u32(5);
  w.f64(m.options.free_weight);
  w.f64(m.options.prior);
  w.u32(m.options.relative ? 1 : 0);
  w.u32(static_cast<uint32_t>(m.options.scope));
  w.u32(m.options.one_sided ? 1 : 0);
  w.u64(m.nodes.size());
  bool any_junction = false;
  for (const auto& n : m.nodes) {
    w.str(n.name);
    w.ints(n.points);
    w.i32(n.parent);
    w.ints(n.children);
    w.ints(n.linked);
    w.matrix(n.pca.mean);
    w.matrix(n.pca.basis);
    w.matrix(n.pca.variance);
    w.matrix(n.pca.spectrum);
    w.matrix(n.score_min);
    w.matrix(n.score_max);
    any_junction = any_junction || !n.junctions.empty();
  }
  ASSERT_TRUE(any_junction);  // the shipped layout's upper lip has its corners
  const PropagationModel old = PropagationModel::deserialize(w.bytes());
  EXPECT_EQ(old.format, 5u);
  ASSERT_EQ(old.nodes.size(), m.nodes.size());
  for (const auto& n : old.nodes) EXPECT_TRUE(n.junctions.empty()) << n.name;
}

TEST(PropagationTest, BadInputThrows) {
  const Layout L = shipped_portrait_layout();
  const Eigen::MatrixXd X = noisy_portraits(50, 2 * L.size(), 9);
  const PropagationModel m = PropagationModel::fit(X, L);
  EXPECT_THROW(m.propagate(X.row(0).head(10), X.row(1), {0}), InvalidInput);
  EXPECT_THROW(m.propagate(X.row(0), X.row(1), {L.size()}), InvalidInput);
  EXPECT_THROW(m.propagate(X.row(0), X.row(1), {-1}), InvalidInput);
  EXPECT_THROW(PropagationModel::fit(X.leftCols(10), L), InvalidInput);
  EXPECT_THROW(PropagationModel::fit(X, L, 3, 10, 20, {{"upper_face", {"left_eye"}}}), InvalidInput);
  EXPECT_THROW(PropagationModel().propagate(X.row(0), X.row(1), {0}), InvalidInput);
}

TEST(PropagationTest, DefaultNodesKeepNinetyPercentOfVarianceOnRealData) {
  MIEN_REQUIRE_DATA();
  const PropagationModel m = PropagationModel::fit(test::default_frames().portraits, test::default_portrait());
  for (const auto& n : m.nodes) EXPECT_GE(n.pca.variance_kept(), 0.9) << n.name;
}

TEST(PropagationTest, PropagationBeatsOffOnHeldOutTakes) {
  MIEN_REQUIRE_DATA();
  const Eigen::RowVectorXd neutral = portrait_of(test::default_kit().neutral().V, test::default_portrait());
  PropagationOptions paper;
  paper.scope = PropagationScope::Face;
  paper.one_sided = false;
  const auto rows = evaluate_propagation(test::default_frames(), neutral, test::default_portrait(), 20, paper);
  ASSERT_EQ(rows.size(), 8u);
  for (const auto& r : rows) {
    EXPECT_GT(r.trials, 0) << r.region;
    // Clearly better: at most 80% of the error without propagation, in every region.
    EXPECT_LT(r.error_on_mm, 0.8 * r.error_off_mm) << r.region;
  }
}

TEST(PropagationTest, DatabaseStoresPropagationAndLibrary) {
  MIEN_REQUIRE_DATA();
  const MotionFrames f = test::default_frames().select_take(3, true);
  const Database db = build_database(test::default_kit(), test::default_markers(), test::default_portrait(), f);
  ASSERT_EQ(db.propagation.nodes.size(), 10u);
  ASSERT_EQ(db.library.categories.size(), 3u);
  const std::string path = test::temp_dir("propagation_db") + "/a.db";
  save_database(path, db);
  const Database r = load_database(path);
  EXPECT_TRUE(r.sections.empty());  // both parsed into the typed members
  ASSERT_EQ(r.propagation.nodes.size(), db.propagation.nodes.size());
  for (size_t i = 0; i < r.propagation.nodes.size(); ++i) {
    EXPECT_EQ(r.propagation.nodes[i].name, db.propagation.nodes[i].name);
    EXPECT_EQ(r.propagation.nodes[i].pca.basis, db.propagation.nodes[i].pca.basis);
  }
  const std::vector<int> moved = test::default_portrait().in_region("upper_lip");
  EXPECT_EQ(r.propagation.propagate(db.neutral_portrait, f.portraits.row(500), moved),
            db.propagation.propagate(db.neutral_portrait, f.portraits.row(500), moved));
  for (size_t c = 0; c < 3; ++c) EXPECT_EQ(r.library.categories[c].centres, db.library.categories[c].centres);
}

}  // namespace
}  // namespace mien
