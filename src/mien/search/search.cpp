#include "mien/search/search.h"

#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>

#include "mien/core/errors.h"
#include "mien/pca/pca.h"

namespace mien {

Neighbors knn_brute_force(const Eigen::MatrixXd& P, const Eigen::RowVectorXd& q, int k) {
  if (q.size() != P.cols()) throw InvalidInput("knn: query has the wrong dimension");
  if (!q.allFinite()) throw InvalidInput("knn: query has non-finite coordinates");
  k = std::max(0, std::min<int>(k, P.rows()));
  const Eigen::VectorXd d2 = (P.rowwise() - q).rowwise().squaredNorm();
  std::vector<int> idx(P.rows());
  std::iota(idx.begin(), idx.end(), 0);
  std::partial_sort(idx.begin(), idx.begin() + k, idx.end(), [&](int a, int b) {
    return d2(a) < d2(b) || (d2(a) == d2(b) && a < b);
  });
  Neighbors n;
  for (int i = 0; i < k; ++i) {
    n.index.push_back(idx[i]);
    n.distance.push_back(std::sqrt(d2(idx[i])));
  }
  return n;
}

namespace {
// Row-major storage: each point's coordinates are contiguous, as the tree's leaves read them.
using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
struct Adaptor {
  RowMatrix P;
  size_t kdtree_get_point_count() const { return static_cast<size_t>(P.rows()); }
  double kdtree_get_pt(size_t i, size_t d) const { return P(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d)); }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};
using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, Adaptor>, Adaptor, -1, int>;
}  // namespace

struct KdTree::Impl {
  Adaptor data;
  std::unique_ptr<Tree> tree;
};

KdTree::KdTree(const Eigen::MatrixXd& P, int leaf_size) : impl_(std::make_unique<Impl>()) {
  if (P.rows() == 0 || P.cols() == 0) throw InvalidInput("KdTree: no points");
  impl_->data.P = P;
  impl_->tree = std::make_unique<Tree>(static_cast<int>(P.cols()), impl_->data,
                                       nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size));
  impl_->tree->buildIndex();
}
KdTree::~KdTree() = default;
KdTree::KdTree(KdTree&&) noexcept = default;
KdTree& KdTree::operator=(KdTree&&) noexcept = default;

int KdTree::size() const { return static_cast<int>(impl_->data.P.rows()); }
int KdTree::dims() const { return static_cast<int>(impl_->data.P.cols()); }

Neighbors KdTree::query(const Eigen::RowVectorXd& q, int k) const {
  if (q.size() != dims()) throw InvalidInput("KdTree: query has the wrong dimension");
  if (!q.allFinite()) throw InvalidInput("KdTree: query has non-finite coordinates");
  k = std::max(0, std::min(k, size()));
  std::vector<int> idx(k);
  std::vector<double> d2(k);
  nanoflann::KNNResultSet<double, int> rs(k);
  rs.init(idx.data(), d2.data());
  impl_->tree->findNeighbors(rs, q.data(), nanoflann::SearchParams());
  // A query so far away that squared distances overflow finds fewer than k (nanoflann only
  // keeps distances below +inf); the unfilled slots must not read as frame 0 at distance 0.
  if (static_cast<int>(rs.size()) < k) return knn_brute_force(impl_->data.P, q, k);
  Neighbors n;
  n.index = idx;
  for (double v : d2) n.distance.push_back(std::sqrt(std::max(0.0, v)));
  return n;
}

