#include "mien/search/search.h"

#include <nanoflann.hpp>

#include <algorithm>
#include <cmath>
#include <numeric>

#include "mien/core/errors.h"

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
