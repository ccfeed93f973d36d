#include "mien/draw/render.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "mien/core/errors.h"
#include "mien/io/file.h"

namespace mien {

Eigen::Vector2d FrontalImage::to_portrait(double x, double y) const {
  return Eigen::Vector2d(box.min().x() + (x + 0.5) * pixel, box.max().y() - (y + 0.5) * pixel);
}

Eigen::Vector2d FrontalImage::to_pixel(const Eigen::Vector2d& p) const {
  return Eigen::Vector2d((p.x() - box.min().x()) / pixel - 0.5, (box.max().y() - p.y()) / pixel - 0.5);
}

Eigen::MatrixXd vertex_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) {
  if (V.cols() != 3 || (F.size() > 0 && F.cols() != 3)) throw InvalidInput("vertex_normals: V and F must have 3 columns");
  if (F.size() > 0 && (F.minCoeff() < 0 || F.maxCoeff() >= V.rows())) throw InvalidInput("vertex_normals: F indexes past V");
  Eigen::MatrixXd N = Eigen::MatrixXd::Zero(V.rows(), 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);  // length = 2·area: area weighting
    for (int k = 0; k < 3; ++k) N.row(F(f, k)) += n.transpose();
  }
  for (Eigen::Index i = 0; i < N.rows(); ++i) {
    const double L = N.row(i).norm();
    if (L > 0) N.row(i) /= L;
  }
  return N;
}

namespace {
// The one z-buffer loop; colour is computed only when `albedo` is given.
FrontalImage rasterise(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::AlignedBox2d& box,
                       double pixel, const Eigen::Vector3d& light, double ambient, const Eigen::MatrixXd* albedo,
                       const Eigen::Vector3d& background) {
  if (!(pixel > 0)) throw InvalidInput("render_frontal: pixel size must be positive");
  if (box.isEmpty()) throw InvalidInput("render_frontal: empty image box");
  const double w = box.sizes().x() / pixel, h = box.sizes().y() / pixel;
  if (w * h > 4.0e7) throw InvalidInput("render_frontal: image of more than 40 M pixels requested");
  const Eigen::MatrixXd N = vertex_normals(V, F);
  const Eigen::Vector3d l = light.normalized();
  FrontalImage im;
  im.box = box;
  im.pixel = pixel;
  im.width = std::max(1, static_cast<int>(std::ceil(w)));
  im.height = std::max(1, static_cast<int>(std::ceil(h)));
  const size_t n = static_cast<size_t>(im.width) * im.height;
  im.depth.assign(n, -std::numeric_limits<float>::infinity());
  im.shade.assign(n, 1.0f);
  im.face.assign(n, -1);
  std::vector<float> col;
  if (albedo) col.assign(n * 3, 0.0f);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Eigen::Vector2d p[3];
    double z[3];
    for (int k = 0; k < 3; ++k) {
      p[k] = im.to_pixel(V.row(F(f, k)).head<2>().transpose());
      z[k] = V(F(f, k), 2);
    }
    const double area = (p[1] - p[0]).x() * (p[2] - p[0]).y() - (p[1] - p[0]).y() * (p[2] - p[0]).x();
    // Seen from +z with y flipped in pixels, a front-facing CCW triangle has negative area here.
    if (std::abs(area) < 1e-12) continue;
    const int x0 = std::max(0, static_cast<int>(std::floor(std::min({p[0].x(), p[1].x(), p[2].x()}))));
    const int x1 = std::min(im.width - 1, static_cast<int>(std::ceil(std::max({p[0].x(), p[1].x(), p[2].x()}))));
    const int y0 = std::max(0, static_cast<int>(std::floor(std::min({p[0].y(), p[1].y(), p[2].y()}))));
    const int y1 = std::min(im.height - 1, static_cast<int>(std::ceil(std::max({p[0].y(), p[1].y(), p[2].y()}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const Eigen::Vector2d q(x, y);
        auto edge = [&](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
          return (b - a).x() * (q - a).y() - (b - a).y() * (q - a).x();
        };
        const double b0 = edge(p[1], p[2]) / area, b1 = edge(p[2], p[0]) / area, b2 = edge(p[0], p[1]) / area;
        if (b0 < 0 || b1 < 0 || b2 < 0) continue;
        const double zz = b0 * z[0] + b1 * z[1] + b2 * z[2];
        const int i = im.index(x, y);
        if (zz <= im.depth[i]) continue;
        im.depth[i] = static_cast<float>(zz);
        im.face[i] = static_cast<int>(f);
        Eigen::Vector3d nn = b0 * N.row(F(f, 0)) + b1 * N.row(F(f, 1)) + b2 * N.row(F(f, 2));
        if (nn.norm() > 0) nn.normalize();
        im.shade[i] = static_cast<float>(ambient + (1 - ambient) * std::max(0.0, nn.dot(l)));
        if (albedo) {
          const Eigen::Vector3d a = b0 * albedo->row(F(f, 0)) + b1 * albedo->row(F(f, 1)) + b2 * albedo->row(F(f, 2));
          for (int c = 0; c < 3; ++c) col[3 * i + c] = static_cast<float>(a[c] * im.shade[i]);
        }
      }
  }
  if (albedo) {
    im.color = RgbImage(im.width, im.height);
    for (size_t i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) {
        const double v = im.face[i] >= 0 ? col[3 * i + c] : background[c];
        im.color.rgb[3 * i + c] = static_cast<std::uint8_t>(std::clamp(static_cast<int>(std::lround(255 * v)), 0, 255));
      }
  }
  return im;
}
}  // namespace

FrontalImage render_frontal(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::AlignedBox2d& box,
                            double pixel, const Eigen::Vector3d& light, double ambient) {
  return rasterise(V, F, box, pixel, light, ambient, nullptr, Eigen::Vector3d::Zero());
}

FrontalImage render_shaded(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXd& albedo,
                           const Eigen::AlignedBox2d& box, double pixel, const Eigen::Vector3d& background,
                           const Eigen::Vector3d& light, double ambient) {
  if (albedo.size() == 0) {
    const Eigen::MatrixXd grey = Eigen::RowVector3d(0.85, 0.72, 0.62).replicate(V.rows(), 1);
    return rasterise(V, F, box, pixel, light, ambient, &grey, background);
  }
  if (albedo.rows() != V.rows() || albedo.cols() != 3)
    throw InvalidInput("render_shaded: albedo must be #V×3 (" + std::to_string(V.rows()) + " rows)");
  return rasterise(V, F, box, pixel, light, ambient, &albedo, background);
}

void write_pgm(const std::string& path, const FrontalImage& image) {
  std::string out = "P5\n" + std::to_string(image.width) + " " + std::to_string(image.height) + "\n255\n";
  for (float s : image.shade) out.push_back(static_cast<char>(std::clamp(static_cast<int>(std::lround(255 * s)), 0, 255)));
  write_file_atomic(path, out);
}

}  // namespace mien
