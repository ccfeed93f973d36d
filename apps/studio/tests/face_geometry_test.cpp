// FaceGeometry::front_facing: what the renderer hands to GL when it culls back faces must hold
// every triangle GL's own culling keeps, or pixels would go missing. FaceGeometry::lods: the
// decimated head drawn while the view moves is the same surface, and follows the deformation.
#include <gtest/gtest.h>

#include <array>
#include <map>
#include <set>

#include "app_state.h"
#include "face_geometry.h"
#include "mien/anim/export.h"
#include "mien/core/errors.h"
#include "mien/facekit/appearance.h"
#include "mien/fit/surface.h"
#include "studio_fixture.h"

using namespace mien;
using namespace mien::studio;
using mien::studio::testing::Fixture;

namespace {

// For four views: every triangle of T that GL's culling keeps (counter-clockwise in normalised
// device coordinates) is in what `select` hands over, and the back is left out.
template <class Select>
void check_front_facing(const FaceGeometry& g, const std::vector<float>& buf, const FaceGeometry::Tris& T,
                        Select&& select) {
  for (const auto& [yaw, pitch] : {std::pair{0.0f, 0.0f}, {0.9f, 0.2f}, {3.1f, -0.4f}, {-1.6f, 1.2f}}) {
    Camera cam;
    cam.target = Eigen::Vector3f(0, 0, 0);
    for (int v = 0; v < g.num_vertices; ++v) cam.target += Eigen::Vector3f(buf.data() + 6 * v) / float(g.num_vertices);
    cam.yaw = yaw, cam.pitch = pitch, cam.distance = 60;
    const Eigen::Matrix4f M = camera_matrix(cam, 0.8f);
    const Eigen::Vector3f eye = camera_eye(cam);
    std::vector<unsigned> out;
    select(eye, out);
    ASSERT_EQ(out.size() % 3, 0u);
    std::set<std::array<unsigned, 3>> kept;
    for (size_t i = 0; i < out.size(); i += 3) kept.insert({out[i], out[i + 1], out[i + 2]});
    long gl_front = 0, missing = 0;
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
      Eigen::Vector2f p[3];
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector4f c = M * Eigen::Vector3f(buf.data() + 6 * T(t, k)).homogeneous();
        p[k] = c.head<2>() / c.w();
      }
      const Eigen::Vector2f a = p[1] - p[0], b = p[2] - p[0];
      if (a.x() * b.y() - a.y() * b.x() <= 0) continue;
      ++gl_front;
      const std::array<unsigned, 3> tri{unsigned(T(t, 0)), unsigned(T(t, 1)), unsigned(T(t, 2))};
      missing += !kept.count(tri);
    }
    EXPECT_EQ(missing, 0) << "yaw " << yaw << " pitch " << pitch;
    // And it does leave out the back: far fewer than all, not many more than GL draws.
    EXPECT_LT(kept.size(), 0.8 * T.rows()) << "yaw " << yaw;
    EXPECT_LT(kept.size(), 1.1 * gl_front) << "yaw " << yaw;
  }
}

// The largest ratio, over T's edges, of the path between its two ends along E's edges (the full
// mesh's) to its straight length, in the shape R: near 1 where T follows the surface, large for an
// edge that jumps across an opening (the lips' slit, an eyelid's) to a vertex near in space only.
double worst_detour(const FaceGeometry::Tris& T, const FaceGeometry::Tris& E, const Eigen::MatrixXd& R) {
  std::vector<std::vector<int>> nb(R.rows());
  for (Eigen::Index t = 0; t < E.rows(); ++t)
    for (int k = 0; k < 3; ++k) nb[E(t, k)].push_back(E(t, (k + 1) % 3)), nb[E(t, (k + 1) % 3)].push_back(E(t, k));
  std::set<std::pair<int, int>> edges;
  for (Eigen::Index t = 0; t < T.rows(); ++t)
    for (int k = 0; k < 3; ++k) edges.insert(std::minmax(T(t, k), T(t, (k + 1) % 3)));
  double worst = 0;
  std::map<int, double> dist;
  for (const auto& [a, b] : edges) {
    const double len = (R.row(a) - R.row(b)).norm(), limit = 4 * len + 0.05;
    // Dijkstra from a, no further than limit (a longer detour counts as the limit).
    dist.clear();
    std::set<std::pair<double, int>> open{{0.0, a}};
    dist[a] = 0;
    double found = limit;
    while (!open.empty()) {
      const auto [d, v] = *open.begin();
      open.erase(open.begin());
      if (v == b) { found = d; break; }
      for (int u : nb[v]) {
        const double du = d + (R.row(v) - R.row(u)).norm();
        if (du > limit) continue;
        auto it = dist.find(u);
        if (it != dist.end() && it->second <= du) continue;
        if (it != dist.end()) open.erase({it->second, u});
        dist[u] = du;
        open.insert({du, u});
      }
    }
    if (len > 1e-9) worst = std::max(worst, found / len);
  }
  return worst;
}

}  // namespace

