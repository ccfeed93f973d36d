#pragma once
// Portrait drawing (paper Section 4): smooth variable-width strokes through the portrait's
// feature curves, the posed face's view-dependent silhouettes, optional detail strokes, SVG.
// Everything is in portrait space: cm, x toward the viewer's right (+x), y up.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "mien/io/layout.h"
#include "mien/io/obj.h"

namespace mien {

/// One pen stroke: a polyline with a width (cm) at every point.
struct Stroke {
  std::vector<Eigen::Vector2d> points;  ///< portrait space, cm, y up.
  std::vector<double> widths;           ///< one per point, cm, > 0.
  bool closed = false;                  ///< the last point joins the first.
  bool filled = false;                  ///< the closed outline is filled (brows, irises).
  std::string kind;                     ///< "feature", "silhouette", "nose" or "detail".
  std::string name;                     ///< the layout curve ("eye_left"), or "iris_left", ….
};

/// A whole portrait: its strokes and their bounding box (cm, widths included).
struct Drawing {
  std::vector<Stroke> strokes;
  Eigen::AlignedBox2d bounds;
};

struct FeatureOptions {
  double width_scale = 1.0;  ///< multiplies every stroke width.
  bool irises = true;        ///< draw a filled iris inside each eye outline, clipped by the lids.
  bool nose_bridge = false;  ///< draw the nose's midline (off: the side lines stand for it).
  bool mouth_fill = true;    ///< fill the opening between the inner lip lines (grey).
  int samples = 8;           ///< spline samples per control-point span.
};

/// Returns smooth strokes through every curve of the layout (brows filled, eyes and lips closed,
/// the nose base tapered) from the portrait alone. portrait: 1×2P (x0,y0,…, cm), P = layout
/// size. Curves are centripetal Catmull-Rom splines through their control points; widths
/// vary along each stroke (cm). Throws InvalidInput when the sizes disagree.
std::vector<Stroke> feature_strokes(const Eigen::RowVectorXd& portrait, const Layout& layout,
                                    const FeatureOptions& opt = {});

/// Returns a centripetal Catmull-Rom spline through `pts` (each one on the result), with
/// `samples` points per span; closed curves wrap around (the first point is not repeated).
std::vector<Eigen::Vector2d> catmull_rom(const std::vector<Eigen::Vector2d>& pts, bool closed,
                                         int samples);

/// Returns true when q lies inside the polygon (winding number; either orientation) or within
/// `margin` (cm) of its outline. poly: vertices in order, the last joining the first.
bool near_polygon(const Eigen::Vector2d& q, const std::vector<Eigen::Vector2d>& poly, double margin);

/// Returns the bounding box of the strokes, each point grown by half its width (cm).
Eigen::AlignedBox2d stroke_bounds(const std::vector<Stroke>& strokes);

/// Returns the triangles of a face kit mesh's skin, the surface the silhouettes are taken
/// from: the material groups M_Face and M_BackHead (ICT-FaceKit: faces 0..11143, without
/// eyes, teeth, lashes), or every face when the mesh has neither group. Result #T×3.
Eigen::MatrixXi skin_triangles(const Mesh& mesh);

struct DrawOptions {
  double detail = 0;         ///< level of detail strokes in [0, 1] (0 = none, 1 = every candidate).
  bool silhouettes = true;   ///< head outline, jaw line and nose side lines from the mesh.
  double neck = 11.0;        ///< draw the outline down to this far (cm) below the nose's lowest point.
  FeatureOptions features;
};

/// Returns the whole portrait: feature strokes from `portrait` (1×2P, cm), and from the posed
/// mesh V (#V×3, cm), F (#F×3; e.g. the kit's face and head triangles) the visible silhouette,
/// the jaw line and the nose's side lines, plus detail strokes at opt.detail. The portrait
/// points are frontal projections of mesh vertices, so both line up. Empty F: features only.
Drawing draw_portrait(const Eigen::RowVectorXd& portrait, const Layout& layout, const Eigen::MatrixXd& V,
                      const Eigen::MatrixXi& F, const DrawOptions& opt = {});

struct SvgOptions {
  int size = 800;            ///< pixels of the image's longer side.
  double margin = 0.06;      ///< blank border, as a fraction of the drawing's longer side.
  bool background = true;    ///< paint a white background.
  Eigen::RowVectorXd control_points;  ///< optional 1×2P portrait drawn as small red dots.
};

/// Returns an SVG document of the drawing: each stroke as a filled outline of its varying
/// width (filled strokes also filled inside), y flipped so up is up; `bounds` sets the view.
std::string svg_of(const Drawing& drawing, const SvgOptions& opt = {});

/// Writes svg_of(drawing, opt) to `path` atomically. Throws IoError when it cannot be written.
void write_svg(const std::string& path, const Drawing& drawing, const SvgOptions& opt = {});

}  // namespace mien
