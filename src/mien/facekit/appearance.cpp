#include "mien/facekit/appearance.h"

#include <algorithm>
#include <cmath>

namespace mien {

namespace {

const Eigen::Vector3f kSkin{0.80f, 0.62f, 0.52f}, kGums{0.62f, 0.30f, 0.30f}, kTeeth{0.86f, 0.84f, 0.78f},
    kSclera{0.90f, 0.88f, 0.86f}, kKitIris{0.22f, 0.16f, 0.12f};
const Eigen::Vector3f kLimbus{0.12f, 0.08f, 0.06f}, kIris{0.30f, 0.20f, 0.13f}, kPupil{0.03f, 0.03f, 0.035f};

}  // namespace

std::optional<Eigen::Vector3f> kit_material_color(const std::string& m) {
  if (m == "M_Face" || m == "M_BackHead" || m.empty()) return kSkin;
  if (m == "M_GumsTongue") return kGums;
  if (m == "M_Teeth") return kTeeth;
  if (m.starts_with("M_Sclera")) return kSclera;
  if (m.starts_with("M_Iris")) return kKitIris;
  for (EyePart p : {EyePart::Limbus, EyePart::Iris, EyePart::Pupil})
    if (m == eye_part_material(p)) return eye_part_color(p);
  return std::nullopt;  // lacrimal fluid, eye blend and occlusion shells, eyelashes, unknown names
}

const std::string& eye_part_material(EyePart part) {
  static const std::string names[] = {"", "M_EyeLimbus", "M_EyeIris", "M_EyePupil"};
  return names[static_cast<int>(part)];
}

Eigen::Vector3f eye_part_color(EyePart part) {
  switch (part) {
    case EyePart::Limbus: return kLimbus;
    case EyePart::Iris: return kIris;
    case EyePart::Pupil: return kPupil;
    default: return kSclera;
  }
}

std::vector<EyePart> kit_eye_parts(const Mesh& mesh) {
  std::vector<EyePart> part(static_cast<size_t>(mesh.V.rows()), EyePart::White);
  const int nf = mesh.num_faces();
  const std::vector<Mesh::Group>& groups = mesh.groups;
  for (size_t gi = 0; gi < groups.size(); ++gi) {
    if (!groups[gi].material.starts_with("M_Sclera")) continue;
    const int first = groups[gi].first_face, last = gi + 1 < groups.size() ? groups[gi + 1].first_face : nf;
    if (first >= last) continue;
    std::vector<int> verts(mesh.corner_v.begin() + mesh.face_start[first], mesh.corner_v.begin() + mesh.face_start[last]);
    std::sort(verts.begin(), verts.end());
    verts.erase(std::unique(verts.begin(), verts.end()), verts.end());
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (int v : verts) centre += mesh.V.row(v).transpose();
    centre /= static_cast<double>(verts.size());
    for (int v : verts) {
      const double cz = (mesh.V.row(v).transpose() - centre).normalized().z();
      part[v] = cz > 0.985 ? EyePart::Pupil : cz > 0.93 ? EyePart::Iris : cz > 0.915 ? EyePart::Limbus : EyePart::White;
    }
  }
  return part;
}

EyePart eye_part_of_triangle(EyePart a, EyePart b, EyePart c) {
  return std::max(std::min(a, b), std::min(std::max(a, b), c));
}

Eigen::Vector3d srgb_to_linear(const Eigen::Vector3f& s) {
  Eigen::Vector3d out;
  for (int k = 0; k < 3; ++k) {
    const double c = s(k);
    out(k) = c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
  }
  return out;
}

}  // namespace mien
