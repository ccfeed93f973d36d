#include "mien/anim/export.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <optional>

#include "mien/core/errors.h"
#include "mien/facekit/appearance.h"
#include "mien/io/livelink.h"

namespace mien {

const std::vector<std::string>& arkit_camel_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> out = arkit_names();
    for (auto& n : out) n[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(n[0])));
    return out;
  }();
  return names;
}

int arkit_index(const std::string& name) {
  if (name.empty()) return -1;
  std::string camel = name;
  camel[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(camel[0])));
  const auto& names = arkit_camel_names();
  for (size_t i = 0; i < names.size(); ++i)
    if (names[i] == camel) return static_cast<int>(i);
  return -1;
}

namespace {

// The kit's glTF mesh as the studio shows it (facekit/appearance.h): the overlay shells and the
// eyelashes left out, the studio's colours, and each sclera's triangles whose corners are
// painted iris, pupil or limbus (by their median) moved to a primitive of that part, so every
// importer shows the eyes (a material each, no vertex colours: Blender's Solid view shows
// material colours only).
void look_as_in_the_studio(GltfMesh& g, const Mesh& neutral) {
  const std::vector<EyePart> eye = kit_eye_parts(neutral);
  auto part = [&](int glTF_vertex) { return eye[g.source_vertex[glTF_vertex]]; };
  auto material = [](const std::string& name) {  // the studio's display colour, linear as glTF wants
    GltfMaterial m{name, {0, 0, 0, 1}};
    m.color.head<3>() = srgb_to_linear(*kit_material_color(name));
    return m;
  };
  std::vector<Eigen::MatrixXi> tris;
  std::vector<GltfMaterial> materials;
  std::vector<std::vector<Eigen::RowVector3i>> painted(4);  // per EyePart, cut from the scleras
  for (size_t p = 0; p < g.triangles.size(); ++p) {
    const std::string& name = g.materials[p].name;
    if (!kit_material_color(name)) continue;  // an overlay shell or the eyelashes
    Eigen::MatrixXi T = g.triangles[p];
    if (name.starts_with("M_Sclera")) {
      Eigen::Index kept = 0;
      for (Eigen::Index t = 0; t < T.rows(); ++t) {
        const EyePart e = eye_part_of_triangle(part(T(t, 0)), part(T(t, 1)), part(T(t, 2)));
        if (e == EyePart::White) T.row(kept++) = T.row(t);
        else painted[static_cast<int>(e)].push_back(T.row(t));
      }
      T.conservativeResize(kept, 3);
    }
    tris.push_back(std::move(T));
    materials.push_back(material(name));
  }
  for (EyePart e : {EyePart::Limbus, EyePart::Iris, EyePart::Pupil}) {
    const auto& rows = painted[static_cast<int>(e)];
    if (rows.empty()) continue;
    Eigen::MatrixXi T(static_cast<Eigen::Index>(rows.size()), 3);
    for (size_t t = 0; t < rows.size(); ++t) T.row(static_cast<Eigen::Index>(t)) = rows[t];
    tris.push_back(std::move(T));
    materials.push_back(material(eye_part_material(e)));
  }
  g.triangles = std::move(tris);
  g.materials = std::move(materials);
}

}  // namespace

std::vector<GltfMesh> kit_faces_gltf(const FaceKit& kit, const std::vector<Eigen::VectorXd>& identities,
                                     const std::vector<std::string>& names) {
  if (names.size() != identities.size()) throw InvalidInput("kit_faces_gltf: one name per identity is needed");
  GltfMesh base = gltf_mesh_from_obj(kit.neutral());
  look_as_in_the_studio(base, kit.neutral());
  // Which kit shapes each ARKit name drives: ict_from_arkit of the identity matrix.
  const int A = static_cast<int>(arkit_names().size());
  const Eigen::MatrixXd drive = ict_from_arkit(Eigen::MatrixXd::Identity(A, A), kit.expression_names());  // A×E
  const Eigen::MatrixXd B = kit.expression_basis(base.source_vertex);  // (3·#V)×E, cm
  const Eigen::MatrixXd T = B * drive.transpose();                    // (3·#V)×A
  const Eigen::Index nv = base.V.rows();
  base.target_names = arkit_camel_names();
  base.targets.resize(A);
  for (int a = 0; a < A; ++a)
    base.targets[a] = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>>(T.col(a).data(), nv, 3);
  base.weights = Eigen::VectorXd::Zero(A);
  base.scale = 0.01;  // the kit is in cm, glTF in m

  std::vector<GltfMesh> out;
  for (size_t i = 0; i < identities.size(); ++i) {
    GltfMesh g = base;
    g.name = names[i];
    if (identities[i].size()) {
      if (identities[i].size() > kit.num_identities())
        throw InvalidInput("identity of " + names[i] + ": " + std::to_string(identities[i].size()) +
                           " coefficients, the kit has " + std::to_string(kit.num_identities()));
      g.V = gather_rows(kit.identity_shape(identities[i]), g.source_vertex);
    }
    out.push_back(std::move(g));
  }
  return out;
}

