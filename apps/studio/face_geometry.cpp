#include "face_geometry.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <optional>
#include <string>

#include <meshoptimizer.h>

#include "mien/core/errors.h"
#include "mien/facekit/appearance.h"

namespace mien::studio {

namespace {

// Triangles of the drawn material groups, colouring their vertices; lod_keep gets build_lod's
// flag per triangle (the kit's scleras kept whole, its irises left out).
std::vector<std::array<int, 3>> drawn_triangles(const Mesh& mesh, std::vector<float>& colors, bool any_material,
                                                std::vector<char>& lod_keep) {
  std::vector<std::array<int, 3>> tris;
  const int nf = mesh.num_faces();
  std::vector<Mesh::Group> groups = mesh.groups;
  if (groups.empty()) groups.push_back({"", 0});
  for (size_t g = 0; g < groups.size(); ++g) {
    const int first = groups[g].first_face, last = g + 1 < groups.size() ? groups[g + 1].first_face : nf;
    const std::string& m = groups[g].material;
    // A character's own materials are unknown: skin, unless they are the kit's names.
    const std::optional<Eigen::Vector3f> col = kit_material_color(any_material && !m.starts_with("M_") ? "" : m);
    if (!col || first >= last) continue;
    const Eigen::MatrixXi T = mesh.triangles(first, last);
    const char keep = m.starts_with("M_Sclera") ? 1 : m.starts_with("M_Iris") ? 2 : 0;
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
      tris.push_back({T(t, 0), T(t, 1), T(t, 2)});
      lod_keep.push_back(keep);
      for (int k = 0; k < 3; ++k) std::copy(col->data(), col->data() + 3, colors.begin() + 3 * T(t, k));
    }
  }
  return tris;
}

// The kit's iris sits behind an opaque sclera shell: its iris and pupil painted onto the front of
// each sclera (the export's eye primitives are cut by the same parts). The same for a character
// made from the kit's mesh (its materials keep the kit's names: the ICT head through Blender).
void paint_kit_eyes(const Mesh& mesh, std::vector<float>& colors) {
  const std::vector<EyePart> eye = kit_eye_parts(mesh);
  for (size_t v = 0; v < eye.size(); ++v)
    if (eye[v] != EyePart::White) {
      const Eigen::Vector3f c = eye_part_color(eye[v]);
      std::copy(c.data(), c.data() + 3, colors.begin() + 3 * v);
    }
}

// Adjacency and the moving part, from tris and the vertices expression moves.
void finish(FaceGeometry& g, const std::vector<std::array<int, 3>>& tris, const std::vector<int>& moving_vertices) {
  g.tris.resize(static_cast<Eigen::Index>(tris.size()), 3);
  for (size_t t = 0; t < tris.size(); ++t) g.tris.row(static_cast<Eigen::Index>(t)) << tris[t][0], tris[t][1], tris[t][2];
  const int nv = g.num_vertices;
  g.adj_start.assign(nv + 1, 0);
  for (Eigen::Index t = 0; t < g.tris.rows(); ++t)
    for (int k = 0; k < 3; ++k) ++g.adj_start[g.tris(t, k) + 1];
  for (int v = 0; v < nv; ++v) g.adj_start[v + 1] += g.adj_start[v];
  g.adj_tri.resize(g.adj_start.back());
  std::vector<int> fill(g.adj_start.begin(), g.adj_start.end() - 1);
  for (Eigen::Index t = 0; t < g.tris.rows(); ++t)
    for (int k = 0; k < 3; ++k) g.adj_tri[fill[g.tris(t, k)]++] = static_cast<int>(t);
  std::vector<char> moving(nv, 0), vert_mark(nv, 0);
  for (int v : moving_vertices)
    if (v >= 0 && v < nv) moving[v] = 1;
  g.moving_tris.clear();
  g.affected_verts.clear();
  for (Eigen::Index t = 0; t < g.tris.rows(); ++t)
    if (moving[g.tris(t, 0)] || moving[g.tris(t, 1)] || moving[g.tris(t, 2)]) {
      g.moving_tris.push_back(static_cast<int>(t));
      for (int k = 0; k < 3; ++k) vert_mark[g.tris(t, k)] = 1;
    }
  for (int v = 0; v < nv; ++v)
    if (vert_mark[v]) g.affected_verts.push_back(v);
}

}  // namespace

FaceGeometry FaceGeometry::of_kit(const FaceKit& kit, const Layout& markers, double lod_ratio) {
  FaceGeometry g;
  const Mesh& mesh = kit.neutral();
  g.num_vertices = kit.num_vertices();
  g.colors.assign(3 * g.num_vertices, 0.8f);
  std::vector<char> lod_keep;
  const std::vector<std::array<int, 3>> tris = drawn_triangles(mesh, g.colors, false, lod_keep);
  paint_kit_eyes(mesh, g.colors);
  finish(g, tris, kit.moving_vertices());
  for (const auto& p : markers.points) g.marker_ids.push_back(static_cast<unsigned>(p.vertex));
  g.cull = true;
  g.build_lod(mesh.V, lod_ratio, lod_keep);
  return g;
}

