#pragma once
// The hot sum Σ w_e Δ_e of a face's expression shapes, stored for reading as little as possible.
// The float basis of the ICT head is 12.7 MB and the sum read all of it for every pose. Here:
//  * each shape is int16 with its own step (max|Δ_e| / 32767): the error of an entry is at most
//    half a step, 0.6 µm for the kit's largest shape;
//  * vertices moved by the same shapes are placed side by side, and each block of 8 vertices
//    keeps only the shapes that move it (a shape is 0 after rounding on about half of them).
// So a pose reads about a quarter of the bytes (ICT: 3.4 MB).
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace mien {

class BlockedShapes {
 public:
  static constexpr int kBlock = 8;  ///< vertices per block: 24 floats, three AVX registers.

  BlockedShapes() = default;
  /// basis: (3·n)×E, xyz per vertex, one column per shape; finite (InvalidInput otherwise).
  explicit BlockedShapes(const Eigen::MatrixXf& basis);

  int num_shapes() const { return static_cast<int>(step_.size()); }
  /// Slot s of a sum holds vertex order()[s] of the basis (xyz at 3s, 3s+1, 3s+2).
  const std::vector<int>& order() const { return order_; }
  /// The sum's size: 3 floats per slot, the last block padded with zeros.
  Eigen::Index sum_size() const { return 3 * kBlock * (static_cast<Eigen::Index>(block_start_.size()) - 1); }
  /// d = Σ w_e Δ_e in slot order (w: num_shapes() weights).
  void sum(const Eigen::VectorXd& w, Eigen::VectorXf& d) const;
  /// The same with the portable loop machines without AVX2+FMA run (so tests can check it here).
  void sum_portable(const Eigen::VectorXd& w, Eigen::VectorXf& d) const;
  /// The largest int16 rounding error of one entry of sum(w) against the float basis,
  /// Σ |w_e| step_e / 2 (float rounding of the sum comes on top: ~1e-7 relative).
  double error_bound(const Eigen::VectorXd& w) const;
  /// Bytes the stored shapes take (what one pose with every weight non-zero reads).
  std::size_t bytes() const { return q_.size() * sizeof(int16_t) + col_.size() * sizeof(uint16_t); }

 private:
  void sum_with(const Eigen::VectorXd& w, Eigen::VectorXf& d, bool avx2) const;
  std::vector<int> order_;
  std::vector<int> block_start_{0};  ///< entries of block b: [block_start_[b], block_start_[b+1]).
  std::vector<uint16_t> col_;        ///< the shape of each entry.
  std::vector<int16_t> q_;           ///< 3·kBlock values per entry.
  std::vector<float> step_;          ///< per shape.
};

}  // namespace mien
