#include "mien/landmarks/mesh_landmarks.h"

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>

#include "mien/draw/render.h"

namespace mien {

LandmarkCallback mesh_landmark_callback(const LandmarkDetector& detector) {
  return [&detector](const FrontalImage& im) -> Eigen::MatrixXd {
    RgbImage rgb;
    if (im.color.width == im.width && im.color.height == im.height && !im.color.empty()) {
      rgb = im.color;
    } else {
      rgb = RgbImage(im.width, im.height);
      for (size_t i = 0; i < im.shade.size(); ++i) {
        const auto g = static_cast<std::uint8_t>(std::clamp(static_cast<int>(std::lround(255 * im.shade[i])), 0, 255));
        rgb.rgb[3 * i] = rgb.rgb[3 * i + 1] = rgb.rgb[3 * i + 2] = g;
      }
    }
    const auto found = detector.detect(rgb, 0.0, false);  // a render is upright: no turned faces
    if (!found) return Eigen::MatrixXd();
    return found->points;
  };
}

LandmarkCallback default_mesh_landmark_callback() {
  struct Lazy {
    std::once_flag once;
    std::unique_ptr<LandmarkDetector> detector;
  };
  auto lazy = std::make_shared<Lazy>();
  return [lazy](const FrontalImage& im) {
    std::call_once(lazy->once, [&] { lazy->detector = std::make_unique<LandmarkDetector>(); });
    return mesh_landmark_callback(*lazy->detector)(im);
  };
}

}  // namespace mien