FaceGeometry FaceGeometry::of_rig(const FaceRig& rig, double lod_ratio) {
  FaceGeometry g;
  g.num_vertices = rig.num_vertices();
  g.colors.assign(3 * g.num_vertices, 0.8f);
  std::vector<char> lod_keep;
  const std::vector<std::array<int, 3>> tris = drawn_triangles(rig.mesh, g.colors, true, lod_keep);
  paint_kit_eyes(rig.mesh, g.colors);
  finish(g, tris, rig.expressions ? rig.expressions->active() : std::vector<int>{});
  for (const MeshPoint& m : rig.markers) g.marker_ids.push_back(static_cast<unsigned>(m.nearest_vertex()));
  g.cull = false;
  g.build_lod(rig.mesh.V, lod_ratio, lod_keep);
  return g;
}

void FaceGeometry::build_lod(const Eigen::MatrixXd& V, double ratio, const std::vector<char>& keep) {
  lods.clear();
  lod_verts.clear();
  area_cm2 = 0;
  if (V.rows() != num_vertices || V.cols() != 3)
    throw InvalidInput("build_lod: the rest shape has " + std::to_string(V.rows()) + " vertices, the geometry " +
                       std::to_string(num_vertices));
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    const Eigen::Vector3d a = V.row(tris(t, 0)), b = V.row(tris(t, 1)), c = V.row(tris(t, 2));
    area_cm2 += 0.5 * (b - a).cross(c - a).norm();
  }
  if (!(ratio < 1) || tris.rows() == 0) return;
  if (!keep.empty() && keep.size() != static_cast<size_t>(tris.rows()))
    throw InvalidInput("build_lod: one flag per triangle");
  const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> P = V.cast<float>();
  std::vector<unsigned> simplify, whole;
  for (Eigen::Index t = 0; t < tris.rows(); ++t) {
    const char k = keep.empty() ? 0 : keep[t];
    if (k == 2) continue;
    for (int c = 0; c < 3; ++c) (k == 1 ? whole : simplify).push_back(static_cast<unsigned>(tris(t, c)));
  }
  // Each level from the level before (its collapses already made): the error bound (relative to
  // the mesh's extent) is loose so that the triangle count decides; meshoptimizer collapses the
  // edges of least quadric error first and keeps borders (the lips' slit, the eyes' openings) on
  // themselves.
  std::vector<unsigned> from = simplify;
  for (double r = ratio;; r *= kLodStep) {
    std::vector<unsigned> out(from.size());
    const size_t target = 3 * static_cast<size_t>(std::max(1.0, r * static_cast<double>(simplify.size() / 3)));
    out.resize(meshopt_simplify(out.data(), from.data(), from.size(), P.data(), P.rows(), 3 * sizeof(float), target,
                                0.05f, 0, nullptr));
    if (out.size() >= from.size() && !lods.empty()) break;  // nothing more to collapse
    from = out;
    out.insert(out.end(), whole.begin(), whole.end());
    // Triangle order for the vertex cache: llvmpipe shades each chunk's distinct vertices.
    meshopt_optimizeVertexCache(out.data(), out.data(), out.size(), num_vertices);
    Tris T(static_cast<Eigen::Index>(out.size() / 3), 3);
    std::copy(out.begin(), out.end(), T.data());
    lods.push_back(std::move(T));
    if (static_cast<double>(lods.back().rows()) * kLodStep < kLodMinTriangles) break;
  }
  for (const Tris& T : lods) {
    std::vector<char> used(num_vertices, 0);
    for (Eigen::Index i = 0; i < T.size(); ++i) used[T.data()[i]] = 1;
    lod_verts.emplace_back();
    for (int v = 0; v < num_vertices; ++v)
      if (used[v]) lod_verts.back().push_back(v);
  }
}