namespace {
// The squared distance of row f to q on cols, summed in the order of cols: the one arithmetic
// both the brute force and the indexed search rank by.
double squared_distance(const Eigen::MatrixXd& X, Eigen::Index f, const Eigen::RowVectorXd& q, const std::vector<int>& cols) {
  double d = 0;
  for (int c : cols) d += (X(f, c) - q(c)) * (X(f, c) - q(c));
  return d;
}
void check_columns(const Eigen::MatrixXd& X, const Eigen::RowVectorXd& q, const std::vector<int>& cols) {
  if (q.size() != X.cols()) throw InvalidInput("knn: query has the wrong dimension");
  if (cols.empty()) throw InvalidInput("knn: no columns to compare on");
  for (int c : cols) {
    if (c < 0 || c >= X.cols()) throw InvalidInput("knn: column " + std::to_string(c) + " out of range");
    if (!std::isfinite(q(c))) throw InvalidInput("knn: query has non-finite coordinates");
  }
}
// The k smallest (squared distance, row) pairs of the candidates, nearest first.
Neighbors nearest_of(const Eigen::MatrixXd& X, const Eigen::RowVectorXd& q, const std::vector<int>& cols,
                     std::vector<int> candidates, int k) {
  std::vector<std::pair<double, int>> d;
  d.reserve(candidates.size());
  for (int f : candidates) d.emplace_back(squared_distance(X, f, q, cols), f);
  k = std::min<int>(k, static_cast<int>(d.size()));
  std::partial_sort(d.begin(), d.begin() + k, d.end());
  Neighbors n;
  for (int i = 0; i < k; ++i) {
    n.index.push_back(d[i].second);
    n.distance.push_back(std::sqrt(d[i].first));
  }
  return n;
}
}  // namespace

Neighbors knn_columns_brute_force(const Eigen::MatrixXd& X, const Eigen::RowVectorXd& q, const std::vector<int>& cols, int k) {
  check_columns(X, q, cols);
  std::vector<int> all(X.rows());
  std::iota(all.begin(), all.end(), 0);
  return nearest_of(X, q, cols, std::move(all), std::max(0, k));
}

// A subset's index: the points on those columns in the subset's own PCA frame, the first m
// coordinates plus the norm of the rest, r. For any x and q, |z_x − z_q|² + (r_x − r_q)² ≤
// |x − q|² (the rest's part by the triangle inequality), so the tree over (z, r) ranks by a lower
// bound of the true distance that is tight where the data lies (a brow is 3 components) and still
// sees a query's own off-data part (noise, an edit) through r_q.
struct ColumnSubsetKnn::Entry {
  // A constructor, so the last-query cache below starts empty without being spelled out at
  // the one place an Entry is made (clang's -Wmissing-field-initializers).
  Entry(PcaModel p, KdTree t, double s) : pca(std::move(p)), tree(std::move(t)), spread(s) {}
  PcaModel pca;       ///< mean and the first m components of the subset's columns.
  KdTree tree;        ///< over (z, r), one row per point.
  double spread = 0;  ///< the largest |x − mean| (for the rounding tolerance).
  // The last query and its answer (under the owner's mutex): during a drag most subsets are
  // asked the very same coordinates again, and an equal query has an equal answer.
  mutable Eigen::RowVectorXd last_q;
  mutable int last_k = 0;
  mutable Neighbors last;
};

namespace {
constexpr int kSubsetComponents = 12;
// (z, r) of rows Y (points on the subset's columns) in the PCA frame.
Eigen::MatrixXd lower_bound_coordinates(const PcaModel& pca, const Eigen::MatrixXd& Y) {
  const Eigen::MatrixXd C = Y.rowwise() - pca.mean;
  const Eigen::MatrixXd Z = C * pca.basis;
  Eigen::MatrixXd out(Y.rows(), Z.cols() + 1);
  out.leftCols(Z.cols()) = Z;
  out.col(Z.cols()) = (C - Z * pca.basis.transpose()).rowwise().norm();
  return out;
}
}  // namespace

ColumnSubsetKnn::ColumnSubsetKnn(Eigen::MatrixXd X, int max_cached) : X_(std::move(X)), max_cached_(std::max(1, max_cached)) {
  if (X_.rows() == 0 || X_.cols() == 0) throw InvalidInput("knn: no points");
}
ColumnSubsetKnn::~ColumnSubsetKnn() = default;

void ColumnSubsetKnn::prepare(const std::vector<int>& cols) {
  check_columns(X_, Eigen::RowVectorXd::Zero(X_.cols()), cols);
  entry(cols, true);
}