int set_arkit_weights(GltfMesh& mesh, const Eigen::VectorXd& times, const Eigen::MatrixXd& arkit) {
  if (arkit.cols() != static_cast<Eigen::Index>(arkit_names().size()))
    throw InvalidInput("set_arkit_weights: weights must have 52 ARKit columns");
  if (arkit.rows() == 0 || times.size() != arkit.rows())
    throw InvalidInput("set_arkit_weights: one time per frame, at least one frame");
  const Eigen::Index nt = static_cast<Eigen::Index>(mesh.target_names.size());
  Eigen::MatrixXd W = Eigen::MatrixXd::Zero(arkit.rows(), nt);
  int matched = 0;
  for (Eigen::Index t = 0; t < nt; ++t) {
    const int a = arkit_index(mesh.target_names[t]);
    if (a < 0) continue;
    W.col(t) = arkit.col(a);
    ++matched;
  }
  mesh.weights = W.row(0).transpose();
  mesh.animation = {};
  if (arkit.rows() > 1) {
    mesh.animation.times = times;
    mesh.animation.weights = W;
  }
  return matched;
}

Mesh kit_obj_as_shown(const Mesh& neutral, const std::string& mtllib) {
  const std::vector<EyePart> eye = kit_eye_parts(neutral);
  Mesh out;
  out.V = neutral.V;
  out.UV = neutral.UV;
  out.mtllib = mtllib;
  out.groups.clear();
  auto add_face = [&](int f) {
    for (int c = neutral.face_start[f]; c < neutral.face_start[f + 1]; ++c) {
      out.corner_v.push_back(neutral.corner_v[c]);
      out.corner_uv.push_back(neutral.corner_uv.empty() ? -1 : neutral.corner_uv[c]);
    }
    out.face_start.push_back(static_cast<int>(out.corner_v.size()));
  };
  std::vector<std::vector<int>> painted(4);  // faces per EyePart, cut from the scleras
  for (size_t g = 0; g < neutral.groups.size(); ++g) {
    const std::string& name = neutral.groups[g].material;
    if (!kit_material_color(name)) continue;  // an overlay shell or the eyelashes
    const int first = neutral.groups[g].first_face;
    const int last = g + 1 < neutral.groups.size() ? neutral.groups[g + 1].first_face : neutral.num_faces();
    out.groups.push_back({name, out.num_faces()});
    for (int f = first; f < last; ++f) {
      EyePart e = EyePart::White;
      if (name.starts_with("M_Sclera")) {  // the median part of its corners (a quad: the upper one)
        std::vector<EyePart> parts;
        for (int c = neutral.face_start[f]; c < neutral.face_start[f + 1]; ++c) parts.push_back(eye[neutral.corner_v[c]]);
        std::sort(parts.begin(), parts.end());
        e = parts[parts.size() / 2];
      }
      if (e == EyePart::White) add_face(f);
      else painted[static_cast<int>(e)].push_back(f);
    }
    if (out.groups.back().first_face == out.num_faces()) out.groups.pop_back();  // all of it painted
  }
  for (EyePart e : {EyePart::Limbus, EyePart::Iris, EyePart::Pupil}) {
    const auto& faces = painted[static_cast<int>(e)];
    if (faces.empty()) continue;
    out.groups.push_back({eye_part_material(e), out.num_faces()});
    for (int f : faces) add_face(f);
  }
  return out;
}

std::string kit_mtl_as_shown(const Mesh& shown) {
  std::string out = "# written by mien: the studio's colours, opaque (kit_mtl_as_shown)\n";
  std::vector<std::string> done;
  for (const Mesh::Group& g : shown.groups) {
    if (std::find(done.begin(), done.end(), g.material) != done.end()) continue;
    done.push_back(g.material);
    const std::optional<Eigen::Vector3f> c = kit_material_color(g.material);
    const Eigen::Vector3d kd = srgb_to_linear(c ? *c : Eigen::Vector3f(0.8f, 0.8f, 0.8f));
    char line[160];
    std::snprintf(line, sizeof line, "newmtl %s\nKd %.4f %.4f %.4f\nKa 0 0 0\nKs 0.05 0.05 0.05\nNs 18\nd 1\nillum 2\n",
                  g.material.c_str(), kd(0), kd(1), kd(2));
    out += line;
  }
  return out;
}

}  // namespace mien