void FaceGeometry::update(std::vector<float>& buf, Eigen::MatrixXf& tri_normal, const Eigen::MatrixXd& V,
                          bool full) const {
  if (V.rows() != num_vertices || V.cols() != 3)
    throw InvalidInput("renderer: a face has " + std::to_string(V.rows()) + " vertices, its geometry " +
                       std::to_string(num_vertices));
  if (full || buf.size() != 6 * static_cast<size_t>(num_vertices) || tri_normal.rows() != tris.rows()) {
    full = true;
    buf.assign(6 * static_cast<size_t>(num_vertices), 0.0f);
    tri_normal.resize(tris.rows(), 3);
  }
  float* b = buf.data();
  auto tri_n = [&](int t) {
    const int a = tris(t, 0), c = tris(t, 1), d = tris(t, 2);
    const Eigen::Vector3f pa(b + 6 * a), pc(b + 6 * c), pd(b + 6 * d);
    tri_normal.row(t) = (pc - pa).cross(pd - pa).transpose();
  };
  auto vertex_n = [&](int v) {
    Eigen::Vector3f n = Eigen::Vector3f::Zero();
    for (int k = adj_start[v]; k < adj_start[v + 1]; ++k) n += tri_normal.row(adj_tri[k]).transpose();
    const float len = n.norm();
    if (len > 0) n /= len;
    b[6 * v + 3] = n.x(), b[6 * v + 4] = n.y(), b[6 * v + 5] = n.z();
  };
  if (full) {
    for (int v = 0; v < num_vertices; ++v)
      for (int k = 0; k < 3; ++k) b[6 * v + k] = static_cast<float>(V(v, k));
    for (Eigen::Index t = 0; t < tris.rows(); ++t) tri_n(static_cast<int>(t));
    for (int v = 0; v < num_vertices; ++v) vertex_n(v);
  } else {  // only what expression can move
    for (int v : affected_verts)
      for (int k = 0; k < 3; ++k) b[6 * v + k] = static_cast<float>(V(v, k));
    for (int t : moving_tris) tri_n(t);
    for (int v : affected_verts) vertex_n(v);
  }
}

void FaceGeometry::update_lod(std::vector<float>& buf, const Eigen::MatrixXd& V, int level) const {
  if (V.rows() != num_vertices || V.cols() != 3)
    throw InvalidInput("renderer: a face has " + std::to_string(V.rows()) + " vertices, its geometry " +
                       std::to_string(num_vertices));
  if (buf.size() != 6 * static_cast<size_t>(num_vertices))
    throw InvalidInput("update_lod: the buffer does not hold a full update of this face");
  const Tris& T = lods.at(static_cast<size_t>(level));
  float* b = buf.data();
  for (int v : affected_verts)
    for (int k = 0; k < 3; ++k) b[6 * v + k] = static_cast<float>(V(v, k));
  for (int v : lod_verts[level]) b[6 * v + 3] = b[6 * v + 4] = b[6 * v + 5] = 0;
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const Eigen::Vector3f pa(b + 6 * T(t, 0)), pb(b + 6 * T(t, 1)), pc(b + 6 * T(t, 2));
    const Eigen::Vector3f n = (pb - pa).cross(pc - pa);
    for (int k = 0; k < 3; ++k) Eigen::Map<Eigen::Vector3f>(b + 6 * T(t, k) + 3) += n;
  }
  for (int v : lod_verts[level]) {
    Eigen::Map<Eigen::Vector3f> n(b + 6 * v + 3);
    if (const float len = n.norm(); len > 0) n /= len;
  }
}

namespace {

// The triangles of T whose normal (normal(t), unnormalised) does not face away from the eye by
// more than ~3° (sin 3° ≈ 0.05): what is that close to edge-on is left to GL's own culling.
template <class Normal>
void facing(const FaceGeometry::Tris& T, const float* b, const Eigen::Vector3f& eye, Normal&& normal,
            std::vector<unsigned>& out) {
  out.clear();
  out.reserve(T.size());
  for (Eigen::Index t = 0; t < T.rows(); ++t) {
    const Eigen::Vector3f to_eye = eye - Eigen::Vector3f(b + 6 * T(t, 0));
    const Eigen::Vector3f n = normal(t);
    if (n.dot(to_eye) > -0.05f * n.norm() * to_eye.norm())
      for (int k = 0; k < 3; ++k) out.push_back(static_cast<unsigned>(T(t, k)));
  }
}

}  // namespace

void FaceGeometry::front_facing(const std::vector<float>& buf, const Eigen::MatrixXf& tri_normal,
                                const Eigen::Vector3f& eye, std::vector<unsigned>& out) const {
  facing(tris, buf.data(), eye, [&](Eigen::Index t) -> Eigen::Vector3f { return tri_normal.row(t).transpose(); }, out);
}

int FaceGeometry::lod_for(double px_per_cm) const {
  if (lods.empty()) return -1;
  int best = 0;
  for (size_t l = 1; l < lods.size(); ++l)
    if (area_cm2 / static_cast<double>(lods[l].rows()) * px_per_cm * px_per_cm <= kLodMaxTrianglePx2) best = static_cast<int>(l);
  return best;
}

void FaceGeometry::lod_front_facing(const std::vector<float>& buf, const Eigen::Vector3f& eye, int level,
                                    std::vector<unsigned>& out) const {
  const float* b = buf.data();
  const Tris& T = lods.at(static_cast<size_t>(level));
  facing(T, b, eye, [&](Eigen::Index t) -> Eigen::Vector3f {
    const Eigen::Vector3f pa(b + 6 * T(t, 0)), pb(b + 6 * T(t, 1)), pc(b + 6 * T(t, 2));
    return (pb - pa).cross(pc - pa);
  }, out);
}

}  // namespace mien::studio