TEST(FaceGeometry, FrontFacingHoldsEveryTriangleGlKeeps) {
  const Fixture& fx = Fixture::get();
  const FaceGeometry g = FaceGeometry::of_kit(fx.kit, fx.db.marker_layout);
  std::vector<float> buf;
  Eigen::MatrixXf tn;
  g.update(buf, tn, fx.kit.neutral().V, true);
  check_front_facing(g, buf, g.tris, [&](const Eigen::Vector3f& eye, std::vector<unsigned>& out) {
    g.front_facing(buf, tn, eye, out);
  });
}

TEST(FaceGeometry, TheDecimatedHeadIsTheSameSurfaceAndFollowsTheDeformation) {
  const Fixture& fx = Fixture::get();
  const FaceGeometry full = FaceGeometry::of_kit(fx.kit, fx.db.marker_layout);
  EXPECT_EQ(full.lods.size(), 0u) << "no decimated head unless asked for";
  const FaceGeometry g = FaceGeometry::of_kit(fx.kit, fx.db.marker_layout, 0.25);
  ASSERT_FALSE(g.lods.empty());
  EXPECT_EQ(g.tris, full.tris) << "the full mesh is unchanged";
  std::printf("decimated head: %ld of %ld triangles\n", long(g.lods[0].rows()), long(g.tris.rows()));
  // About a quarter of the triangles (the scleras kept whole, the hidden irises left out).
  EXPECT_LT(g.lods[0].rows(), 0.35 * g.tris.rows());
  EXPECT_GT(g.lods[0].rows(), 0.15 * g.tris.rows());
  // Its vertices are the mesh's own (lod_verts: exactly those it uses).
  std::set<int> used;
  for (Eigen::Index i = 0; i < g.lods[0].size(); ++i) {
    ASSERT_GE(g.lods[0].data()[i], 0);
    ASSERT_LT(g.lods[0].data()[i], g.num_vertices);
    used.insert(g.lods[0].data()[i]);
  }
  EXPECT_EQ(std::vector<int>(used.begin(), used.end()), g.lod_verts[0]);
  // The scleras whole (their painted irises), the irises gone: by the triangles' vertex colours.
  std::set<std::array<int, 3>> lod;
  for (Eigen::Index t = 0; t < g.lods[0].rows(); ++t) {
    std::array<int, 3> tri{g.lods[0](t, 0), g.lods[0](t, 1), g.lods[0](t, 2)};
    std::rotate(tri.begin(), std::min_element(tri.begin(), tri.end()), tri.end());
    lod.insert(tri);
  }
  const Mesh& mesh = fx.kit.neutral();
  long sclera = 0, sclera_kept = 0, iris_kept = 0;
  for (size_t gi = 0; gi < mesh.groups.size(); ++gi) {
    const std::string& m = mesh.groups[gi].material;
    if (!m.starts_with("M_Sclera") && !m.starts_with("M_Iris")) continue;
    const int last = gi + 1 < mesh.groups.size() ? mesh.groups[gi + 1].first_face : mesh.num_faces();
    const Eigen::MatrixXi T = mesh.triangles(mesh.groups[gi].first_face, last);
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
      std::array<int, 3> tri{T(t, 0), T(t, 1), T(t, 2)};
      std::rotate(tri.begin(), std::min_element(tri.begin(), tri.end()), tri.end());
      const bool kept = lod.count(tri) > 0;
      if (m.starts_with("M_Sclera")) ++sclera, sclera_kept += kept;
      else iris_kept += kept;
    }
  }
  EXPECT_GT(sclera, 0);
  EXPECT_EQ(sclera_kept, sclera);
  EXPECT_EQ(iris_kept, 0);

  // The same surface: every decimated triangle's centre lies near the full mesh, at rest and posed.
  Eigen::VectorXd w = Eigen::VectorXd::Zero(fx.kit.num_expressions());
  for (const char* name : {"jawOpen", "mouthSmile_L", "eyeBlink_R"}) {
    const int e = fx.kit.expression_index(name);
    ASSERT_GE(e, 0) << name;
    w(e) = 1.0;
  }
  const Eigen::MatrixXd& R = mesh.V;
  const Eigen::MatrixXd P = fx.kit.pose(R, w);
  // (The search over the drawn triangles' own vertices: the lashes and shells are not drawn.)
  std::vector<int> drawn_row(g.num_vertices, -1), drawn;
  for (Eigen::Index i = 0; i < g.tris.size(); ++i)
    if (int& r = drawn_row[g.tris.data()[i]]; r < 0) r = static_cast<int>(drawn.size()), drawn.push_back(g.tris.data()[i]);
  Eigen::MatrixXi F(g.tris.rows(), 3);
  for (Eigen::Index t = 0; t < g.tris.rows(); ++t)
    for (int k = 0; k < 3; ++k) F(t, k) = drawn_row[g.tris(t, k)];
  std::vector<float> buf;
  Eigen::MatrixXf tn;
  g.update(buf, tn, P, true);
  ASSERT_GE(g.lods.size(), 2u) << "a coarser level for heads small on screen";
  for (size_t l = 0; l < g.lods.size(); ++l) {
    const FaceGeometry::Tris& T = g.lods[l];
    std::printf("level %zu: %ld triangles\n", l, long(T.rows()));
    if (l > 0) {
      EXPECT_LT(T.rows(), g.lods[l - 1].rows()) << "each level coarser than the one before";
    }
    for (const Eigen::MatrixXd* V : {&R, &P}) {
      Eigen::MatrixXd D(drawn.size(), 3);
      for (size_t i = 0; i < drawn.size(); ++i) D.row(static_cast<Eigen::Index>(i)) = V->row(drawn[i]);
      const SurfaceSearch surface(D, F);
      double worst = 0, sum = 0;
      for (Eigen::Index t = 0; t < T.rows(); ++t) {
        const Eigen::Vector3d c = (V->row(T(t, 0)) + V->row(T(t, 1)) + V->row(T(t, 2))) / 3;
        const double d = surface.query(c).distance;
        worst = std::max(worst, d), sum += d;
      }
      std::printf("  %s: decimated triangles' centres to the full mesh: mean %.4f cm, max %.4f cm\n",
                  V == &R ? "at rest" : "posed", sum / T.rows(), worst);
      // (The head is ~25 cm across; the largest gaps are on the flat back of the head.)
      EXPECT_LT(sum / T.rows(), l == 0 ? 0.03 : 0.06) << (V == &R ? "at rest" : "posed") << " level " << l;
      EXPECT_LT(worst, l == 0 ? 0.3 : 0.6) << (V == &R ? "at rest" : "posed") << " level " << l;
    }
    // It follows the surface, so it follows the deformation: its edges run along the full mesh
    // (no jump across the lips' slit or an eyelid's opening, which would tear open as the jaw opens).
    const double detour = worst_detour(T, g.tris, R);
    std::printf("  largest detour of a decimated edge along the full mesh: %.3f× its length\n", detour);
    EXPECT_LT(detour, 3.5) << "level " << l;
    // What the renderer hands to GL of it when culling: every triangle GL keeps.
    check_front_facing(g, buf, T, [&](const Eigen::Vector3f& eye, std::vector<unsigned>& out) {
      g.lod_front_facing(buf, eye, static_cast<int>(l), out);
    });
  }
}

