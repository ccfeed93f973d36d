#pragma once
// Reading meshes people have: OBJ and PLY (mien's own readers), glTF/GLB (tinygltf), FBX, DAE
// and the other formats assimp reads. Its own target (mien_import): the core never links these.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "mien/character/source.h"  // SourceMesh

namespace mien {

/// Limits on what read_mesh accepts.
struct ImportLimits {
  long max_vertices = 2'000'000;  ///< a head needs far fewer; past this it is refused.
};

/// Reads a mesh file by its extension (.obj[.gz], .ply[.gz] (parse_ply), .gltf, .glb, and what
/// assimp reads: .fbx, .dae, .stl, .3ds, …). Throws InvalidInput with one line naming the file when it cannot
/// be read, has no polygons, holds NaN/Inf positions or too many vertices.
SourceMesh read_mesh(const std::string& path, const ImportLimits& limits = {});

/// Returns the character in a file: a rig .glb mien wrote (read_character), else a mesh whose
/// morph targets are ARKit blendshapes (driven directly). Throws InvalidInput naming the file
/// when it is neither (such a mesh needs `mien rig` first).
struct Character;
Character load_character(const std::string& path, const std::vector<std::string>& kit_names,
                         const FrameOptions& frame = {});

}  // namespace mien
