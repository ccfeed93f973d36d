#pragma once
// What the character subcommands share with solve and pose: reading --face, fitting a head.
#include <string>

#include "mien/character/rig.h"
#include "mien/facekit/facekit.h"

namespace mien::cli {

/// Reads a character for --face (a rig .glb, or a mesh with ARKit blendshapes), saying so on stderr.
Character load_face_file(const std::string& path, const FaceKit& kit);

/// Fits the kit to a prepared head (mien rig's path for meshes without ARKit blendshapes):
/// landmarks from `landmarks` (CSV in the file's units and frame) or found automatically.
Character fit_character_for_cli(const SourceMesh& src, const PreparedMesh& prep, const FaceKit& kit,
                                const std::string& data, const std::string& landmarks);

}  // namespace mien::cli
