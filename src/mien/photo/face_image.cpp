#include "mien/photo/face_image.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "mien/core/errors.h"

namespace mien {

namespace {
// Even-odd point-in-polygon test in 2D.
bool inside(const std::vector<Eigen::Vector2d>& poly, const Eigen::Vector2d& p) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Eigen::Vector2d& a = poly[i];
    const Eigen::Vector2d& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      in = !in;
  }
  return in;
}
}  // namespace

Eigen::MatrixXd kit_albedo(const FaceKit& kit, const Layout& portrait, bool clean_edges) {
  const Eigen::MatrixXd& V = kit.neutral().V;
  const Eigen::RowVector3d skin(0.86, 0.70, 0.58), brow(0.22, 0.15, 0.10), lip(0.62, 0.30, 0.30),
      dark(0.12, 0.06, 0.06), sclera(0.92, 0.90, 0.88), iris(0.30, 0.22, 0.15), pupil(0.03, 0.03, 0.03),
      teeth(0.90, 0.88, 0.80), lash(0.12, 0.08, 0.07);
  Eigen::MatrixXd A = skin.replicate(V.rows(), 1);

  std::map<std::string, std::vector<Eigen::Vector2d>> curves;  // closed curves, frontal projection
  for (const LayoutPoint& p : portrait.points) {
    if (p.vertex < 0 || p.vertex >= V.rows()) throw InvalidInput("kit_albedo: portrait layout vertex out of range");
    if (p.closed) curves[p.curve].push_back(V.row(p.vertex).head<2>().transpose());
  }
  const int nface = std::min<int>(kit.face_region_size(), static_cast<int>(V.rows()));
  const double zmin = V.topRows(nface).col(2).maxCoeff() - 6.0;  // the front of the face only
  // Each face vertex's part: 0 skin, 1 brow, 2 lip, 3 the inner lips' dark (inside lip_outer).
  std::vector<int> part(static_cast<size_t>(nface), 0);
  for (int v = 0; v < nface; ++v) {
    if (V(v, 2) < zmin) continue;
    const Eigen::Vector2d q = V.row(v).head<2>().transpose();
    int& k = part[static_cast<size_t>(v)];
    for (const char* name : {"brow_left", "brow_right"})
      if (curves.count(name) && inside(curves[name], q)) k = 1;
    if (curves.count("lip_outer") && inside(curves["lip_outer"], q)) k = 2;
    if (curves.count("lip_inner") && inside(curves["lip_inner"], q)) k = 3;
  }
  if (clean_edges) {
    // The curves' own vertices lie on the polygons' edges, where the inside test goes either way,
    // and per-vertex colour spreads a lone vertex over its fan: the right mouth corner (5708) and a
    // lower-lip point (5841) came out lip among skin, a red spike that a smile drew out below the
    // corner, on the right side only. So a part holds only where the vertex's mirror image (the kit's
    // neutral is exactly symmetric) is in it too, and a brow or lip vertex with fewer than half its
    // neighbours in that part (the mouth's dark counts as lip; a brow vertex, a quarter) goes back to skin.
    std::map<std::array<long, 3>, int> at;
    auto key = [](double x, double y, double z) {
      return std::array<long, 3>{std::lround(x * 1e4), std::lround(y * 1e4), std::lround(z * 1e4)};
    };
    for (int v = 0; v < nface; ++v) at[key(V(v, 0), V(v, 1), V(v, 2))] = v;
    std::vector<int> mirror(static_cast<size_t>(nface), -1);  // each vertex's exact mirror image, -1: none
    for (int v = 0; v < nface; ++v)
      if (const auto m = at.find(key(-V(v, 0), V(v, 1), V(v, 2))); m != at.end()) mirror[static_cast<size_t>(v)] = m->second;
    // A part holds where it holds at the vertex's mirror too.
    auto symmetric = [&](const std::vector<int>& k, int v) {
      const int m = mirror[static_cast<size_t>(v)];
      return m < 0 ? k[static_cast<size_t>(v)] : std::min(k[static_cast<size_t>(v)], k[static_cast<size_t>(m)]);
    };
    std::vector<int> sym(static_cast<size_t>(nface));
    for (int v = 0; v < nface; ++v) sym[static_cast<size_t>(v)] = symmetric(part, v);
    std::vector<std::vector<int>> nbr(static_cast<size_t>(nface));
    const Eigen::MatrixXi T = kit.neutral().triangles();
    for (Eigen::Index t = 0; t < T.rows(); ++t)
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          if (a != b && T(t, a) < nface && T(t, b) < nface) nbr[static_cast<size_t>(T(t, a))].push_back(T(t, b));
    auto group = [](int k) { return k == 3 ? 2 : k; };
    for (bool changed = true; changed;) {  // until none is left alone (each pass only removes)
      changed = false;
      for (int v = 0; v < nface; ++v) {
        const int k = sym[static_cast<size_t>(v)];
        int same = 0, all = 0;
        for (int u : nbr[static_cast<size_t>(v)]) same += group(sym[static_cast<size_t>(u)]) == group(k), ++all;
        // The brows are a strip one or two vertices wide: a brow vertex is lone with under a quarter.
        part[static_cast<size_t>(v)] = (k == 2 && 2 * same < all) || (k == 1 && 4 * same < all) ? 0 : k;
      }
      for (int v = 0; v < nface; ++v) {  // and symmetric again, whatever the mesh's triangulation
        const int k = symmetric(part, v);
        changed = changed || k != sym[static_cast<size_t>(v)];
        sym[static_cast<size_t>(v)] = k;
      }
    }
    part = sym;
  }
  const Eigen::RowVector3d colour[4] = {skin, brow, lip, dark};
  for (int v = 0; v < nface; ++v) A.row(v) = colour[part[static_cast<size_t>(v)]];
  // The lash line: a thin dark band along each lid margin (the portrait's eye curves lie on
  // it). Drawn on the lids rather than by ICT's lash shells, which a frontal view stacks into a
  // black bar as thick as the open eye once the lids meet; a real shut eye shows a thin line.
  std::map<std::string, std::vector<Eigen::Vector3d>> lids;
  for (const LayoutPoint& p : portrait.points)
    if (p.closed && p.curve.rfind("eye_", 0) == 0) lids[p.curve].push_back(V.row(p.vertex).transpose());
  constexpr double kLashLine = 0.12;  // cm either side of the margin
  for (int v = 0; v < nface; ++v) {
    const Eigen::Vector3d q = V.row(v).transpose();
    for (const auto& [name, c] : lids)
      for (size_t i = 0; i < c.size(); ++i) {
        const Eigen::Vector3d a = c[i], d = c[(i + 1) % c.size()] - a;
        const double t = std::clamp((q - a).dot(d) / std::max(d.squaredNorm(), 1e-12), 0.0, 1.0);
        if ((a + t * d - q).norm() < kLashLine) A.row(v) = lash;
      }
  }
  if (V.rows() == 26719) {  // ICT-FaceKit parts (upstream README's vertex ranges)
    A.middleRows(11248, 13294 - 11248).rowwise() = dark;                       // mouth socket
    A.middleRows(14062, 17039 - 14062).rowwise() = Eigen::RowVector3d(0.55, 0.25, 0.25);  // gums, tongue
    A.middleRows(17039, 21451 - 17039).rowwise() = teeth;
    // Eyeballs: each half (by x sign) gets sclera, an iris disc and a pupil around +z.
    for (int side : {-1, 1}) {
      Eigen::RowVector3d c = Eigen::RowVector3d::Zero();
      int n = 0;
      for (int v = 21451; v < 24591; ++v)
        if ((V(v, 0) > 0) == (side > 0)) {
          c += V.row(v);
          ++n;
        }
      if (n == 0) continue;
      c /= n;
      for (int v = 21451; v < 24591; ++v) {
        if ((V(v, 0) > 0) != (side > 0)) continue;
        const Eigen::RowVector3d d = (V.row(v) - c).normalized();
        A.row(v) = d.z() > 0.985 ? pupil : d.z() > 0.92 ? iris : sclera;
      }
    }
  }
  return A;
}

