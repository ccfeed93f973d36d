#include "mien/photo/mouth_state.h"

#include <algorithm>
#include <vector>

#include "mien/photo/image_sample.h"

namespace mien {

namespace {
double redness(const Eigen::Vector3d& c) { return c[0] > 1e-6 ? (c[0] - c[1]) / c[0] : 0; }
}  // namespace

MouthState measure_mouth(const RgbImage& image, const Eigen::MatrixXd& L) {
  MouthState out;
  if (!measurable_landmarks(image, L, "measure_mouth")) return out;
  auto in_image = [&](const Eigen::Vector2d& p) { return p.x() >= 0 && p.y() >= 0 && p.x() < image.width && p.y() < image.height; };
  const Eigen::Vector2d a = L.row(48).transpose(), b = L.row(54).transpose();
  const Eigen::Vector2d nose = L.row(33).transpose(), chin = L.row(8).transpose();
  const double width = (b - a).norm();
  if (width < 8 || !in_image(nose) || !in_image(chin)) return out;
  const Eigen::Vector2d mid = 0.5 * (a + b), u = (b - a) / width;
  Eigen::Vector2d n(-u.y(), u.x());
  if (n.dot(chin - nose) < 0) n = -n;  // down the face, toward the chin (the image may be turned)
  // Skin: the cheekbones, between the nose bridge (29) and the face's outline (1, 15).
  std::vector<double> red, r, luma;
  for (int side : {1, 15})
    for (double s = 0.3; s <= 0.701; s += 0.1)
      for (double t = -0.1; t <= 0.101; t += 0.05) {
        const Eigen::Vector2d p0 = L.row(29).transpose(), p1 = L.row(side).transpose();
        const Eigen::Vector2d q = p0 + s * (p1 - p0) + t * (L.row(30) - L.row(27)).transpose();
        if (!in_image(q)) continue;
        const Eigen::Vector3d c = rgb_at(image, q);
        red.push_back(redness(c));
        r.push_back(c[0]);
        luma.push_back(mien::luma(c));
      }
  if (red.size() < 8) return out;
  std::nth_element(red.begin(), red.begin() + red.size() / 2, red.end());
  std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
  std::nth_element(luma.begin(), luma.begin() + luma.size() / 2, luma.end());
  const double skin_red = red[red.size() / 2], skin_r = r[r.size() / 2], skin_luma = luma[luma.size() / 2];
  // Down the centre line, half a pixel a step, from the nose's base to just past the chin.
  const double t0 = (nose - mid).dot(n), t1 = (chin - mid).dot(n);
  std::vector<char> lip;
  for (double t = t0; t <= t1; t += 0.5) {
    const Eigen::Vector3d c = rgb_at(image, mid + t * n);
    lip.push_back(redness(c) > skin_red + 0.15 && c[0] > skin_r / 3);
  }
  const auto first = std::find(lip.begin(), lip.end(), 1);
  if (first == lip.end()) return out;
  const auto last = std::find(lip.rbegin(), lip.rend(), 1).base() - 1;
  out.top = t0 + 0.5 * (first - lip.begin());
  out.bottom = t0 + 0.5 * (last - lip.begin());
  // Only lips framed by a beard count (where dlib misses them): the run mostly lip-coloured (the
  // mouth's inside is), and a quarter of the mouth's width below it dark as hair, not skin.
  const double fill = std::count(first, last + 1, 1) / static_cast<double>(last - first + 1);
  int dark = 0, below = 0;
  for (double t = out.bottom + 1; t <= out.bottom + 0.25 * width; t += 0.5, ++below) {
    const Eigen::Vector3d c = rgb_at(image, mid + t * n);
    dark += mien::luma(c) < 0.45 * skin_luma;
  }
  out.found = out.bottom - out.top > 1 && fill >= 0.7 && below > 0 && dark >= 0.8 * below;
  return out;
}

}  // namespace mien
