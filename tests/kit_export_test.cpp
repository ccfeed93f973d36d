// The .glb of a built-in face looks like the studio's face (issue 11): read back with read_gltf,
// no overlay shell or eyelash primitive is left, and rays from in front of each eyeball hit the
// pupil at its centre and the iris around it first (nothing covers them), in the colours of a
// pupil and an iris; the teeth show in a smile. The same for another identity.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "default_data.h"
#include "helpers.h"
#include "mien/anim/export.h"
#include "mien/facekit/appearance.h"
#include "mien/fit/surface.h"
#include "mien/io/file.h"
#include "mien/io/gltf.h"
#include "mien/io/obj.h"

namespace mien {
namespace {

struct Hit {
  double distance;
  size_t primitive;
};

// The first triangle of any primitive a ray from `from` along unit `dir` hits.
std::optional<Hit> first_hit(const GltfMesh& m, const Eigen::MatrixXd& V, const Eigen::Vector3d& from,
                             const Eigen::Vector3d& dir) {
  std::optional<Hit> best;
  for (size_t p = 0; p < m.triangles.size(); ++p) {
    const std::optional<RayHit> h = first_ray_hit(V, m.triangles[p], from, dir);
    if (h && (!best || h->distance < best->distance)) best = Hit{h->distance, p};
  }
  return best;
}

double luminance(const Eigen::Vector4d& c) { return 0.2126 * c(0) + 0.7152 * c(1) + 0.0722 * c(2); }

// The centre of each sclera (the mean of its vertices), in the read mesh's units (m).
std::vector<Eigen::Vector3d> eyeball_centres(const FaceKit& kit, const GltfMesh& r) {
  std::vector<Eigen::Vector3d> centres;
  const Mesh& n = kit.neutral();
  for (size_t g = 0; g < n.groups.size(); ++g) {
    if (!n.groups[g].material.starts_with("M_Sclera")) continue;
    const int last = g + 1 < n.groups.size() ? n.groups[g + 1].first_face : n.num_faces();
    std::set<int> src(n.corner_v.begin() + n.face_start[n.groups[g].first_face], n.corner_v.begin() + n.face_start[last]);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    std::set<int> seen;
    for (Eigen::Index i = 0; i < r.V.rows(); ++i)
      if (src.count(r.source_vertex[i]) && seen.insert(r.source_vertex[i]).second) c += r.V.row(i).transpose();
    EXPECT_EQ(seen.size(), src.size());
    centres.push_back(c / static_cast<double>(seen.size()));
  }
  return centres;
}

const std::set<std::string> kOverlays = {"M_EyeOcclusion", "M_EyeBlend", "M_LacrimalFluid", "M_EyeLashes"};

TEST(KitExportTest, EyesShowIrisAndPupilWithNothingOverThem) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = test::default_kit();
  const std::vector<GltfMesh> faces =
      kit_faces_gltf(kit, {Eigen::VectorXd(), random_identity(kit.num_identities(), 7)}, {"face0", "face1"});
  const std::string dir = test::temp_dir("kit_export");
  for (size_t f = 0; f < faces.size(); ++f) {
    const std::string path = dir + "/face" + std::to_string(f) + ".glb";
    write_gltf(path, faces[f], kFaceGltfOptions);
    const GltfMesh r = read_gltf(path);
    ASSERT_EQ(r.source_vertex.size(), static_cast<size_t>(r.V.rows()));
    // Every kit vertex still travels (rigs and `mien animate --face` index them).
    EXPECT_EQ(std::set<int>(r.source_vertex.begin(), r.source_vertex.end()).size(), static_cast<size_t>(kit.num_vertices()));
    std::map<std::string, size_t> prim;
    for (size_t p = 0; p < r.materials.size(); ++p) {
      EXPECT_FALSE(kOverlays.count(r.materials[p].name)) << r.materials[p].name << " is still written";
      EXPECT_GT(r.triangles[p].rows(), 0);
      prim[r.materials[p].name] = p;
    }
    for (const char* m : {"M_Face", "M_Teeth", "M_GumsTongue", "M_ScleraLeft", "M_ScleraRight", "M_EyeIris", "M_EyePupil"})
      ASSERT_TRUE(prim.count(m)) << m << " missing";
    // Colours a viewer shows: a white of the eye, a dark iris, a darker pupil (linear RGB), skin
    // that is not grey.
    const double white = luminance(r.materials[prim["M_ScleraLeft"]].color),
                 iris = luminance(r.materials[prim["M_EyeIris"]].color),
                 pupil = luminance(r.materials[prim["M_EyePupil"]].color);
    EXPECT_GT(white, 0.5);
    EXPECT_LT(iris, 0.1);
    EXPECT_LT(pupil, 0.5 * iris);
    const Eigen::Vector4d skin = r.materials[prim["M_Face"]].color;
    EXPECT_GT(skin(0) - skin(2), 0.2) << "skin coloured, not the MTL's grey";

    // From 10 cm in front of each eyeball, towards its centre: straight on, the pupil; 16° to
    // either side, the iris; nothing of the face or an overlay in front of them.
    const std::vector<Eigen::Vector3d> centres = eyeball_centres(kit, r);
    ASSERT_EQ(centres.size(), 2u);
    for (const Eigen::Vector3d& c : centres) {
      const Eigen::Vector3d front(0, 0, 1);
      const auto h = first_hit(r, r.V, c + 0.1 * front, -front);
      ASSERT_TRUE(h.has_value());
      EXPECT_EQ(r.materials[h->primitive].name, "M_EyePupil") << "face " << f << ", eye at x = " << c.x();
      for (double side : {-1.0, 1.0}) {
        const double a = 16 * M_PI / 180;
        const Eigen::Vector3d d(side * std::sin(a), 0, std::cos(a));
        const auto hi = first_hit(r, r.V, c + 0.1 * d, -d);
        ASSERT_TRUE(hi.has_value());
        EXPECT_EQ(r.materials[hi->primitive].name, "M_EyeIris") << "face " << f << ", eye at x = " << c.x() << ", side " << side;
      }
    }
  }
}

// The same for an OBJ (the studio's Export, mien pose): read back, the overlay shells and the
// eyelashes are gone, every kit vertex keeps its place, rays from in front of each eyeball hit
// the pupil and the iris first, and its MTL gives them the studio's colours.
TEST(KitExportTest, ObjShowsTheEyesWithNothingOverThem) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = test::default_kit();
  const Mesh& n = kit.neutral();
  const std::string dir = test::temp_dir("kit_export_obj");
  const Mesh shown = kit_obj_as_shown(n, kKitShownMtl);
  const Eigen::MatrixXd V = kit.pose(kit.identity_shape(random_identity(kit.num_identities(), 7)), Eigen::VectorXd::Zero(kit.num_expressions()));
  write_obj(dir + "/face.obj", shown, V);
  const Mesh r = read_obj(dir + "/face.obj");
  ASSERT_EQ(r.V.rows(), n.V.rows());
  EXPECT_LT((r.V - V).cwiseAbs().maxCoeff(), 1e-4) << "the kit's vertex order";
  EXPECT_EQ(r.mtllib, kKitShownMtl);
  int overlay_faces = 0;
  for (size_t g = 0; g < n.groups.size(); ++g)
    if (kOverlays.count(n.groups[g].material))
      overlay_faces += (g + 1 < n.groups.size() ? n.groups[g + 1].first_face : n.num_faces()) - n.groups[g].first_face;
  ASSERT_GT(overlay_faces, 0);
  EXPECT_EQ(r.num_faces(), n.num_faces() - overlay_faces) << "every other face kept";
  std::map<std::string, Eigen::MatrixXi> tris;
  for (size_t g = 0; g < r.groups.size(); ++g) {
    EXPECT_FALSE(kOverlays.count(r.groups[g].material)) << r.groups[g].material << " is still written";
    const int last = g + 1 < r.groups.size() ? r.groups[g + 1].first_face : r.num_faces();
    EXPECT_GT(last, r.groups[g].first_face) << r.groups[g].material << " is empty";
    tris[r.groups[g].material] = r.triangles(r.groups[g].first_face, last);
  }
  for (const char* m : {"M_Face", "M_Teeth", "M_ScleraLeft", "M_ScleraRight", "M_EyeIris", "M_EyePupil"})
    ASSERT_TRUE(tris.count(m)) << m << " missing";
  auto hit = [&](const Eigen::Vector3d& from, const Eigen::Vector3d& d) {
    std::string best;
    double dist = 1e9;
    for (const auto& [m, T] : tris)
      if (const auto h = first_ray_hit(r.V, T, from, d); h && h->distance < dist) dist = h->distance, best = m;
    return best;
  };
  int eyes = 0;
  for (size_t g = 0; g < n.groups.size(); ++g) {
    if (!n.groups[g].material.starts_with("M_Sclera")) continue;
    const int last = g + 1 < n.groups.size() ? n.groups[g + 1].first_face : n.num_faces();
    const std::set<int> vs(n.corner_v.begin() + n.face_start[n.groups[g].first_face], n.corner_v.begin() + n.face_start[last]);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (int v : vs) c += r.V.row(v).transpose();
    c /= static_cast<double>(vs.size());
    const Eigen::Vector3d front(0, 0, 1);
    EXPECT_EQ(hit(c + 10 * front, -front), "M_EyePupil") << "eye at x = " << c.x();
    const double a = 16 * M_PI / 180;
    for (double side : {-1.0, 1.0}) {
      const Eigen::Vector3d d(side * std::sin(a), 0, std::cos(a));
      EXPECT_EQ(hit(c + 10 * d, -d), "M_EyeIris") << "eye at x = " << c.x() << ", side " << side;
    }
    ++eyes;
  }
  EXPECT_EQ(eyes, 2);
  // The MTL: every group's material, opaque, pupil darker than iris, skin coloured.
  const std::string mtl = kit_mtl_as_shown(r);
  std::map<std::string, Eigen::Vector3d> kd;
  std::istringstream in(mtl);
  std::string current;
  for (std::string line; std::getline(in, line);) {
    std::istringstream w(line);
    std::string key;
    w >> key;
    if (key == "newmtl") w >> current;
    if (key == "Kd") w >> kd[current](0) >> kd[current](1) >> kd[current](2);
    if (key == "d") {
      double d;
      w >> d;
      EXPECT_EQ(d, 1.0) << current;
    }
  }
  for (const auto& [m, T] : tris) EXPECT_TRUE(kd.count(m)) << m << " has no newmtl";
  const auto lum = [](const Eigen::Vector3d& c) { return 0.2126 * c(0) + 0.7152 * c(1) + 0.0722 * c(2); };
  EXPECT_GT(lum(kd["M_ScleraLeft"]), 0.5);
  EXPECT_LT(lum(kd["M_EyePupil"]), 0.5 * lum(kd["M_EyeIris"]));
  EXPECT_GT(kd["M_Face"](0) - kd["M_Face"](2), 0.2) << "skin coloured, not ICT's grey";
}

