// The one bilinear sampler and box average (mien/image/sample.h) against brute force: every
// pixel weighed by the tent kernel, every pixel summed into the block its coordinates divide to.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <random>
#include <tuple>
#include <utility>
#include <vector>

#include "mien/image/sample.h"
#include "mien/photo/image_sample.h"

using namespace mien;

namespace {

RgbImage random_image(int w, int h, unsigned seed) {
  RgbImage im(w, h);
  std::mt19937 rng(seed);
  for (std::uint8_t& v : im.rgb) v = static_cast<std::uint8_t>(rng() & 255);
  return im;
}

// Σ over every pixel of its value × max(0, 1 − |x − px|) × max(0, 1 − |y − py|), at the point
// clamped to the pixel centres' rectangle: bilinear interpolation as a weighted sum, no indexing.
Eigen::Vector3d tent_reference(const RgbImage& im, double x, double y) {
  x = std::min(std::max(x, 0.0), im.width - 1.0), y = std::min(std::max(y, 0.0), im.height - 1.0);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (int py = 0; py < im.height; ++py)
    for (int px = 0; px < im.width; ++px) {
      const double w = std::max(0.0, 1 - std::abs(x - px)) * std::max(0.0, 1 - std::abs(y - py));
      for (int k = 0; k < 3; ++k) sum[k] += w * im.at(px, py)[k];
    }
  return sum;
}

}  // namespace

TEST(ImageSampleTest, BilinearIsTheTentWeightedSumOfThePixels) {
  std::mt19937 rng(7);
  for (const auto& [w, h] : {std::pair{1, 1}, std::pair{1, 5}, std::pair{6, 1}, std::pair{7, 5}, std::pair{16, 9}}) {
    const RgbImage im = random_image(w, h, static_cast<unsigned>(w * 31 + h));
    std::uniform_real_distribution<double> X(-2.0, w + 1.0), Y(-2.0, h + 1.0);
    auto grey = [&](long x, long y) { return im.at(static_cast<int>(x), static_cast<int>(y))[1]; };
    auto rgb = [&](long x, long y) {
      const std::uint8_t* c = im.at(static_cast<int>(x), static_cast<int>(y));
      return Eigen::Vector3d(c[0], c[1], c[2]);
    };
    for (int n = 0; n < 400; ++n) {
      // Points anywhere, inside and outside, and on pixel centres and between them exactly.
      const double x = n % 4 == 0 ? std::round(X(rng)) : n % 4 == 1 ? std::round(X(rng)) + 0.5 : X(rng);
      const double y = n % 3 == 0 ? std::round(Y(rng)) : Y(rng);
      const Eigen::Vector3d ref = tent_reference(im, x, y);
      const Eigen::Vector3d got = bilinear(rgb, w, h, x, y);
      EXPECT_LT((got - ref).cwiseAbs().maxCoeff(), 1e-9) << w << "×" << h << " at " << x << ", " << y;
      EXPECT_NEAR(bilinear(grey, w, h, x, y), ref[1], 1e-9) << w << "×" << h << " at " << x << ", " << y;
      EXPECT_LT((rgb_at(im, Eigen::Vector2d(x, y)) - ref / 255.0).cwiseAbs().maxCoeff(), 1e-12);
    }
  }
}

TEST(ImageSampleTest, BoxDownscaleIsTheMeanOfEachBlock) {
  for (const auto& [w, h, f] : {std::tuple{9, 7, 1}, std::tuple{9, 7, 2}, std::tuple{10, 11, 3}, std::tuple{17, 8, 4}}) {
    const RgbImage im = random_image(w, h, static_cast<unsigned>(w + 100 * h + 10000 * f));
    const RgbImage out = box_downscaled(im, f);
    ASSERT_EQ(out.width, w / f);
    ASSERT_EQ(out.height, h / f);
    // Every input pixel added to the output pixel its coordinates divide to (the remainder dropped).
    std::vector<long> sum(static_cast<size_t>(out.width) * out.height * 3, 0);
    for (int y = 0; y < out.height * f; ++y)
      for (int x = 0; x < out.width * f; ++x)
        for (int k = 0; k < 3; ++k) sum[(static_cast<size_t>(y / f) * out.width + x / f) * 3 + k] += im.at(x, y)[k];
    for (int y = 0; y < out.height; ++y)
      for (int x = 0; x < out.width; ++x)
        for (int k = 0; k < 3; ++k) {
          const double mean = sum[(static_cast<size_t>(y) * out.width + x) * 3 + k] / double(f * f);
          EXPECT_EQ(out.at(x, y)[k], static_cast<int>(std::floor(mean + 0.5))) << f << " at " << x << ", " << y;
        }
    // Real-valued pixels sum as they are.
    auto real = [&](long x, long y) { return 0.25 * im.at(static_cast<int>(x), static_cast<int>(y))[2]; };
    for (int y = 0; y < out.height; ++y)
      for (int x = 0; x < out.width; ++x)
        EXPECT_DOUBLE_EQ(block_sum(real, x, y, f), 0.25 * sum[(static_cast<size_t>(y) * out.width + x) * 3 + 2]);
  }
}
