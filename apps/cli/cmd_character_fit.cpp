// mien rig's fit path: a head without ARKit blendshapes gets the kit fitted to it.
#include <cstdio>

#include "character.h"
#include "common.h"
#include "mien/character/rig.h"
#include "mien/core/errors.h"
#include "mien/fit/fit.h"
#include "mien/landmarks/mesh_landmarks.h"

namespace mien::cli {

Character fit_character_for_cli(const SourceMesh& src, const PreparedMesh& prep, const FaceKit& kit,
                                const std::string& data, const std::string& landmarks) {
  FitLandmarks L;
  if (!landmarks.empty()) {
    // The CSV is in the file's units and frame (vertex ids: the file's): snap there, then carry.
    const FitLandmarks in_file = read_landmarks(landmarks, src.mesh.V, src.mesh.triangles());
    L = landmarks_from_points(prep.frame.to_kit(in_file.points), prep.fit_V, prep.fit_F);
  } else {
    std::fprintf(stderr, "finding landmarks on a frontal render (dlib) ...\n");
    const LandmarkDetector dlib;
    try {
      L = detect_landmarks(prep.fit_V, prep.fit_F, mesh_landmark_callback(dlib));
    } catch (const NoFaceFound& e) {
      throw NoFaceFound(src.path + ": " + e.what() + "; give 68 landmarks with --landmarks L.csv");
    }
  }
  FitResult fit;
  try {
    fit = fit_character(kit, facekit_dir(data), marker_layout(), portrait_layout(), prep.fit_V, prep.fit_F, &L, {}, {},
                        [](const std::string& stage, double f) {
                          progress("fitting (" + stage + ")", static_cast<long>(100 * f), 100);
                          return true;
                        });
  } catch (const NoFaceFound& e) {
    throw NoFaceFound(src.path + ": " + e.what());
  }
  std::fprintf(stderr, "\nfit: landmarks %.2f mm rms, surface %.2f mm mean, %.0f%% of the head covered, %.1f s\n",
               10 * fit.residuals.landmark_rms, 10 * fit.residuals.surface_mean, 100 * fit.residuals.coverage,
               fit.residuals.seconds);
  return character_from_fit(src, prep, fit);
}

}  // namespace mien::cli
