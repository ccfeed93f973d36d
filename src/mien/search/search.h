#pragma once
// Nearest-neighbour search over PCA coefficients and the paper's inverse-distance blend.
#include <Eigen/Core>
#include <memory>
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

/// Inverse-distance weights summing to 1; an exact match (distance ≤ eps) takes weight 1.
std::vector<double> idw_weights(const std::vector<double>& distance, double eps = 1e-12);

/// Returns Σ w_j X.row(index_j): the blend of the chosen rows.
Eigen::RowVectorXd blend_rows(const Eigen::MatrixXd& X, const std::vector<int>& index,
                              const std::vector<double>& weight);

}  // namespace mien
