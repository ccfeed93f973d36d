#include "mien/draw/detail.h"

#include <algorithm>
#include <cmath>

#include "mien/core/errors.h"
#include "mien/draw/render.h"

namespace mien {
namespace {

constexpr double kPi = 3.14159265358979323846;

using Image = std::vector<float>;

// Separable Gaussian blur (σ in pixels), clamped borders.
Image blur(const Image& in, int W, int H, double sigma) {
  const int r = std::max(1, static_cast<int>(std::ceil(3 * sigma)));
  std::vector<float> k(2 * r + 1);
  double sum = 0;
  for (int i = -r; i <= r; ++i) sum += k[i + r] = static_cast<float>(std::exp(-0.5 * i * i / (sigma * sigma)));
  for (float& v : k) v = static_cast<float>(v / sum);
  Image tmp(in.size()), out(in.size());
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      float a = 0;
      for (int i = -r; i <= r; ++i) a += k[i + r] * in[y * W + std::clamp(x + i, 0, W - 1)];
      tmp[y * W + x] = a;
    }
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      float a = 0;
      for (int i = -r; i <= r; ++i) a += k[i + r] * tmp[std::clamp(y + i, 0, H - 1) * W + x];
      out[y * W + x] = a;
    }
  return out;
}

struct Edges {
  std::vector<unsigned char> on;  // 1 = edge pixel after hysteresis
  Image strength;                 // scale-normalised gradient magnitude
};

// Canny at one scale: blur, gradient, non-maximum suppression, hysteresis. `valid` masks the
// pixels allowed to be edges (on the surface, away from its outline and excluded regions).
Edges canny(const Image& shade, const std::vector<unsigned char>& valid, int W, int H, double sigma, double low,
            double high) {
  const Image b = blur(shade, W, H, sigma);
  Image gx(b.size(), 0.f), gy(b.size(), 0.f), mag(b.size(), 0.f);
  for (int y = 1; y + 1 < H; ++y)
    for (int x = 1; x + 1 < W; ++x) {
      const int i = y * W + x;
      gx[i] = 0.5f * (b[i + 1] - b[i - 1]);
      gy[i] = 0.5f * (b[i + W] - b[i - W]);
      // σ·|∇| is scale-normalised: a step edge gives the same value at every scale (÷√2π).
      mag[i] = static_cast<float>(sigma * std::sqrt(2 * kPi)) * std::hypot(gx[i], gy[i]);
    }
  Edges e;
  e.on.assign(b.size(), 0);
  e.strength = mag;
  std::vector<unsigned char> cand(b.size(), 0);
  for (int y = 1; y + 1 < H; ++y)
    for (int x = 1; x + 1 < W; ++x) {
      const int i = y * W + x;
      if (!valid[i] || mag[i] < low) continue;
      const double a = std::atan2(gy[i], gx[i]);
      const int dir = static_cast<int>(std::lround(4 * (a < 0 ? a + kPi : a) / kPi)) % 4;  // 0:x 1:diag 2:y 3:anti
      const int dx[4] = {1, 1, 0, -1}, dy[4] = {0, 1, 1, 1};
      const int j = i + dy[dir] * W + dx[dir], k = i - dy[dir] * W - dx[dir];
      if (mag[i] >= mag[j] && mag[i] > mag[k]) cand[i] = mag[i] >= high ? 2 : 1;
    }
  // Hysteresis: grow from strong pixels through weak ones (8-connected).
  std::vector<int> stack;
  for (int i = 0; i < W * H; ++i)
    if (cand[i] == 2) {
      e.on[i] = 1;
      stack.push_back(i);
    }
  while (!stack.empty()) {
    const int i = stack.back();
    stack.pop_back();
    const int x = i % W, y = i / W;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const int xx = x + dx, yy = y + dy;
        if (xx < 0 || yy < 0 || xx >= W || yy >= H) continue;
        const int j = yy * W + xx;
        if (cand[j] && !e.on[j]) {
          e.on[j] = 1;
          stack.push_back(j);
        }
      }
  }
  return e;
}

