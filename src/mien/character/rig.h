#pragma once
// Characters as rigs: built from a file's own ARKit blendshapes or from a fit, written as a
// glTF 2.0 binary (one morph target per ARKit shape, camelCase, plus what mien needs to reload
// it in `extras.mien`) and read back as a FaceRig with the map to the source's frame and order.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "mien/character/arkit.h"
#include "mien/character/character.h"
#include "mien/character/source.h"

namespace mien {

struct FitResult;
struct GltfMesh;

/// A character: its rig in the kit's frame (mesh in the source file's vertex order) and the map
/// back to the source's units and frame.
struct Character {
  FaceRig rig;
  SourceFrame frame;
  std::string source_path;            ///< the mesh file the character was made from.
  std::string method;                 ///< "blendshapes" (the file's own ARKit shapes) or "fit".
  Eigen::MatrixXd landmarks;          ///< 68×3 kit frame (cm), empty for blendshape characters.
  std::string landmark_source;        ///< "automatic" or "given".
  /// Returns posed kit-frame vertices (#V×3) in the source's units and frame.
  Eigen::MatrixXd to_source(const Eigen::MatrixXd& V) const { return frame.to_source(V); }
};

/// Returns the character of a file whose morph targets are an ARKit rig (match.is_arkit_rig()):
/// its shapes drive the kit's expressions directly; eyes and teeth parts stay rigid; markers
/// and portrait points are left empty (nothing to place them from without a fit).
Character character_from_blendshapes(const SourceMesh& src, const PreparedMesh& prep, const BlendshapeMatch& match,
                                     const std::vector<std::string>& kit_names);

/// Returns the character of a fit of prep's head (fit.rest = prep.fit_V): the fit's deltas,
/// markers and portrait points carried from the welded head onto every source vertex that
/// is welded to it (the others, e.g. eyes, teeth, the body, do not move).
Character character_from_fit(const SourceMesh& src, const PreparedMesh& prep, const FitResult& fit);

/// The name a character's mesh and node carry in its .glb (what Blender calls the object): the
/// source file's stem without its mesh extensions (head.obj.gz, head.rig.glb → head), runs of
/// anything but letters, digits, '-' and '_' made one '_', at most 63 bytes (Blender's limit);
/// "character" when nothing is left.
std::string character_mesh_name(const std::string& source_path);

/// The character file's version in extras.mien.version: 2 since copies may be written once
/// (sourceSameAccessor). read_character refuses a newer one, naming it.
inline constexpr int kCharacterFileVersion = 2;

/// Writes a character as a .glb (atomically): positions in metres in the kit's orientation
/// (y up, facing +z), the source's UVs and material names, 52 ARKit camelCase morph targets
/// (a one-sided ARKit shape is the sum of the kit's two halves), the mesh named
/// character_mesh_name(c.source_path), and extras.mien (frame,
/// markers, portrait points, anchors, landmarks, source vertex map). `as_read` (optional) is set
/// to what read_character returns for the file written, parsed from the bytes written (not read
/// back from the file): the studio poses a fitted head as it will open from its cache.
void write_character(const std::string& path, const Character& c, const Mesh& source_mesh, Character* as_read = nullptr);

/// Which vertices write_character writes once: same[v] is the lowest vertex at exactly v's
/// position (#V×3) whose rows of every `deltas` matrix (#V×3 each) equal v's, else v.
std::vector<int> same_vertices(const Eigen::MatrixXd& V, const std::vector<Eigen::MatrixXd>& deltas);

/// Reads a .glb written by write_character. Throws InvalidInput naming the file when it is not
/// one (no extras.mien) or its parts disagree. (load_character in mien/import also takes any
/// mesh file with ARKit blendshapes.)
Character read_character(const std::string& path, const std::vector<std::string>& kit_names);

/// read_character's work on a .glb already read (read_gltf, or parse_gltf of the bytes being written);
/// `path` names it in errors.
Character character_from_gltf(const GltfMesh& g, const std::vector<std::string>& kit_names, const std::string& path);

/// Places a character's mesh (read_gltf of a file write_character wrote: vertices in metres in the
/// kit's frame) where its source file had it: node 0's rotation and translation map the kit's frame
/// to the file's, in metres (the file's positions × frame.scale / 100; rigid, as both are metres).
/// The vertices, morph targets and an animation of the weights are left as they are, so a consumer
/// (Blender, three.js, assimp) shows the rest shape, every target and every frame where the file had
/// the head, and mien's readers still read the rig. Returns false, with g unchanged, when g has no
/// extras.mien.frame (a .glb that is not a character mien wrote: it is in its own frame already);
/// throws InvalidInput naming `path` when that frame is malformed (not a head silently left at the origin).
bool place_in_source_frame(GltfMesh& g, const std::string& path);

/// True when a .glb file carries extras.mien (a character mien wrote).
bool is_character_file(const std::string& path);

}  // namespace mien
