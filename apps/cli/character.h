#pragma once
// What the character subcommands share with solve and pose: reading --face.
#include <string>

#include "mien/character/rig.h"
#include "mien/facekit/facekit.h"

namespace mien::cli {

/// Reads a character for --face (a rig .glb, or a mesh with ARKit blendshapes), saying so on stderr.
Character load_face_file(const std::string& path, const FaceKit& kit);

}  // namespace mien::cli
