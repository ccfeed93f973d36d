#pragma once
// Detail strokes (the paper's stage 2): edges of a shaded frontal image of the face found at
// several scales, chained into polylines and kept by importance above a level-of-detail cut.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <vector>

#include "mien/draw/draw.h"

namespace mien {

struct DetailOptions {
  double pixel = 0.05;                    ///< image pixel size, cm.
  std::vector<double> scales{1.5, 3.0, 6.0};  ///< Gaussian σ of each scale, pixels.
  double low = 0.04, high = 0.1;          ///< hysteresis thresholds on the scale-normalised gradient.
  double min_length = 0.6;                ///< drop chains shorter than this, cm.
  double feature_radius = 2.5;            ///< closeness falls to e^-1/2 at this distance, cm.
  double width = 0.045;                   ///< peak stroke width, cm.
  int smoothing = 6;                      ///< Laplacian passes on each polyline.
  Eigen::Vector3d light{0.0, 0.35, 1.0};  ///< toward the light: near-frontal keeps edges symmetric.
  Eigen::AlignedBox2d box;                ///< region to render (portrait space); empty = the mesh's box.
  double min_y = -std::numeric_limits<double>::infinity();  ///< ignore the image below this y, cm.
  std::vector<Eigen::Vector2d> features;  ///< feature points for closeness (e.g. the portrait's 71).
  /// Polygons (portrait space) inside which no detail is drawn, grown by exclude_margin (cm).
  std::vector<std::vector<Eigen::Vector2d>> exclude;
  double exclude_margin = 0.3;
};

/// One candidate detail line before the level-of-detail cut.
struct DetailCandidate {
  Stroke stroke;           ///< kind "detail".
  double length = 0;       ///< cm.
  double strength = 0;     ///< mean scale-normalised gradient along it, relative to the strongest.
  double closeness = 0;    ///< exp(−d²/2r²), d = mean distance to the nearest feature point.
  double importance = 0;   ///< in [0, 1]: √(L/(L+2 cm) · strength) · closeness, normalised.
  double scale = 0;        ///< σ (pixels) it was found at.
};

/// Returns every candidate detail line of V, F (frontal Lambert image, multi-scale edges with
/// non-maximum suppression and hysteresis, chained; duplicates across scales merged), sorted
/// by decreasing importance. V: #V×3 cm, F: #F×3 counter-clockwise.
std::vector<DetailCandidate> detail_candidates(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                               const DetailOptions& opt = {});

/// Returns the detail strokes with importance ≥ 1 − level: level 0 draws none, 1 draws every
/// candidate, and a higher level never draws fewer (a superset). Throws InvalidInput unless
/// 0 ≤ level ≤ 1.
std::vector<Stroke> detail_strokes(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, double level,
                                   const DetailOptions& opt = {});

}  // namespace mien
