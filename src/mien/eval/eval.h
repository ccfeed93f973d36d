#pragma once
// Accuracy protocol: leave-one-take-out over the takes, methods side by side, errors in mm.
#include <Eigen/Core>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"
#include "mien/mocap/frames.h"
#include "mien/poser/poser.h"
#include "mien/refine/refine.h"

namespace mien {

/// Mean, 95th percentile and max of a stream of non-negative errors, via a fine histogram
/// (bins of 1 µm up to 100 mm), so billions of vertex errors need no storage.
class ErrorStats {
 public:
  void add(double mm);
  void merge(const ErrorStats& o);
  double mean() const { return n_ ? sum_ / n_ : 0; }
  double max() const { return max_; }
  /// Returns the q-quantile (q in [0,1]) to within one bin (1 µm).
  double quantile(double q) const;
  long count() const { return n_; }
  /// Returns the fraction of errors ≤ x (the empirical CDF), to within one bin.
  double cdf(double x) const;

 private:
  static constexpr int kBins = 100000;
  static constexpr double kBin = 0.001;  // mm
  std::vector<long> hist_ = std::vector<long>(kBins + 1, 0);
  long n_ = 0;
  double sum_ = 0, max_ = 0;
};

struct EvalOptions {
  std::vector<double> noise_sigmas{0.0};  ///< Gaussian noise on every portrait coordinate, cm.
  int stride = 1;                         ///< evaluate every stride-th held-out frame.
  unsigned seed = 1;
  int K = 3;
  int pca_dims = 0;                       ///< 0: the database default.
  std::vector<std::string> methods{"neutral", "1nn", "knn", "oracle"};
  DeformerKind deformer = DeformerKind::Blendshapes;
  RefineOptions refine;       ///< for the "refine" method.
  int ridge_K = 20;           ///< for the "local-ridge" method.
  double ridge_alpha = 1e-2;
};

struct MethodResult {
  std::string method;
  double sigma = 0;
  ErrorStats face;                              ///< face-region vertex error, mm.
  std::map<std::string, ErrorStats> regions;    ///< per face area (brows, eyes, nose, mouth, cheeks, jaw).
  ErrorStats markers;                           ///< marker position error, mm.
  ErrorStats portrait;                          ///< 2D error, query vs portrait of the result, mm.
  double seconds = 0;                           ///< time spent in the method's solve + deformation.
  long frames = 0;
};

/// The face areas of the face region: each vertex takes the area of its nearest marker
/// (marker regions forehead/brow → brows, eye → eyes, nose, lip → mouth, cheek, chin/jaw → jaw).
std::vector<std::string> face_areas(const FaceKit& kit, const Layout& markers);

/// Runs leave-one-take-out: for each take, a database from the others, queries from the
/// held-out take's exact (or noisy) portraits, each method's face compared with the truth.
/// Methods: "neutral", "1nn", "knn" (the paper's K-blend), "oracle" (K neighbours by true
/// face-region distance), "deform-only" (true markers through the marker deformer),
/// "refine" (RefineSolver) and "local-ridge" (match_local_ridge, for marker databases).
std::vector<MethodResult> evaluate_loo(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                                       const MotionFrames& frames, const EvalOptions& opt,
                                       const std::function<void(const std::string&)>& log = {});

/// Renders results as a Markdown table (mean / p95 / max, mm).
std::string results_markdown(const std::vector<MethodResult>& r, bool regions = true);
/// Renders results as JSON text.
std::string results_json(const std::vector<MethodResult>& r);

}  // namespace mien
