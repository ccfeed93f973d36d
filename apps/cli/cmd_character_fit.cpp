// mien rig's fit path: a head without ARKit blendshapes gets the kit fitted to it.
#include "character.h"
#include "mien/core/errors.h"

namespace mien::cli {

Character fit_character_for_cli(const SourceMesh& src, const PreparedMesh&, const FaceKit&, const std::string&,
                                const std::string&) {
  // The fit (src/mien/fit) lands separately; until then only ARKit-blendshape meshes can be rigged.
  throw InvalidInput(src.path + ": has no ARKit blendshapes, and this build has no fit yet to rig it");
}

}  // namespace mien::cli
