#include "mien/mocap/augment.h"

#include <algorithm>
#include <array>
#include <numeric>
#include <random>
#include <string>

#include "mien/core/errors.h"

namespace mien {

MotionFrames augment_frames(const MotionFrames& real, int target, unsigned seed) {
  const int n = real.size();
  if (target < 1) throw InvalidInput("augment_frames: target size must be at least 1, got " + std::to_string(target));
  if (real.portraits.rows() != n || (real.weights.cols() && real.weights.rows() != n))
    throw InvalidInput("augment_frames: markers, portraits and weights have different row counts");
  std::mt19937 rng(seed);
  if (target <= n) {
    std::vector<int> idx(n);
    std::iota(idx.begin(), idx.end(), 0);
    std::shuffle(idx.begin(), idx.end(), rng);
    idx.resize(target);
    std::sort(idx.begin(), idx.end());
    return real.rows(idx);
  }
  if (n < 2) throw InvalidInput("augment_frames: need at least 2 real frames to blend, got " + std::to_string(n));
  MotionFrames out;
  out.take_names = real.take_names;
  out.take_names.push_back("augmented");
  const int aug_take = static_cast<int>(out.take_names.size()) - 1;
  out.markers.resize(target, real.markers.cols());
  out.portraits.resize(target, real.portraits.cols());
  out.weights.resize(target, real.weights.cols());
  out.markers.topRows(n) = real.markers;
  out.portraits.topRows(n) = real.portraits;
  if (real.weights.cols()) out.weights.topRows(n) = real.weights;
  out.take = real.take;
  out.frame = real.frame;
  out.take.resize(target, aug_take);
  out.frame.resize(target);
  // Draw every blend first (which frames, which weights), then fill column by column: the real
  // column stays in cache and the output column is written in order (rows of these column-major
  // matrices are strided; filling them row by row is ~10× slower at 10^5 frames).
  const int extra = target - n;
  std::vector<std::array<int, 3>> J(extra);
  std::vector<std::array<double, 3>> A(extra);
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::uniform_int_distribution<int> count(2, 3);
  std::exponential_distribution<double> expo(1.0);  // normalised exponentials: uniform on the simplex
  for (int r = 0; r < extra; ++r) {
    const int m = count(rng);
    int* j = J[r].data();
    double* a = A[r].data();
    double s = 0;
    for (int t = 0; t < 3; ++t) j[t] = 0, a[t] = 0;
    for (int t = 0; t < m; ++t) {
      do j[t] = pick(rng);
      while (std::find(j, j + t, j[t]) != j + t);
      s += (a[t] = expo(rng));
    }
    for (int t = 0; t < m; ++t) a[t] /= s;
    out.frame[n + r] = n + r;
  }
  auto fill = [&](Eigen::MatrixXd& dst, const Eigen::MatrixXd& src) {
    for (Eigen::Index c = 0; c < src.cols(); ++c) {
      const double* in = src.col(c).data();
      double* o = dst.col(c).data() + n;
      for (int r = 0; r < extra; ++r) o[r] = A[r][0] * in[J[r][0]] + A[r][1] * in[J[r][1]] + A[r][2] * in[J[r][2]];
    }
  };
  fill(out.markers, real.markers);
  fill(out.portraits, real.portraits);
  fill(out.weights, real.weights);
  return out;
}

}  // namespace mien
