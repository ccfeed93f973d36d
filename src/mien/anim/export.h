#pragma once
// Faces and weights out as files users load elsewhere: a face of the kit as a glTF mesh with
// one morph target per ARKit shape, and ARKit weights over time as its animation.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "mien/facekit/facekit.h"
#include "mien/io/gltf.h"

namespace mien {

/// How mien writes a face's .glb (mien animate, the studio's export): sparse targets, deltas
/// under 1 µm (the kit's float noise) written as 0.
inline constexpr GltfWriteOptions kFaceGltfOptions{.sparse = true, .zero_below = 1e-6};

/// The 52 ARKit names in camelCase (the glTF/ARKit SDK form: "eyeBlinkLeft"), in
/// arkit_names() order (Live Link's capitalised form).
const std::vector<std::string>& arkit_camel_names();

/// Returns the ARKit index (arkit_names() order) of a name in either form, or -1.
int arkit_index(const std::string& name);

/// The kit's mesh as an OBJ looks like the studio's face in any importer (what the .glb does):
/// the same vertices and UVs in the kit's order (OBJ readers and `mien solve`'s vertex files
/// agree), every face but the overlay shells' and the eyelashes' (drawn opaque they cover the
/// eyes), each sclera's painted faces (the median of their corners' kit_eye_parts) in groups
/// M_EyeLimbus / M_EyeIris / M_EyePupil; mtllib `mtllib` (write kit_mtl_as_shown beside it).
Mesh kit_obj_as_shown(const Mesh& neutral, const std::string& mtllib);

/// The MTL for kit_obj_as_shown's groups: each material opaque in the studio's colour (Kd
/// linear, as the .glb's baseColorFactor, which Blender's OBJ importer takes as is).
std::string kit_mtl_as_shown(const Mesh& shown);

/// The file name kit OBJs reference for kit_mtl_as_shown (not ICT's own, whose greys and
/// transparencies it replaces).
inline constexpr const char* kKitShownMtl = "mien_face.mtl";

/// Returns one face of the kit per identity (#identities meshes; an empty coefficient vector
/// is the kit's default face) as glTF meshes in metres: UV seams split; the materials and
/// colours the studio draws (kit_material_color, linear), without the overlay shells and the
/// eyelashes (their vertices stay, unused); the front of each sclera cut into the painted
/// eye parts' primitives (M_EyeLimbus, M_EyeIris, M_EyePupil: a sclera triangle goes to the
/// median of its corners' kit_eye_parts); 52 morph targets named arkit_camel_names() (an
/// ARKit shape that drives two kit shapes gets their sum; tongueOut, with no shape, is zero).
/// The targets are the same for every identity (the model adds expressions to the rest shape).
std::vector<GltfMesh> kit_faces_gltf(const FaceKit& kit, const std::vector<Eigen::VectorXd>& identities,
                                     const std::vector<std::string>& names);

/// Sets a mesh's weights from ARKit frames (#frames×52, arkit_names() order) at `times`
/// (#frames s, increasing): targets are matched by ARKit name in either form, others get 0.
/// One frame: default weights only, no animation; more: default = frame 0 and a LINEAR
/// animation through every frame. Returns the number of targets that matched.
int set_arkit_weights(GltfMesh& mesh, const Eigen::VectorXd& times, const Eigen::MatrixXd& arkit);

}  // namespace mien