TEST(FaceGeometry, AHeadSmallerOnScreenGetsACoarserLevel) {
  const Fixture& fx = Fixture::get();
  const FaceGeometry g = FaceGeometry::of_kit(fx.kit, fx.db.marker_layout, 0.25);
  ASSERT_GE(g.lods.size(), 2u);
  EXPECT_EQ(FaceGeometry::of_kit(fx.kit, fx.db.marker_layout).lod_for(10), -1) << "no levels, none chosen";
  int last = 0;
  for (double px_per_cm = 100; px_per_cm > 0.1; px_per_cm *= 0.9) {
    const int l = g.lod_for(px_per_cm);
    ASSERT_GE(l, last) << "smaller on screen, never finer: " << px_per_cm;
    // The level's mean triangle on screen is within the bound, or it is the finest.
    if (l > 0) {
      EXPECT_LE(g.area_cm2 / g.lods[l].rows() * px_per_cm * px_per_cm, FaceGeometry::kLodMaxTrianglePx2);
    }
    // And the next coarser one is not.
    if (l + 1 < static_cast<int>(g.lods.size())) {
      EXPECT_GT(g.area_cm2 / g.lods[l + 1].rows() * px_per_cm * px_per_cm, FaceGeometry::kLodMaxTrianglePx2);
    }
    last = l;
  }
  EXPECT_EQ(g.lod_for(100), 0);
  EXPECT_EQ(last, static_cast<int>(g.lods.size()) - 1);
}

