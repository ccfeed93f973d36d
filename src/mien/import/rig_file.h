#pragma once
// A mesh file → a character, the whole `mien rig` path in one call (shared by the CLI and the
// studio): read, frame, then either its own ARKit blendshapes or a fit (landmarks given or found
// by a detector callback, so this target stays free of dlib).
#include <Eigen/Core>
#include <string>

#include "mien/character/rig.h"
#include "mien/fit/fit.h"
#include "mien/import/import.h"

namespace mien {

struct Layout;
class FaceKit;

struct RigFileOptions {
  FrameOptions frame;
  ImportLimits limits;
  bool force_fit = false;  ///< fit even when the file has ARKit blendshapes of its own.
  /// 68×3 landmarks in the kit's frame (cm) to fit with (snapped onto the head); empty: found
  /// with the detector. A studio edit of a fitted character's landmarks comes back this way.
  Eigen::MatrixXd landmarks;
  /// … or a CSV of them in the mesh file's own units and frame (vertex ids: the file's), as
  /// `mien rig --landmarks` takes them (read_landmarks' format).
  std::string landmarks_file;
  /// Landmarks found automatically and no face in the frame decided (+z facing, the file's or the
  /// height's up): try the other facings (-z, +x, -x) and the other up axis, then the head lying
  /// in its file (up -y, -z, x, -x): the 24 axis-aligned orientations, first found wins.
  /// For callers that were given no frame (the studio, mien rig without --up / --facing).
  bool try_orientations = false;
  FitOptions fit;
};

/// What rig_mesh_file made: the character and the source mesh (write_character needs it).
struct RiggedFile {
  Character character;
  SourceMesh source;
  BlendshapeMatch match;    ///< the file's morph targets against the kit's expressions.
  FitResiduals residuals;   ///< how well the fit went (zeros for a file's own blendshapes).
};

/// Rigs a mesh file: a file with an ARKit rig among its morph targets is driven by them (unless
/// force_fit or landmarks are given), any other head is fitted (`fit_character`). kit_dir: the
/// FaceXModel folder. Throws InvalidInput / IoError naming the file, NoFaceFound (naming the
/// file), FitCancelled when `progress` returns false.
RiggedFile rig_mesh_file(const std::string& path, const FaceKit& kit, const std::string& kit_dir, const Layout& markers,
                         const Layout& portrait, const LandmarkCallback& detect, const RigFileOptions& options = {},
                         const FitProgress& progress = {});
/// The same for a mesh already read (read_mesh with options.limits): `mien rig` reads first so
/// that a bad file is refused before the face kit is loaded.
RiggedFile rig_mesh(SourceMesh source, const FaceKit& kit, const std::string& kit_dir, const Layout& markers,
                    const Layout& portrait, const LandmarkCallback& detect, const RigFileOptions& options = {},
                    const FitProgress& progress = {});

}  // namespace mien
