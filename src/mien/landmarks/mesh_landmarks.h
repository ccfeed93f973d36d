#pragma once
// dlib's landmark detector as the fit's callback: finds the 68 landmarks on a mesh's frontal
// render (fit_character / detect_landmarks take it; the core itself never links dlib).
#include "mien/fit/fit.h"
#include "mien/landmarks/landmarks.h"

namespace mien {

/// Returns a callback running `detector` on a FrontalImage's shade (grey, or its colour when
/// it has one). The detector must outlive the callback.
LandmarkCallback mesh_landmark_callback(const LandmarkDetector& detector);

/// The same with dlib's default model, loaded on the first call (a mesh with its own ARKit
/// blendshapes is rigged without it, so a missing model file only matters to a fit). The
/// callback owns the detector; the load's IoError comes from that first call.
LandmarkCallback default_mesh_landmark_callback();

}  // namespace mien