std::shared_ptr<const ColumnSubsetKnn::Entry> ColumnSubsetKnn::entry(const std::vector<int>& cols, bool keep) const {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = cache_.find(cols);
    if (it != cache_.end()) {
      if (keep) last_used_.erase(cols);
      else if (auto u = last_used_.find(cols); u != last_used_.end()) u->second = ++clock_;
      return it->second;
    }
  }
  // Built outside the lock (a few ms); two threads asking for the same new subset both build it.
  Eigen::MatrixXd P(X_.rows(), static_cast<Eigen::Index>(cols.size()));
  for (size_t k = 0; k < cols.size(); ++k) P.col(static_cast<Eigen::Index>(k)) = X_.col(cols[k]);
  const int m = std::min<int>(kSubsetComponents, static_cast<int>(cols.size()));
  PcaModel pca = fit_pca(P, m);
  const double spread = (P.rowwise() - pca.mean).rowwise().norm().maxCoeff();
  KdTree tree(lower_bound_coordinates(pca, P));
  auto e = std::make_shared<const Entry>(std::move(pca), std::move(tree), spread);
  std::lock_guard<std::mutex> lock(mutex_);
  auto [it, inserted] = cache_.emplace(cols, e);
  if (!inserted) return it->second;
  if (!keep) {
    last_used_[cols] = ++clock_;
    if (static_cast<int>(last_used_.size()) > max_cached_) {
      auto oldest = std::min_element(last_used_.begin(), last_used_.end(),
                                     [](const auto& a, const auto& b) { return a.second < b.second; });
      cache_.erase(oldest->first);
      last_used_.erase(oldest);
    }
  }
  return e;
}

Neighbors ColumnSubsetKnn::query(const Eigen::RowVectorXd& q, const std::vector<int>& cols, int k) const {
  check_columns(X_, q, cols);
  const int N = static_cast<int>(X_.rows());
  k = std::max(0, std::min(k, N));
  if (k == 0) return {};
  const std::shared_ptr<const Entry> e = entry(cols, false);
  Eigen::RowVectorXd qs(cols.size());
  for (size_t j = 0; j < cols.size(); ++j) qs(static_cast<Eigen::Index>(j)) = q(cols[j]);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (e->last_k == k && e->last_q.size() == qs.size() && (e->last_q.array() == qs.array()).all()) return e->last;
  }
  const Eigen::RowVectorXd qz = lower_bound_coordinates(e->pca, qs);
  // Rounding in the bound is below 1e-13 of (spread + |q − mean|)²; allow 1e-9 of it.
  const double tol = 1e-9 * std::pow(e->spread + (qs - e->pca.mean).norm(), 2);
  // The n points of smallest bound; once the n-th bound exceeds the k-th true distance among
  // them, no point left out can be nearer than that: the brute force's k nearest are all here.
  int n = std::min(N, 4 * k);
  std::vector<int> candidates;
  for (;;) {
    const Neighbors nb = e->tree.query(qz, n);
    candidates = nb.index;
    if (n == N) break;
    std::vector<double> d;
    for (int f : candidates) d.push_back(squared_distance(X_, f, q, cols));
    std::nth_element(d.begin(), d.begin() + (k - 1), d.end());
    const double bound = nb.distance[n - 1] * nb.distance[n - 1];
    if (bound > d[k - 1] * (1 + 1e-9) + tol) break;
    n = std::min(N, 2 * n);
  }
  Neighbors result = nearest_of(X_, q, cols, std::move(candidates), k);
  std::lock_guard<std::mutex> lock(mutex_);
  e->last_q = qs, e->last_k = k, e->last = result;
  return result;
}

std::vector<double> idw_weights(const std::vector<double>& d, double eps) {
  std::vector<double> w(d.size(), 0.0);
  if (d.empty()) return w;
  auto nearest = std::min_element(d.begin(), d.end());
  if (*nearest <= eps) {
    w[nearest - d.begin()] = 1.0;
    return w;
  }
  double s = 0;
  for (size_t i = 0; i < d.size(); ++i) s += (w[i] = 1.0 / d[i]);
  if (!(s > 0) || !std::isfinite(s)) {  // every distance infinite: the nearest takes it all
    std::fill(w.begin(), w.end(), 0.0);
    w[nearest - d.begin()] = 1.0;
    return w;
  }
  for (double& x : w) x /= s;
  return w;
}

Eigen::RowVectorXd blend_rows(const Eigen::MatrixXd& X, const std::vector<int>& index,
                              const std::vector<double>& weight) {
  Eigen::RowVectorXd r = Eigen::RowVectorXd::Zero(X.cols());
  for (size_t j = 0; j < index.size(); ++j) r += weight[j] * X.row(index[j]);
  return r;
}

}  // namespace mien
