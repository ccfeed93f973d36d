#pragma once
// View-dependent lines of a posed face seen from the front (+z): silhouettes (contours where
// the surface turns away from the viewer) and the nose's side lines, projected to x–y.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <limits>
#include <string>
#include <vector>

#include "mien/draw/draw.h"

namespace mien {

/// A polyline on a mesh surface: 3D points with the surface normal at each.
struct SurfaceCurve {
  std::vector<Eigen::Vector3d> points;   ///< cm.
  std::vector<Eigen::Vector3d> normals;  ///< unit.
  std::vector<Eigen::Vector3d> gradients;  ///< level curves: surface gradient of g (else empty).
  bool closed = false;
};

/// Returns the mesh-edge silhouette of V, F seen from +z: every edge between a front-facing
/// (normal·z > 0) and a back-facing triangle, chained into polylines (split where more than two
/// meet). V: #V×3 cm, F: #F×3 counter-clockwise from outside. Boundary edges are not included.
std::vector<SurfaceCurve> contour_edges(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

/// Returns the level set {g = 0} of a per-vertex function g (#V) over the triangles of F with
/// mask[f] true (empty mask = all): each triangle crossing zero gives one segment between its
/// two edge crossings (linear interpolation), chained into polylines. N: #V×3 vertex normals,
/// interpolated the same way; gradients are the mean of the adjacent triangles' ∇g (1/cm).
/// The interpolated silhouette is g = n·z.
std::vector<SurfaceCurve> level_curves(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                       const Eigen::VectorXd& g, const Eigen::MatrixXd& N,
                                       const std::vector<bool>& mask = {});

/// A view-dependent line other than the silhouette: the level set n·z = level on the triangles
/// whose corners all project into `box`, kept where the surface normal n has n·facing ≥
/// min_facing (e.g. facing = −y keeps the underside of the jaw) and where n·z rises in the
/// direction `rising` (the side of a fold toward the lit front, not the crease beyond it):
/// Up = +y, TowardMidline = toward x = 0 (the face kit's midline).
struct LevelLine {
  enum class Rising { Any, Up, TowardMidline };
  double level = 0.5;
  Eigen::AlignedBox2d box;  ///< portrait space, cm; empty = everywhere.
  Eigen::Vector3d facing = Eigen::Vector3d::Zero();  ///< zero = no normal test.
  double min_facing = 0;
  Rising rising = Rising::Any;
  std::string kind = "nose";
  std::string name = "nose_side";  ///< the strokes' name ("jaw", "nose_side").
  double width = 0.05;      ///< peak stroke width, cm.
};

struct SilhouetteOptions {
  bool interpolated = true;   ///< zero set of the vertex normals' n·z (smooth) vs mesh edges.
  bool visibility = true;     ///< drop parts hidden behind nearer surface (z-buffer test).
  double pixel = 0.04;        ///< z-buffer pixel size for the visibility test, cm.
  double min_length = 0.8;    ///< drop polylines shorter than this after clipping, cm.
  int smoothing = 3;          ///< Laplacian smoothing passes on the projected polylines.
  double width = 0.075;       ///< peak stroke width of the silhouette, cm.
  double min_y = -std::numeric_limits<double>::infinity();  ///< drop points below this y (cm).
  double min_loop_size = 1.0;    ///< drop closed loops whose box diagonal is below this, cm.
  double max_turn = 1.75;        ///< split polylines where they turn by more than this, radians.
  std::vector<LevelLine> lines;  ///< further lines (the jaw, the nose's sides).
  /// Polygons (portrait space) inside which nothing is drawn, grown by exclude_margin (cm):
  /// the eye and mouth openings, whose inner contours the feature strokes already draw.
  std::vector<std::vector<Eigen::Vector2d>> exclude;
  double exclude_margin = 0.25;
};

/// Returns the projected, visible silhouette strokes of V, F seen from +z (kind "silhouette")
/// and the strokes of every opt.lines entry. V: #V×3 cm, F: #F×3.
/// Widths taper toward the ends and are heavier on the side facing away from the light.
std::vector<Stroke> silhouette_strokes(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                                       const SilhouetteOptions& opt = {});

}  // namespace mien
