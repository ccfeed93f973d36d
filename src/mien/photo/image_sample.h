#pragma once
// Reading an image between its pixels, for the image measures around the landmarks.
#include <Eigen/Core>
#include <algorithm>
#include <string>

#include "mien/core/errors.h"
#include "mien/core/image.h"

namespace mien {

/// Returns the bilinear RGB at p (pixels, centres at integers, clamped to the image), in [0,1].
inline Eigen::Vector3d rgb_at(const RgbImage& im, const Eigen::Vector2d& p) {
  const double x = std::clamp(p.x(), 0.0, im.width - 1.0), y = std::clamp(p.y(), 0.0, im.height - 1.0);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const int x1 = std::min(x0 + 1, im.width - 1), y1 = std::min(y0 + 1, im.height - 1);
  const double fx = x - x0, fy = y - y0;
  Eigen::Vector3d c;
  for (int k = 0; k < 3; ++k)
    c[k] = ((1 - fx) * (1 - fy) * im.at(x0, y0)[k] + fx * (1 - fy) * im.at(x1, y0)[k] + (1 - fx) * fy * im.at(x0, y1)[k] +
            fx * fy * im.at(x1, y1)[k]) / 255.0;
  return c;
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
