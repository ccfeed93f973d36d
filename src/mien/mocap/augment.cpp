#include "mien/mocap/augment.h"

#include <algorithm>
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
  std::uniform_int_distribution<int> pick(0, n - 1);
  std::uniform_int_distribution<int> count(2, 3);
  std::exponential_distribution<double> expo(1.0);  // normalised exponentials: uniform on the simplex
  for (int r = n; r < target; ++r) {
    const int m = count(rng);
    int j[3];
    double a[3], s = 0;
    for (int t = 0; t < m; ++t) {
      do j[t] = pick(rng);
      while (std::find(j, j + t, j[t]) != j + t);
      s += (a[t] = expo(rng));
    }
    out.markers.row(r).setZero();
    out.portraits.row(r).setZero();
    if (real.weights.cols()) out.weights.row(r).setZero();
    for (int t = 0; t < m; ++t) {
      const double w = a[t] / s;
      out.markers.row(r) += w * real.markers.row(j[t]);
      out.portraits.row(r) += w * real.portraits.row(j[t]);
      if (real.weights.cols()) out.weights.row(r) += w * real.weights.row(j[t]);
    }
    out.frame[r] = r;
  }
  return out;
}

}  // namespace mien
