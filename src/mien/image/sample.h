#pragma once
// Reading an image between its pixels and averaging it down: the one bilinear sampler and the
// one box average that the landmark detector's resampling, its upright crop, the image measures
// around the landmarks and the tests' small faces all use. Any image: `at(x, y)` (integer
// pixel, inside the image) returns the pixel's value as a number or an Eigen vector.
#include <algorithm>
#include <cassert>
#include <cstdint>
#include <type_traits>
#include <utility>

#include "mien/core/image.h"

namespace mien {

/// What `at` returns (decayed), and what bilinear() returns for it: a number read as double, a
/// vector as itself (evaluated: an Eigen expression over `at`'s temporaries would dangle).
template <class At>
using pixel_t = std::decay_t<decltype(std::declval<const At&>()(0L, 0L))>;
template <class At>
using sample_t = std::conditional_t<std::is_arithmetic_v<pixel_t<At>>, double, pixel_t<At>>;

/// Returns the bilinear value at (x, y) of a w×h image (pixel centres at integers; a point
/// outside is clamped to the edge pixels' centres, so the edge pixel's value is read there).
/// Requires w ≥ 1 and h ≥ 1: an empty image has no pixel to read, and a caller reaching here
/// with one is a bug (the image measures reject an empty image first, naming themselves).
template <class At>
sample_t<At> bilinear(const At& at, long w, long h, double x, double y) {
  assert(w >= 1 && h >= 1 && "bilinear: an empty image has no pixel to read");
  x = std::clamp(x, 0.0, w - 1.0), y = std::clamp(y, 0.0, h - 1.0);
  const long ix = static_cast<long>(x), iy = static_cast<long>(y);
  const long jx = std::min(ix + 1, w - 1), jy = std::min(iy + 1, h - 1);
  const double fx = x - ix, fy = y - iy;
  return (1 - fx) * (1 - fy) * at(ix, iy) + fx * (1 - fy) * at(jx, iy) + (1 - fx) * fy * at(ix, jy) + fx * fy * at(jx, jy);
}

/// Returns the sum of the f×f block of pixels whose top-left pixel is (x·f, y·f): the block
/// behind pixel (x, y) of the image averaged down by f (all inside the image, or `at` clamps).
/// Integer pixels sum exactly, as a long.
template <class At>
auto block_sum(const At& at, long x, long y, int f) {
  std::conditional_t<std::is_integral_v<pixel_t<At>>, long, pixel_t<At>> sum = at(x * f, y * f);
  for (int j = 0; j < f; ++j)
    for (int i = 0; i < f; ++i)
      if (i || j) sum += at(x * f + i, y * f + j);
  return sum;
}

/// The mean of `n` 8-bit values whose sum is `sum`, rounded half up.
inline std::uint8_t rounded_mean(long sum, int n) { return static_cast<std::uint8_t>((sum + n / 2) / n); }

/// Returns the image area-averaged down by an integer factor f ≥ 1 (⌊w/f⌋ × ⌊h/f⌋; the
/// remainder columns and rows dropped): a photo of a smaller face, without aliasing.
inline RgbImage box_downscaled(const RgbImage& im, int f) {
  RgbImage out(im.width / f, im.height / f);
  for (int k = 0; k < 3; ++k) {
    auto at = [&](long x, long y) { return static_cast<int>(im.at(static_cast<int>(x), static_cast<int>(y))[k]); };
    for (int y = 0; y < out.height; ++y)
      for (int x = 0; x < out.width; ++x) out.at(x, y)[k] = rounded_mean(block_sum(at, x, y, f), f * f);
  }
  return out;
}

}  // namespace mien
