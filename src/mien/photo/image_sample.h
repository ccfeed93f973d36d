#pragma once
// Reading an image between its pixels, for the image measures around the landmarks.
#include <Eigen/Core>
#include <string>

#include "mien/core/errors.h"
#include "mien/core/image.h"
#include "mien/image/sample.h"

namespace mien {

/// Returns the bilinear RGB at p (pixels, centres at integers, clamped to the image), in [0,1].
inline Eigen::Vector3d rgb_at(const RgbImage& im, const Eigen::Vector2d& p) {
  auto at = [&](long x, long y) {
    const std::uint8_t* c = im.at(static_cast<int>(x), static_cast<int>(y));
    return Eigen::Vector3d(c[0], c[1], c[2]);
  };
  return bilinear(at, im.width, im.height, p.x(), p.y()) / 255.0;
}

/// The argument checks the image measures open with: throws InvalidInput naming `who` unless
/// `landmarks` is 68×2 and `image` is non-empty; returns false when a landmark is not finite
/// (the measure then returns its empty result), true when the measure can run.
inline bool measurable_landmarks(const RgbImage& image, const Eigen::MatrixXd& landmarks, const char* who) {
  if (landmarks.rows() != 68 || landmarks.cols() != 2) throw InvalidInput(std::string(who) + ": 68×2 landmarks expected");
  if (image.empty()) throw InvalidInput(std::string(who) + ": empty image");
  return landmarks.allFinite();
}

/// Returns the luma (Rec. 601) of an RGB colour in [0,1].
inline double luma(const Eigen::Vector3d& c) { return 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2]; }

}  // namespace mien
