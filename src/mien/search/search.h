#pragma once
// Nearest-neighbour search over PCA coefficients and the paper's inverse-distance blend.
#include <Eigen/Core>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

namespace mien {

/// k nearest rows: indices and Euclidean (not squared) distances, nearest first.
struct Neighbors {
  std::vector<int> index;
  std::vector<double> distance;
};

/// Returns the k nearest rows of P to q by brute force (the oracle for KdTree).
Neighbors knn_brute_force(const Eigen::MatrixXd& P, const Eigen::RowVectorXd& q, int k);

/// A KD-tree (nanoflann) over the rows of P. It owns a copy of the points, so it cannot dangle.
class KdTree {
 public:
  /// P: #points×dims. leaf_size: points per leaf (nanoflann's max leaf size).
  explicit KdTree(const Eigen::MatrixXd& P, int leaf_size = 16);
  ~KdTree();
  KdTree(KdTree&&) noexcept;
  KdTree& operator=(KdTree&&) noexcept;

  /// Returns the k nearest points to q (1×dims), nearest first.
  Neighbors query(const Eigen::RowVectorXd& q, int k) const;
  int size() const;
  int dims() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The k nearest rows of a fixed matrix X (#points×D) on a chosen subset of its columns, exact:
/// the same answer, bit for bit, as knn_columns_brute_force. A KD-tree per column subset (built
/// on the first query of that subset, then kept: a drag asks the same subsets again and again)
/// finds every point within (1 + 1e-9)× the k-th tree distance, and those candidates are ranked
/// by knn_columns_brute_force's own sums, so rounding in the tree cannot change the answer.
/// Thread-safe (the cache is locked); it owns a copy of X.
class ColumnSubsetKnn {
 public:
  /// max_cached: subsets kept besides those passed to prepare() (least recently used go first).
  explicit ColumnSubsetKnn(Eigen::MatrixXd X, int max_cached = 16);
  ~ColumnSubsetKnn();
  /// Builds and keeps for good the tree of a subset (the ones every query needs).
  void prepare(const std::vector<int>& cols);
  /// Returns the k nearest rows to q (1×D, only the cols entries are read) on the columns cols.
  Neighbors query(const Eigen::RowVectorXd& q, const std::vector<int>& cols, int k) const;
  const Eigen::MatrixXd& points() const { return X_; }

 private:
  struct Entry;
  std::shared_ptr<const Entry> entry(const std::vector<int>& cols, bool keep) const;
  Eigen::MatrixXd X_;
  int max_cached_;
  mutable std::mutex mutex_;
  mutable std::map<std::vector<int>, std::shared_ptr<const Entry>> cache_;
  mutable std::map<std::vector<int>, long> last_used_;  ///< cached (not kept) subsets: when last asked
  mutable long clock_ = 0;
};

/// Returns the k nearest rows of X to q on the columns cols by brute force: squared distances
/// summed in the order of cols, ties to the lower row (the oracle for ColumnSubsetKnn).
Neighbors knn_columns_brute_force(const Eigen::MatrixXd& X, const Eigen::RowVectorXd& q, const std::vector<int>& cols, int k);

/// Inverse-distance weights summing to 1; an exact match (distance ≤ eps) takes weight 1.
std::vector<double> idw_weights(const std::vector<double>& distance, double eps = 1e-12);

/// Returns Σ w_j X.row(index_j): the blend of the chosen rows.
Eigen::RowVectorXd blend_rows(const Eigen::MatrixXd& X, const std::vector<int>& index,
                              const std::vector<double>& weight);

}  // namespace mien
