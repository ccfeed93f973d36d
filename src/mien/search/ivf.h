#pragma once
// An inverted-file index (Jégou et al.'s IVF, as FAISS's IndexIVFFlat): k-means cells, each
// point stored in its cell's list; a query scans the lists of the `probes` cells whose centres
// are nearest. Approximate: a neighbour in an unscanned cell is missed (recall is measured
// against the exact tree in `mien bench --scale`). For the large databases where the exact
// KD-tree's noisy queries open too many leaves (12-D, noise as large as the data's spacing).
// The probed cells are found by scanning all centres; the build assigns points
// to cells with an exact KD-tree over the centres.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <vector>

#include "mien/search/search.h"

namespace mien {

class IvfIndex {
 public:
  struct Options {
    int lists = 0;            ///< number of cells; 0: 4·√N (at most N/8), FAISS's usual.
    int train_per_list = 16;  ///< k-means runs on at most this many points per cell (a sample).
    int iterations = 8;       ///< Lloyd iterations on the sample.
    int probes = 8;           ///< cells a query scans (query() without a count).
    std::uint32_t seed = 1;
  };
  /// P: #points×dims (copied as floats, by cell).
  explicit IvfIndex(const Eigen::MatrixXd& P, const Options& o);
  ~IvfIndex();
  IvfIndex(IvfIndex&&) noexcept;
  IvfIndex& operator=(IvfIndex&&) noexcept;

  /// The k nearest points to q among the `probes` nearest cells' lists, nearest first, in float
  /// (fewer than k when those lists hold fewer points, or none when q is so far away that float
  /// distances overflow: Database::nearest then asks the exact tree).
  Neighbors query(const Eigen::RowVectorXd& q, int k, int probes) const;
  Neighbors query(const Eigen::RowVectorXd& q, int k) const { return query(q, k, probes_); }
  /// The same with the portable loop machines without AVX2+FMA run (so tests can check it here).
  Neighbors query_portable(const Eigen::RowVectorXd& q, int k, int probes) const;
  int size() const { return static_cast<int>(id_.size()); }
  int dims() const { return d_; }
  int lists() const { return static_cast<int>(list_start_.size()) - 1; }
  /// Bytes of the stored points, ids and centres.
  std::size_t bytes() const;

 private:
  Neighbors query_with(const Eigen::RowVectorXd& q, int k, int probes, bool avx2) const;
  int d_ = 0, probes_ = 1;
  Eigen::MatrixXd centres_;
  std::vector<float> ct_;     ///< the centres by dimension: coordinate j of centre c at [j·lists + c].
  std::vector<float> cnorm_;  ///< |centre|².
  std::vector<int> list_start_;  ///< points of cell c: [list_start_[c], list_start_[c+1]).
  std::vector<int> id_;          ///< row of P of each stored point.
  std::vector<float> x_;         ///< stored points by cell, each cell's by dimension.
  std::vector<float> norm_;      ///< |x|² of each stored point.
};

}  // namespace mien
