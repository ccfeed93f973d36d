#include "mien/import/rig_file.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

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
  // Landmarks given, or found on the renders of `s` (prepared as `p`; the orientation search may
  // replace `p`), then the fit. NoFaceFound's message does not name the file.
  auto landmarks_and_fit = [&](const SourceMesh& s, PreparedMesh& p) {
    FitLandmarks L;
    if (!options.landmarks_file.empty()) {
      // In the file's units and frame (vertex ids: the file's): snapped there, then carried.
      const FitLandmarks in_file = read_landmarks(options.landmarks_file, s.mesh.V, s.mesh.triangles());
      L = landmarks_from_points(p.frame.to_kit(in_file.points), p.fit_V, p.fit_F);
    } else if (options.landmarks.size() > 0) {
      if (options.landmarks.rows() != 68 || options.landmarks.cols() != 3)
        throw InvalidInput(path + ": landmarks must be 68×3, got " + std::to_string(options.landmarks.rows()) + "×" +
                           std::to_string(options.landmarks.cols()));
      L = landmarks_from_points(options.landmarks, p.fit_V, p.fit_F);
    } else {
      if (progress && !progress("finding landmarks", 0.01)) throw FitCancelled("cancelled");
      if (!detect) throw InvalidInput(path + ": no landmark detector and no landmarks given");
      try {
        L = detect_landmarks(p.fit_V, p.fit_F, detect, options.fit.render_pixel);
      } catch (const NoFaceFound& e) {
        if (!options.try_orientations) throw;
        // A head modelled facing away or sideways, Z-up without saying so, or lying in its file
        // (face up, face down, on its side, upside down): the frontal render sees its back, side
        // or crown. Each try is one render and one dlib pass: the 24 axis-aligned orientations,
        // the usual 8 (its up and the other of y and z, each with four facings) first.
        const std::string tried_up = p.frame.up, tried_facing = p.frame.facing;
        std::vector<std::string> ups = {p.frame.up, std::string(p.frame.up == "z" ? "y" : "z")};
        for (const char* u : {"y", "z", "-y", "-z", "x", "-x"})
          if (std::find(ups.begin(), ups.end(), u) == ups.end()) ups.push_back(u);
        bool found = false;
        for (const std::string& up : ups) {
          for (const char* facing : {"+z", "-z", "+x", "-x"}) {
            if (up == tried_up && facing == tried_facing) continue;
            FrameOptions f = options.frame;
            f.up = up;
            f.facing = facing;
            PreparedMesh q = prepare_mesh(s, f);
            try {
              L = detect_landmarks(q.fit_V, q.fit_F, detect, options.fit.render_pixel);
            } catch (const NoFaceFound&) {
              continue;
            }
            p = std::move(q);
            // The search decided what detect_frame was told; the note says what was tried first.
            if (p.frame.up_how == "given") p.frame.up_how = "where a face was found";
            p.frame.facing_how = "where a face was found";
            p.frame.note = (p.frame.note.empty() ? "" : p.frame.note + "; ") + "no face with up " + tried_up +
                           ", facing " + tried_facing;
            p.frame.reason = frame_reason(p.frame);
            found = true;
            break;
          }
          if (found) break;
        }
        if (!found)
          throw NoFaceFound("no face found on the mesh's renders in any of its 24 axis-aligned orientations (is it a head?)");
      }
    }
    return fit_character(kit, kit_dir, markers, portrait, p.fit_V, p.fit_F, &L, {}, options.fit, progress);
  };
  FitResult fit;
  try {
    fit = landmarks_and_fit(src, prep);
  } catch (const NoFaceFound& e) {
    // A head turned by its object's rotation (rotated in Blender and not applied: the file's
    // positions have it) shows a turned face, whose landmarks do not fit the kit's. The turn is
    // the rotation past its nearest axis rotation (Blender's OBJ import leaves 90° about x on the
    // object, which the frame rule already covers); fitted with it undone, the frame maps back.
    const Eigen::Matrix3d turn = src.object_rotation * nearest_axis_rotation(src.object_rotation).transpose();
    const bool auto_landmarks = options.landmarks.size() == 0 && options.landmarks_file.empty();
    if (!auto_landmarks || !options.try_orientations || is_axis_rotation(turn)) throw NoFaceFound(path + ": " + e.what());
    const Eigen::AngleAxisd aa(turn);
    char angle[96];
    std::snprintf(angle, sizeof angle, "%.0f° about (%.2f, %.2f, %.2f)", aa.angle() * 180 / M_PI, aa.axis()(0),
                  aa.axis()(1), aa.axis()(2));
    SourceMesh unturned = src;
    unturned.mesh.V = src.mesh.V * turn;  // each row turnᵀ·v
    PreparedMesh p = prepare_mesh(unturned, options.frame);
    try {
      fit = landmarks_and_fit(unturned, p);
    } catch (const NoFaceFound& e2) {
      throw NoFaceFound(path + ": " + e.what() + "; with its object's turn (" + angle + ") undone: " + e2.what());
    }
    p.frame.R = p.frame.R * turn.transpose();  // kit = s·R'·(turnᵀ·v) + t
    p.V = p.frame.to_kit(src.mesh.V);
    p.frame.note = (p.frame.note.empty() ? "" : p.frame.note + "; ") + "its object's turn (" + angle + ") undone";
    p.frame.reason = frame_reason(p.frame);
    prep = std::move(p);
  }
  out.character = character_from_fit(src, prep, fit);
  out.residuals = fit.residuals;
  return out;
}

}  // namespace mien
