#include "mien/import/rig_file.h"

#include <string>

#include "mien/character/arkit.h"
#include "mien/core/errors.h"
#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"

namespace mien {

RiggedFile rig_mesh_file(const std::string& path, const FaceKit& kit, const std::string& kit_dir, const Layout& markers,
                         const Layout& portrait, const LandmarkCallback& detect, const RigFileOptions& options,
                         const FitProgress& progress) {
  if (progress && !progress("reading the mesh", 0)) throw FitCancelled("cancelled");
  return rig_mesh(read_mesh(path, options.limits), kit, kit_dir, markers, portrait, detect, options, progress);
}

RiggedFile rig_mesh(SourceMesh source, const FaceKit& kit, const std::string& kit_dir, const Layout& markers,
                    const Layout& portrait, const LandmarkCallback& detect, const RigFileOptions& options,
                    const FitProgress& progress) {
  RiggedFile out;
  out.source = std::move(source);
  const SourceMesh& src = out.source;
  const std::string& path = src.path;
  PreparedMesh prep = prepare_mesh(src, options.frame);
  std::vector<std::string> names;
  for (const auto& m : src.morphs) names.push_back(m.name);
  out.match = match_blendshapes(names, kit.expression_names());
  const BlendshapeMatch& match = out.match;
  if (options.landmarks.size() > 0 && !options.landmarks_file.empty())
    throw InvalidInput(path + ": landmarks given twice (points and a file)");
  if (match.is_arkit_rig() && !options.force_fit && options.landmarks.size() == 0 && options.landmarks_file.empty()) {
    out.character = character_from_blendshapes(src, prep, match, kit.expression_names());
    return out;
  }
  FitLandmarks L;
  if (!options.landmarks_file.empty()) {
    // In the file's units and frame (vertex ids: the file's): snapped there, then carried.
    const FitLandmarks in_file = read_landmarks(options.landmarks_file, src.mesh.V, src.mesh.triangles());
    L = landmarks_from_points(prep.frame.to_kit(in_file.points), prep.fit_V, prep.fit_F);
  } else if (options.landmarks.size() > 0) {
    if (options.landmarks.rows() != 68 || options.landmarks.cols() != 3)
      throw InvalidInput(path + ": landmarks must be 68×3, got " + std::to_string(options.landmarks.rows()) + "×" +
                         std::to_string(options.landmarks.cols()));
    L = landmarks_from_points(options.landmarks, prep.fit_V, prep.fit_F);
  } else {
    if (progress && !progress("finding landmarks", 0.01)) throw FitCancelled("cancelled");
    if (!detect) throw InvalidInput(path + ": no landmark detector and no landmarks given");
    try {
      L = detect_landmarks(prep.fit_V, prep.fit_F, detect, options.fit.render_pixel);
    } catch (const NoFaceFound& e) {
      if (!options.try_orientations) throw NoFaceFound(path + ": " + e.what());
      // A head modelled facing away or sideways, or Z-up without saying so: the frontal render
      // sees its back, side or crown. Each try is one render and one dlib pass.
      const std::string tried_up = prep.frame.up, tried_facing = prep.frame.facing;
      bool found = false;
      for (const std::string& up : {prep.frame.up, std::string(prep.frame.up == "z" ? "y" : "z")}) {
        for (const char* facing : {"+z", "-z", "+x", "-x"}) {
          if (up == tried_up && facing == tried_facing) continue;
          FrameOptions f = options.frame;
          f.up = up;
          f.facing = facing;
          PreparedMesh p = prepare_mesh(src, f);
          try {
            L = detect_landmarks(p.fit_V, p.fit_F, detect, options.fit.render_pixel);
          } catch (const NoFaceFound&) {
            continue;
          }
          prep = std::move(p);
          // The search decided what detect_frame was told; the note says what was tried first.
          if (prep.frame.up_how == "given") prep.frame.up_how = "where a face was found";
          prep.frame.facing_how = "where a face was found";
          prep.frame.note = (prep.frame.note.empty() ? "" : prep.frame.note + "; ") + "no face with up " + tried_up +
                            ", facing " + tried_facing;
          prep.frame.reason = frame_reason(prep.frame);
          found = true;
          break;
        }
        if (found) break;
      }
      if (!found)
        throw NoFaceFound(path + ": no face found on the mesh's renders facing +z, -z, +x or -x, up y or z (is it a head?)");
    }
  }
  FitResult fit;
  try {
    fit = fit_character(kit, kit_dir, markers, portrait, prep.fit_V, prep.fit_F, &L, {}, options.fit, progress);
  } catch (const NoFaceFound& e) {
    throw NoFaceFound(path + ": " + e.what());
  }
  out.character = character_from_fit(src, prep, fit);
  out.residuals = fit.residuals;
  return out;
}

}  // namespace mien
