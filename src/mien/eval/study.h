#pragma once
// A simulated posing study (the paper's user study, measured): a scripted user drags the worst
// control point onto its target, one drag at a time, until the face is as close as it gets.
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"
#include "mien/mocap/frames.h"
#include "mien/refine/refine.h"

namespace mien {

struct StudyOptions {
  int targets = 100;          ///< held-out target frames, spread evenly over the takes.
  int max_drags = 30;
  double tolerance_mm = 0.05; ///< success: face error within this of the exact portrait's error.
  SolverKind solver = SolverKind::Refine;
  unsigned seed = 1;
};

struct StudyVariant {
  std::string name;                 ///< e.g. "propagation on, from neutral".
  bool propagation = false;
  bool library_start = false;
  std::vector<int> drags;           ///< per target: drags used (max_drags+1 when it failed).
  std::vector<double> mean_error_after;  ///< mean face error (mm) after 0, 1, … max_drags drags.
  int successes = 0;
  double median_drags() const;
  double success_rate() const { return drags.empty() ? 0 : static_cast<double>(successes) / drags.size(); }
};

/// Runs the four variants (propagation on/off × start from neutral/from the best library
/// components) over held-out targets (leave one take out). The face error is the mean
/// face-region vertex error of the default face, mm.
std::vector<StudyVariant> run_study(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                                    const MotionFrames& frames, const StudyOptions& opt,
                                    const std::function<void(const std::string&)>& log = {});

/// Markdown: the summary table and the mean error after each drag.
std::string study_markdown(const std::vector<StudyVariant>& v);

}  // namespace mien