TEST(FaceGeometry, EachLevelsNormalsAreItsOwnTrianglesAreaWeighted) {
  const Fixture& fx = Fixture::get();
  const FaceGeometry g = FaceGeometry::of_kit(fx.kit, fx.db.marker_layout, 0.25);
  Eigen::VectorXd w = Eigen::VectorXd::Zero(fx.kit.num_expressions());
  w(fx.kit.expression_index("jawOpen")) = 0.7;
  w(fx.kit.expression_index("mouthSmile_L")) = 0.5;
  const Eigen::MatrixXd& R = fx.kit.neutral().V;
  const Eigen::MatrixXd P = fx.kit.pose(R, w);
  std::vector<float> at_rest, full, lod;
  Eigen::MatrixXf tn;
  g.update(at_rest, tn, R, true);
  full = at_rest;
  g.update(full, tn, P, false);  // what the full mesh is drawn with after the same pose change
  for (size_t l = 0; l < g.lods.size(); ++l) {
    lod = at_rest;  // a full update of the rest shape, then the level's update to the pose
    g.update_lod(lod, P, static_cast<int>(l));
    // Positions: every vertex where the full mesh's buffer has it.
    for (int v = 0; v < g.num_vertices; ++v)
      for (int k = 0; k < 3; ++k) ASSERT_EQ(lod[6 * v + k], full[6 * v + k]) << "vertex " << v;
    // Normals at the level's vertices: brute force over the level's triangles.
    const FaceGeometry::Tris& T = g.lods[l];
    std::vector<Eigen::Vector3d> n(g.num_vertices, Eigen::Vector3d::Zero());
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
      auto at = [&](int v) { return Eigen::Vector3d(lod[6 * v], lod[6 * v + 1], lod[6 * v + 2]); };
      const Eigen::Vector3d a = at(T(t, 0)), b = at(T(t, 1)), c = at(T(t, 2));
      for (int k = 0; k < 3; ++k) n[T(t, k)] += (b - a).cross(c - a);
    }
    double worst = 0;
    int worst_v = -1;
    for (int v : g.lod_verts[l]) {
      if (n[v].norm() < 1e-9) continue;  // only zero-area triangles around it: the direction is rounding
      const Eigen::Vector3d got(lod[6 * v + 3], lod[6 * v + 4], lod[6 * v + 5]);
      if ((got - n[v].normalized()).norm() > worst) worst = (got - n[v].normalized()).norm(), worst_v = v;
    }
    EXPECT_LT(worst, 1e-4) << "level " << l << " vertex " << worst_v << " |sum| " << (worst_v >= 0 ? n[worst_v].norm() : 0);
  }
  std::vector<float> wrong(7);
  EXPECT_THROW(g.update_lod(wrong, P, 0), mien::InvalidInput);
}

// One way (issue 11): the .glb of a built-in face cuts its eyes where the studio paints them.
// Every triangle of the export's scleras and eye-part primitives is in the primitive of the part
// most of its corners have in the studio's colours (white: the sclera's own).
TEST(FaceGeometry, TheExportCutsTheEyesWhereTheStudioPaintsThem) {
  const Fixture& fx = Fixture::get();
  const FaceGeometry g = FaceGeometry::of_kit(fx.kit, fx.db.marker_layout);
  const GltfMesh e = kit_faces_gltf(fx.kit, {Eigen::VectorXd()}, {"face"})[0];
  auto studio_part = [&](int v) {
    const Eigen::Vector3f c(g.colors.data() + 3 * v);
    for (EyePart p : {EyePart::Limbus, EyePart::Iris, EyePart::Pupil})
      if (c == eye_part_color(p)) return p;
    return EyePart::White;
  };
  std::map<std::string, long> count;
  for (size_t p = 0; p < e.triangles.size(); ++p) {
    const std::string& m = e.materials[p].name;
    if (!m.starts_with("M_Sclera") && !m.starts_with("M_Eye")) continue;
    const Eigen::MatrixXi& T = e.triangles[p];
    for (Eigen::Index t = 0; t < T.rows(); ++t) {
      const EyePart want = eye_part_of_triangle(studio_part(e.source_vertex[T(t, 0)]), studio_part(e.source_vertex[T(t, 1)]),
                                                studio_part(e.source_vertex[T(t, 2)]));
      ASSERT_EQ(want == EyePart::White ? m.substr(0, 8) : m, want == EyePart::White ? "M_Sclera" : eye_part_material(want))
          << "triangle " << t << " of " << m;
      ++count[m];
    }
  }
  std::printf("eye triangles: sclera %ld + %ld, limbus %ld, iris %ld, pupil %ld\n", count["M_ScleraLeft"],
              count["M_ScleraRight"], count["M_EyeLimbus"], count["M_EyeIris"], count["M_EyePupil"]);
  EXPECT_GT(count["M_EyeIris"], 40);
  EXPECT_GT(count["M_EyePupil"], 40);
}