Eigen::MatrixXi kit_render_triangles(const FaceKit& kit) {
  const Eigen::MatrixXi T = kit.neutral().triangles();
  if (kit.num_vertices() != 26719) return T;
  Eigen::MatrixXi out(T.rows(), 3);
  Eigen::Index n = 0;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const int v = T(t, 0);
    if (v >= 24591) continue;  // the shells, then the lashes (drawn as a line by kit_albedo)
    out.row(n++) = T.row(t);
  }
  out.conservativeResize(n, 3);
  return out;
}

Eigen::MatrixXd ImageCamera::project(const Eigen::MatrixXd& P) const {
  Eigen::MatrixXd out(P.rows(), 2);
  for (Eigen::Index i = 0; i < P.rows(); ++i) {
    const Eigen::Vector3d c = R * P.row(i).transpose();
    out(i, 0) = offset.x() + scale * c.x();
    out(i, 1) = offset.y() - scale * c.y();
  }
  return out;
}

FaceRender render_face(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXd& albedo, int width,
                       int height, const Eigen::Matrix3d& R, int face_region, double fill, const Eigen::Vector3d& light) {
  if (width < 16 || height < 16) throw InvalidInput("render_face: image smaller than 16×16");
  if (face_region <= 0 || face_region > V.rows()) face_region = static_cast<int>(V.rows());
  const Eigen::MatrixXd C = V * R.transpose();  // camera-space vertices
  // Frame the whole face region (forehead to neck).
  Eigen::AlignedBox2d face;
  for (int v = 0; v < face_region; ++v) face.extend(C.row(v).head<2>().transpose());
  FaceRender out;
  out.camera.R = R;
  out.camera.scale = fill * height / std::max(face.sizes().y(), 1e-9);
  const double pixel = 1.0 / out.camera.scale;
  const Eigen::Vector2d centre = face.center();
  const Eigen::AlignedBox2d box(centre - Eigen::Vector2d(width, height) * pixel / 2,
                                centre + Eigen::Vector2d(width, height) * pixel / 2);
  FrontalImage im = render_shaded(C, F, albedo, box, pixel, Eigen::Vector3d(0.35, 0.40, 0.45), light);
  // render_shaded's pixel (x, y) centre is box.min.x + (x+0.5)·pixel, box.max.y − (y+0.5)·pixel.
  out.camera.offset = Eigen::Vector2d(-box.min().x() / pixel - 0.5, box.max().y() / pixel - 0.5);
  out.image = RgbImage(width, height);  // ceil() may have added a pixel: crop to the size asked
  out.triangle.assign(static_cast<size_t>(width) * height, -1);
  for (int y = 0; y < std::min(height, im.height); ++y)
    for (int x = 0; x < std::min(width, im.width); ++x) {
      std::copy_n(im.color.at(x, y), 3, out.image.at(x, y));
      out.triangle[static_cast<size_t>(y) * width + x] = im.face[im.index(x, y)];
    }
  return out;
}

}  // namespace mien
