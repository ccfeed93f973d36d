#pragma once
// glTF 2.0 binary (.glb): one mesh with materials, UVs, ARKit-named morph targets, default
// weights and an optional animation of the morph weights; read back for mien's own files.
//
// The file mien writes (and reads back):
//   scene 0 → node 0 (name, mesh 0) → one primitive per material, all sharing the POSITION,
//   NORMAL, TEXCOORD_0 accessors and the morph targets (POSITION deltas only, sparse when few
//   vertices move); `mesh.extras.targetNames` = the target names (Blender, three.js, Unity
//   glTFast and Unreal read this convention); `mesh.weights` = the default weights;
//   animation 0 (when `animation.times` is not empty): one sampler (LINEAR or STEP) whose
//   output is #times×#targets weights, one channel to node 0's "weights".
//   Root `extras` holds `extras_json` (data mien reloads), and, when `source_vertex` is given,
//   `extras.mien.sourceVertexAccessor` names an UNSIGNED_INT accessor of it (and
//   `extras.mien.sourceSameAccessor` one of `source_same`, when that is given).
// Units: glTF is metres; positions and deltas are written multiplied by `scale`
// (0.01 for the face kit's cm). Everything is float32 in the file; indices are uint32.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "mien/io/obj.h"

namespace mien {

struct GltfMaterial {
  std::string name;
  Eigen::Vector4d color{0.8, 0.8, 0.8, 1.0};  ///< baseColorFactor, linear RGBA in [0,1].
};

/// Morph weights over time: a keyframe per row.
struct GltfAnimation {
  enum class Interpolation { Linear, Step };
  std::string name = "animation";
  Eigen::VectorXd times;    ///< #K seconds, strictly increasing, ≥ 0. Empty: no animation.
  Eigen::MatrixXd weights;  ///< #K×#targets, in target order.
  Interpolation interpolation = Interpolation::Linear;
};

/// One mesh, laid out as glTF wants it: one attribute set per vertex (UV seams split).
struct GltfMesh {
  std::string name = "face";
  Eigen::MatrixXd V;                       ///< #V×3 positions (file units after `scale`).
  Eigen::MatrixXd N;                       ///< #V×3 unit normals; empty: computed from V.
  Eigen::MatrixXd UV;                      ///< #V×2 (OBJ convention, v up) or empty.
  std::vector<Eigen::MatrixXi> triangles;  ///< one #T×3 list per material (vertex ids).
  std::vector<GltfMaterial> materials;     ///< same count as `triangles`.
  std::vector<std::string> target_names;   ///< morph target names (ARKit camelCase).
  std::vector<Eigen::MatrixXd> targets;    ///< per target, #V×3 position deltas.
  Eigen::VectorXd weights;                 ///< default weights, #targets (empty: zeros).
  GltfAnimation animation;                 ///< optional (empty `times`: none).
  std::vector<int> source_vertex;          ///< optional #V: id in the source mesh.
  /// Optional, with source_vertex: pairs (a source vertex no glTF vertex names, the source vertex
  /// it is the same as), flattened: the corners a flat-shaded export split, written once.
  std::vector<int> source_same;
  std::string extras_json;                 ///< optional JSON object stored in root `extras`.
  double scale = 1.0;                      ///< applied to V and targets on write only.
  /// Node 0's placement in the scene (glTF's `rotation` and `translation`, written when not the
  /// identity / zero; read back from either, or from a `matrix`'s rigid part): a consumer shows a
  /// vertex p at node_rotation · p + node_translation, its morph deltas turned with it. Translation
  /// in file units (metres), not multiplied by `scale`; read_gltf leaves V in the mesh's own frame.
  /// Only the first node showing mesh 0 is read, its rigid part: its scale and its parents are not.
  Eigen::Matrix3d node_rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d node_translation = Eigen::Vector3d::Zero();
};

struct GltfWriteOptions {
  bool sparse = true;  ///< sparse targets where they are smaller than dense ones.
  /// Morph deltas whose components are all below this (file units, after `scale`) are written
  /// as 0: the kit's shapes move most vertices by float noise (< 1 µm), which costs size only.
  double zero_below = 0;
};

/// Returns the .glb bytes of `mesh`. Throws InvalidInput when its parts disagree in size,
/// a triangle indexes past V, a value is not finite or the animation times are not increasing.
std::string gltf_binary(const GltfMesh& mesh, const GltfWriteOptions& options = {});

/// Writes `mesh` as a .glb atomically (write_file_atomic).
void write_gltf(const std::string& path, const GltfMesh& mesh, const GltfWriteOptions& options = {});

/// Reads a .glb written by mien (or any .glb with one mesh whose primitives share their
/// vertices, or not: vertices of primitives with their own accessors are appended). Returns
/// it in file units (scale 1): V, N, UV, triangles and materials per primitive, targets
/// (sparse made dense), target names, default weights, the first animation of the weights
/// (LINEAR or STEP; CUBICSPLINE keeps the values only), source_vertex and extras_json.
/// Throws InvalidInput naming the file when it is not such a file.
GltfMesh read_gltf(const std::string& path);

/// Parses .glb bytes; `name` is used in error messages.
GltfMesh parse_gltf(const std::string& bytes, const std::string& name);

/// Checks a .glb's 12-byte header (`head`: the file's first bytes) against the file's size, in the
/// words parse_gltf uses: "NAME: not a binary glTF (.glb) file", "…: glTF version N, 2 is read",
/// "…: truncated (the header says N bytes, the file has M)". Throws InvalidInput.
void check_glb_header(std::string_view head, uint64_t file_size, const std::string& name);

/// Returns `mesh` (OBJ layout: UVs per corner, polygons, material groups) as a GltfMesh:
/// a vertex per distinct (position, UV) pair, polygons fanned, one triangle list per group
/// with that material's name; `source_vertex` maps back to mesh.V's rows, so per-vertex data
/// of the source (a morph delta) is gathered with gather_rows(). Colours default to grey.
/// `same` (optional, #V): same[v] = the vertex v is written as (itself, or a lower vertex that
/// equals it in position and in all that is written per vertex): a face's corners at v are
/// written at same[v], UVs of equal value are one, and v goes into `source_same` instead of
/// having a glTF vertex of its own.
GltfMesh gltf_mesh_from_obj(const Mesh& mesh, const Eigen::MatrixXd& V = {}, const std::vector<int>& same = {});

/// Returns rows `ids` of M (#ids×cols): source-mesh data in a GltfMesh's vertex order.
Eigen::MatrixXd gather_rows(const Eigen::MatrixXd& M, const std::vector<int>& ids);

}  // namespace mien