// Traces 8-connected edge pixels into chains of pixel indices, from endpoints first.
std::vector<std::vector<int>> trace(std::vector<unsigned char> on, int W, int H) {
  auto neighbours = [&](int i, std::vector<int>& out) {
    out.clear();
    const int x = i % W, y = i / W;
    // 4-neighbours first so a walk prefers straight steps over diagonal shortcuts.
    const int order[8][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}, {1, 1}, {-1, 1}, {1, -1}, {-1, -1}};
    for (const auto& d : order) {
      const int xx = x + d[0], yy = y + d[1];
      if (xx >= 0 && yy >= 0 && xx < W && yy < H && on[yy * W + xx]) out.push_back(yy * W + xx);
    }
  };
  std::vector<std::vector<int>> chains;
  std::vector<int> nb;
  auto walk = [&](int start) {
    std::vector<int> c{start};
    on[start] = 0;
    int cur = start;
    for (;;) {
      neighbours(cur, nb);
      if (nb.empty()) break;
      cur = nb[0];
      on[cur] = 0;
      c.push_back(cur);
    }
    return c;
  };
  for (int pass = 0; pass < 2; ++pass)
    for (int i = 0; i < W * H; ++i) {
      if (!on[i]) continue;
      neighbours(i, nb);
      if (pass == 0 && nb.size() > 1) continue;  // endpoints and isolated pixels first
      std::vector<int> c = walk(i);
      // A chain begun in its middle (pass 1) also runs the other way from its start.
      neighbours(i, nb);
      if (!nb.empty()) {
        std::vector<int> back = walk(nb[0]);
        std::reverse(back.begin(), back.end());
        back.insert(back.end(), c.begin(), c.end());
        c = std::move(back);
      }
      chains.push_back(std::move(c));
    }
  return chains;
}

}  // namespace

