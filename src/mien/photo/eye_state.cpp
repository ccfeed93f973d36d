#include "mien/photo/eye_state.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "mien/photo/image_sample.h"

namespace mien {

namespace {
struct Sample {
  double luma = 0, saturation = 0;
};

// The colour at p as luma and HSV saturation.
Sample sample(const RgbImage& im, const Eigen::Vector2d& p) {
  const Eigen::Vector3d c = rgb_at(im, p);
  const double mx = c.maxCoeff(), mn = c.minCoeff();
  return {mien::luma(c), mx > 1e-6 ? (mx - mn) / mx : 0};
}

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

struct Band {
  double height = kEyeOpen;              // the band's height (the openness)
  double above = kEyeOpen / 2, below = kEyeOpen / 2;  // its reach above / below the corner line
  double pixel = 0;                      // a pixel, over the width (0: not scanned)
};

// The non-skin band across the eye whose six landmarks start at row `first`, over its width.
Band band(const RgbImage& im, const Eigen::MatrixXd& L, int first) {
  const Eigen::Vector2d a = L.row(first).transpose(), b = L.row(first + 3).transpose();
  const double width = (b - a).norm();
  auto in_image = [&](const Eigen::Vector2d& p) { return p.x() >= 0 && p.y() >= 0 && p.x() < im.width && p.y() < im.height; };
  if (width < 4 || !in_image(a) || !in_image(b)) return {};  // too small or cut off: say nothing
  const Eigen::Vector2d u = (b - a) / width;
  Eigen::Vector2d n(-u.y(), u.x());
  // Down the face: toward the mouth (a photo turned a quarter has its face across the image).
  if (n.dot(0.5 * (L.row(48) + L.row(54)).transpose() - 0.5 * (a + b)) < 0) n = -n;
  auto at = [&](double s, double t) { return sample(im, a + width * (s * u + t * n)); };
  // Skin: the cheek just under the eye (below the lower lash line, above the cheekbone).
  std::vector<double> luma, sat;
  for (double s = 0.2; s <= 0.801; s += 0.05)
    for (double t = 0.55; t <= 0.801; t += 0.05) {
      const Sample q = at(s, t);
      luma.push_back(q.luma);
      sat.push_back(q.saturation);
    }
  const double skin_luma = median(luma), skin_sat = median(sat);
  auto non_skin = [&](const Sample& q) {
    return q.luma < 0.62 * skin_luma || (q.saturation < 0.55 * skin_sat && q.luma > 0.45 * skin_luma);
  };
  // One sample a pixel (at least 1/40 of the width) across and along the eye.
  const double step = std::min(1.0 / width, 1.0 / 40);
  std::vector<double> runs, above, below;
  for (double s = 0.25; s <= 0.75 + 1e-9; s += step) {
    std::vector<char> on;
    for (double t = -kLidScanReach; t <= kLidScanReach + 1e-9; t += step) on.push_back(non_skin(at(s, t)));
    // Bridge one-sample gaps (a highlight, a lash gap); keep the run that crosses the corner
    // line's neighbourhood (|t| ≤ 0.2), where the lids meet when shut.
    double best = 0, up = 0, down = 0;
    for (size_t i = 0; i < on.size();) {
      auto lit = [&](size_t k) { return on[k] || (k > 0 && k + 1 < on.size() && on[k - 1] && on[k + 1]); };
      if (!lit(i)) {
        ++i;
        continue;
      }
      size_t j = i;
      while (j < on.size() && lit(j)) ++j;
      const double t0 = -kLidScanReach + i * step, t1 = -kLidScanReach + (j - 1) * step;
      if (t0 <= 0.2 && t1 >= -0.2 && t1 - t0 + step > best) {
        best = t1 - t0 + step;
        up = std::max(0.0, -t0), down = std::max(0.0, t1);
      }
      i = j;
    }
    runs.push_back(best);
    above.push_back(up);
    below.push_back(down);
  }
  auto upper_quartile = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() * 3 / 4];
  };
  return {upper_quartile(runs), upper_quartile(above), upper_quartile(below), 1 / width};
}
}  // namespace

EyeState measure_eyes(const RgbImage& image, const Eigen::MatrixXd& landmarks) {
  EyeState out;
  if (!measurable_landmarks(image, landmarks, "measure_eyes")) return out;
  for (int e = 0; e < 2; ++e) {
    const Band b = band(image, landmarks, e == 0 ? 36 : 42);
    out.openness[e] = b.height;
    out.above[e] = b.above;
    out.below[e] = b.below;
    // An open eye reads 0.45 and up, less up to a pixel where the image blurs the band's ends: on
    // an eye under 20 px wide a pixel is more than the 0.05 from there to kEyeOpen, and open eyes
    // read part shut (a 6-px eye: 0.23, docs/PHOTO.md, Session 12). The open end is lowered by the excess.
    const double open = kEyeOpen - std::max(0.0, b.pixel - (kEyeOpenRead - kEyeOpen));
    out.closure[e] = std::clamp((open - out.openness[e]) / (open - kEyeShut), 0.0, 1.0);
  }
  return out;
}

Eigen::VectorXd eye_lids(const EyeState& eyes) {
  return (Eigen::VectorXd(4) << eyes.above[0], eyes.below[0], eyes.above[1], eyes.below[1]).finished();
}

}  // namespace mien
