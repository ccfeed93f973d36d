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

// The soft height (band(), eyes under kSoftFrom px): a sample at kSoftDark of the skin's luma or
// darker counts fully, the scan reaches kSoftReach of the width each side of the corner line (a
// small eye's brow is near). It reads alike at every size (renders of the mean face ÷1 to ÷8: open
// 0.34–0.44, eyeBlink 0.3 0.27–0.33, 0.6 0.16–0.19, 0.9 0.10–0.15), but it is the eye's own
// (real open eyes 0.28–0.61): open from kSoftOpen, shut at kSoftShut. docs/PHOTO.md, Session 13.
constexpr double kSoftFrom = 12, kSoftFull = 8, kSoftDark = 0.3, kSoftReach = 0.35, kSoftOpen = 0.30, kSoftShut = 0.08;

struct Band {
  double height = kEyeOpen;              // the band's height (the openness)
  double above = kEyeOpen / 2, below = kEyeOpen / 2;  // its reach above / below the corner line
  double pixel = 0;                      // a pixel, over the width (0: not scanned)
  double soft = -1;                      // the soft height (small eyes only; −1: not measured)
  double width = 0;                      // px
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
  // On a small eye the band is a pixel or two tall and blurred over its neighbours: part-dark
  // pixels fail the threshold and a half-shut eye reads shut. Its darkness summed across the
  // eye is what the blur keeps (an area average conserves it): the soft height, each sample
  // counting by how far its luma is below the skin's, fully from kSoftDark of it.
  double soft = -1;
  if (width < kSoftFrom && skin_luma > 0) {  // the skin's luma divides
    constexpr double fine = 1.0 / 80;
    std::vector<double> heights;
    for (double s = 0.25; s <= 0.75 + 1e-9; s += fine) {
      double h = 0;
      for (double t = -kSoftReach; t <= kSoftReach + 1e-9; t += fine)
        h += std::clamp((skin_luma - at(s, t).luma) / ((1 - kSoftDark) * skin_luma), 0.0, 1.0) * fine;
      heights.push_back(h);
    }
    soft = upper_quartile(heights);
  }
  return {upper_quartile(runs), upper_quartile(above), upper_quartile(below), 1 / width, soft, width};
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
    // Under kSoftFrom px the soft height takes over (fully from kSoftFull): the thresholded band
    // read a blink of 0.6 as shut from 7 px down.
    if (b.soft >= 0) {
      const double t = std::clamp((kSoftFrom - b.width) / (kSoftFrom - kSoftFull), 0.0, 1.0), blend = t * t * (3 - 2 * t);
      const double soft = std::clamp((kSoftOpen - b.soft) / (kSoftOpen - kSoftShut), 0.0, 1.0);
      out.closure[e] = (1 - blend) * out.closure[e] + blend * soft;
    }
  }
  return out;
}

Eigen::VectorXd eye_lids(const EyeState& eyes) {
  return (Eigen::VectorXd(4) << eyes.above[0], eyes.below[0], eyes.above[1], eyes.below[1]).finished();
}

}  // namespace mien