std::vector<DetailCandidate> detail_candidates(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                               const DetailOptions& opt) {
  if (opt.scales.empty()) throw InvalidInput("detail_candidates: no scales given");
  if (!(opt.pixel > 0)) throw InvalidInput("detail_candidates: pixel size must be positive");
  std::vector<DetailCandidate> out;
  if (F.rows() == 0) return out;
  Eigen::AlignedBox2d box = opt.box;
  if (box.isEmpty())
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int k = 0; k < 3; ++k) box.extend(V.row(F(f, k)).head<2>().transpose());
  if (std::isfinite(opt.min_y)) box.min().y() = std::max(box.min().y(), opt.min_y);
  if (box.isEmpty()) return out;
  const FrontalImage im = render_frontal(V, F, box, opt.pixel, opt.light, 0.1);
  const int W = im.width, H = im.height;
  // Valid edge pixels: on the surface, at least 2σ_max + 2 pixels from its outline (those
  // edges are the silhouette's), outside the excluded polygons.
  const double smax = *std::max_element(opt.scales.begin(), opt.scales.end());
  const int guard = static_cast<int>(std::ceil(2 * smax)) + 2;
  std::vector<int> dist(W * H, 1 << 20);  // chessboard distance to the background
  for (int i = 0; i < W * H; ++i)
    if (im.face[i] < 0) dist[i] = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      int& d = dist[y * W + x];
      if (x > 0) d = std::min(d, dist[y * W + x - 1] + 1);
      if (y > 0) d = std::min(d, dist[(y - 1) * W + x] + 1);
      if (x > 0 && y > 0) d = std::min(d, dist[(y - 1) * W + x - 1] + 1);
      if (x + 1 < W && y > 0) d = std::min(d, dist[(y - 1) * W + x + 1] + 1);
    }
  for (int y = H - 1; y >= 0; --y)
    for (int x = W - 1; x >= 0; --x) {
      int& d = dist[y * W + x];
      if (x + 1 < W) d = std::min(d, dist[y * W + x + 1] + 1);
      if (y + 1 < H) d = std::min(d, dist[(y + 1) * W + x] + 1);
      if (x + 1 < W && y + 1 < H) d = std::min(d, dist[(y + 1) * W + x + 1] + 1);
      if (x > 0 && y + 1 < H) d = std::min(d, dist[(y + 1) * W + x - 1] + 1);
    }
  std::vector<unsigned char> valid(W * H, 0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const int i = y * W + x;
      if (dist[i] < guard) continue;
      const Eigen::Vector2d q = im.to_portrait(x, y);
      bool ok = true;
      for (const auto& poly : opt.exclude) ok = ok && !near_polygon(q, poly, opt.exclude_margin);
      valid[i] = ok;
    }
  // Finest scale first; a coarser chain mostly on pixels already claimed is a duplicate.
  std::vector<double> scales = opt.scales;
  std::sort(scales.begin(), scales.end());
  std::vector<unsigned char> claimed(W * H, 0);
  double strongest = 0;
  for (double sigma : scales) {
    const Edges e = canny(im.shade, valid, W, H, sigma, opt.low, opt.high);
    const int near = std::max(1, static_cast<int>(std::lround(sigma)));
    for (const std::vector<int>& chain : trace(e.on, W, H)) {
      std::vector<Eigen::Vector2d> pts;
      double strength = 0;
      int dup = 0;
      for (int i : chain) {
        pts.push_back(im.to_portrait(i % W, i / W));
        strength += e.strength[i];
        dup += claimed[i];
      }
      if (chain.size() < 3 || dup > static_cast<int>(chain.size()) / 2) continue;
      for (int i : chain) {
        const int x = i % W, y = i / W;
        for (int dy = -near; dy <= near; ++dy)
          for (int dx = -near; dx <= near; ++dx)
            if (im.inside(x + dx, y + dy)) claimed[im.index(x + dx, y + dy)] = 1;
      }
      // Thin to every second pixel, then smooth away the staircase.
      std::vector<Eigen::Vector2d> thin;
      for (size_t k = 0; k < pts.size(); k += 2) thin.push_back(pts[k]);
      if ((pts.size() - 1) % 2) thin.push_back(pts.back());
      for (int it = 0; it < opt.smoothing; ++it) {
        std::vector<Eigen::Vector2d> q = thin;
        for (size_t k = 1; k + 1 < thin.size(); ++k) q[k] = 0.5 * thin[k] + 0.25 * (thin[k - 1] + thin[k + 1]);
        thin = std::move(q);
      }
      double length = 0;
      for (size_t k = 1; k < thin.size(); ++k) length += (thin[k] - thin[k - 1]).norm();
      if (length < opt.min_length) continue;
      DetailCandidate c;
      c.stroke.points = std::move(thin);
      c.stroke.kind = "detail";
      c.stroke.name = "detail";
      c.length = length;
      c.strength = strength / chain.size();
      c.scale = sigma;
      double d = 0;
      for (const auto& q : c.stroke.points) {
        double best = opt.features.empty() ? 0.0 : std::numeric_limits<double>::infinity();
        for (const auto& f : opt.features) best = std::min(best, (q - f).norm());
        d += best;
      }
      d /= c.stroke.points.size();
      c.closeness = std::exp(-0.5 * d * d / (opt.feature_radius * opt.feature_radius));
      strongest = std::max(strongest, c.strength);
      out.push_back(std::move(c));
    }
  }
  // Importance: geometric mean of a saturating length term and the relative strength, times
  // the closeness to the features (lines far from every feature fade fastest), normalised so
  // the most important line has 1.
  double top = 0;
  for (DetailCandidate& c : out) {
    c.strength = strongest > 0 ? c.strength / strongest : 0;
    const double lt = c.length / (c.length + 2.0);
    c.importance = std::sqrt(lt * c.strength) * c.closeness;
    top = std::max(top, c.importance);
  }
  for (DetailCandidate& c : out) {
    c.importance = top > 0 ? c.importance / top : 0;
    const size_t n = c.stroke.points.size();
    double t = 0, L = std::max(c.length, 1e-12);
    c.stroke.widths.resize(n);
    for (size_t k = 0; k < n; ++k) {
      if (k > 0) t += (c.stroke.points[k] - c.stroke.points[k - 1]).norm();
      const double end = std::sqrt(std::max(0.0, std::sin(kPi * std::min(1.0, t / L))));
      c.stroke.widths[k] = opt.width * (0.3 + 0.7 * c.importance) * (0.2 + 0.8 * end);
    }
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const DetailCandidate& a, const DetailCandidate& b) { return a.importance > b.importance; });
  return out;
}

std::vector<Stroke> detail_strokes(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double level,
                                   const DetailOptions& opt) {
  if (!(level >= 0 && level <= 1)) throw InvalidInput("detail_strokes: level must be in [0, 1]");
  std::vector<Stroke> out;
  if (level == 0) return out;
  for (const DetailCandidate& c : detail_candidates(V, F, opt))
    if (c.importance >= 1 - level) out.push_back(c.stroke);
  return out;
}

}  // namespace mien