// Rays from in front, through the mouth (x within ±1 cm, y over the teeth's height, every mm):
// how many hit the teeth first, in metres as read.
int teeth_seen(const GltfMesh& r, const Eigen::MatrixXd& V, size_t teeth) {
  double ylo = 1e9, yhi = -1e9, zhi = -1e9;
  const Eigen::MatrixXi& T = r.triangles[teeth];
  for (Eigen::Index i = 0; i < T.size(); ++i) {
    ylo = std::min(ylo, V(T.data()[i], 1)), yhi = std::max(yhi, V(T.data()[i], 1));
    zhi = std::max(zhi, V(T.data()[i], 2));
  }
  int seen = 0;
  for (double x = -0.01; x <= 0.01; x += 0.005)
    for (double y = ylo; y <= yhi; y += 0.001) {
      const auto h = first_hit(r, V, Eigen::Vector3d(x, y, zhi + 0.1), Eigen::Vector3d(0, 0, -1));
      seen += h && h->primitive == teeth;
    }
  return seen;
}

TEST(KitExportTest, TeethShowInASmile) {
  MIEN_REQUIRE_DATA();
  const FaceKit& kit = test::default_kit();
  const std::string path = test::temp_dir("kit_export_teeth") + "/face.glb";
  write_gltf(path, kit_faces_gltf(kit, {Eigen::VectorXd()}, {"face0"})[0], kFaceGltfOptions);
  const GltfMesh r = read_gltf(path);
  size_t teeth = r.triangles.size();
  for (size_t p = 0; p < r.materials.size(); ++p)
    if (r.materials[p].name == "M_Teeth") teeth = p;
  ASSERT_LT(teeth, r.triangles.size());
  auto target = [&](const char* name) -> const Eigen::MatrixXd& {
    const size_t i = std::find(r.target_names.begin(), r.target_names.end(), name) - r.target_names.begin();
    EXPECT_LT(i, r.targets.size()) << name;
    return r.targets.at(i);
  };
  // A smile with the jaw a little open (the lips drawn back, as in the studio's picture).
  const Eigen::MatrixXd smile = r.V + 0.3 * target("jawOpen") + target("mouthSmileLeft") + target("mouthSmileRight");
  const int rest = teeth_seen(r, r.V, teeth), open = teeth_seen(r, smile, teeth);
  std::printf("rays through the mouth that hit the teeth first: %d at rest, %d in a smile, jaw 0.3 open\n", rest, open);
  EXPECT_GE(open, 10);
  EXPECT_GT(open, 2 * rest) << "the lips part from the teeth";
  const Eigen::Vector4d c = r.materials[teeth].color;
  EXPECT_GT(std::min({c(0), c(1), c(2)}), 0.5) << "light teeth";
}

TEST(KitExportTest, PaintedPartsAndMaterials) {
  using P = EyePart;
  EXPECT_EQ(eye_part_of_triangle(P::Pupil, P::Pupil, P::Iris), P::Pupil);
  EXPECT_EQ(eye_part_of_triangle(P::White, P::Iris, P::Iris), P::Iris);
  EXPECT_EQ(eye_part_of_triangle(P::Pupil, P::White, P::Limbus), P::Limbus);
  EXPECT_EQ(eye_part_of_triangle(P::White, P::White, P::Pupil), P::White);
  for (const std::string& m : kOverlays) EXPECT_FALSE(kit_material_color(m)) << m;
  for (P p : {P::Limbus, P::Iris, P::Pupil}) EXPECT_EQ(*kit_material_color(eye_part_material(p)), eye_part_color(p));
  EXPECT_NEAR(srgb_to_linear(Eigen::Vector3f(1, 0.5f, 0))(1), 0.214, 1e-3);
}

}  // namespace
}  // namespace mien
