#pragma once
// How a face of the kit looks wherever mien shows or writes it (the studio's 3D view, the .glb
// of a built-in face): a colour per ICT-FaceKit material, the materials left out, and the iris
// and pupil painted onto the front of each sclera. One place, so the export looks like the studio.
//
// ICT-FaceKit's iris (M_IrisLeft/Right) sits behind its opaque sclera shell (its apex 1.4 mm
// behind the sclera's front), and the lacrimal fluid, eye blend and eye occlusion shells and the
// eyelash cards are overlays meant to be drawn transparent with textures mien does not have
// (their MTL says `Tf 0 0 0`): drawn opaque they cover the eyes.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "mien/io/obj.h"

namespace mien {

/// What a point of a kit sclera shows, from its eyeball's centre: the white, the dark ring
/// around the iris (limbus), the iris, the pupil. Ordered outside in.
enum class EyePart : unsigned char { White = 0, Limbus, Iris, Pupil };

/// Returns the display colour (sRGB, [0,1], what the studio shows) of a material of the kit
/// or of the painted eye parts (eye_part_material), or nothing for what is not drawn: the
/// overlays (M_LacrimalFluid, M_EyeBlend, M_EyeOcclusion), the eyelashes (M_EyeLashes) and any
/// name that is neither. "" is skin.
std::optional<Eigen::Vector3f> kit_material_color(const std::string& material);

/// Returns the material name a painted part is exported under: "M_EyeLimbus", "M_EyeIris",
/// "M_EyePupil"; White: "" (the sclera's own material).
const std::string& eye_part_material(EyePart part);

/// Returns a part's display colour (sRGB); White: the sclera's.
Eigen::Vector3f eye_part_color(EyePart part);

/// Returns the eye part of every vertex of `mesh` (#V; White off the scleras): on each group
/// whose material starts with "M_Sclera", by the angle between +z (the kit looks down +z) and
/// the direction from that sclera's centre (the mean of its vertices) to the vertex: cosine
/// > 0.985 pupil, > 0.93 iris, > 0.915 limbus, else white. The studio colours these vertices;
/// the export gives each sclera triangle the median of its corners' parts (eye_part_of_triangle).
std::vector<EyePart> kit_eye_parts(const Mesh& mesh);

/// Returns the part a triangle with corners of parts a, b, c shows: the median (two corners
/// that agree decide; a corner of each of three parts gives the middle one).
EyePart eye_part_of_triangle(EyePart a, EyePart b, EyePart c);

/// Returns an sRGB display colour as linear RGB (glTF's baseColorFactor is linear).
Eigen::Vector3d srgb_to_linear(const Eigen::Vector3f& srgb);

}  // namespace mien
