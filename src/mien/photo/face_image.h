#pragma once
// Colour images of a face kit's faces, good enough for a landmark detector to read: skin with
// dark brows and lips, eyes with iris and pupil, a dark lash line on each lid, a dark mouth.
// For tests, synthetic checks and for finding landmarks on renders.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "mien/draw/render.h"
#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"

namespace mien {

/// Returns a per-vertex albedo (#V×3, RGB in [0,1]) for the kit's mesh: brows and lips are the
/// face-region vertices inside the portrait layout's closed brow and outer-lip curves (frontal
/// projection of the neutral; the inner-lip loop is left skin-free, darker); a lash line is the
/// skin within 1.2 mm of the eye curves (the lid margins); the ICT-FaceKit part ranges
/// (eyeballs, mouth socket, teeth) are coloured when the mesh has its 26,719 vertices.
/// `portrait`: layouts/portrait.csv. `clean_edges`: brows and lips made mirror-symmetric and
/// their lone vertices given back to the skin (the curves' own vertices sit on the polygons'
/// edges, and per-vertex colour spreads a lone one over its fan: a red spike below the right mouth
/// corner, drawn out by a smile). For pictures people look at (the overlay); the renders dlib reads
/// keep the edges as they were, which layouts/landmarks68.csv was voted on (cleaned, the synthetic
/// checks' figures move: a smile's face error 0.28 → 0.50 mm; docs/PHOTO.md, Session 11).
Eigen::MatrixXd kit_albedo(const FaceKit& kit, const Layout& portrait, bool clean_edges = false);

/// Returns the kit's triangles to render (#T×3): all of them, less ICT-FaceKit's lacrimal,
/// blend and occlusion shells (vertices 24591..25350), which would hide the irises, and its
/// lashes (25351..), which kit_albedo draws as a line on the lids.
Eigen::MatrixXi kit_render_triangles(const FaceKit& kit);

/// A camera for a render: pixel = scale · (R·X).xy with y flipped, + offset (weak
/// perspective, i.e. orthographic then scaled: x right, y down, pixels).
struct ImageCamera {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  ///< model → camera rotation.
  double scale = 1;                                 ///< pixels per cm.
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();  ///< pixel of the model origin.

  /// Returns the pixel position of model points P (#P×3, cm): #P×2.
  Eigen::MatrixXd project(const Eigen::MatrixXd& P) const;
};

/// A rendered face: the colour image and the camera that maps the model into it.
struct FaceRender {
  RgbImage image;
  ImageCamera camera;
  std::vector<int> triangle;  ///< per pixel: the row of F seen there, or -1.
};

/// Renders mesh V (the kit's vertex order, cm) turned by R (model → camera) into a
/// width×height image, the face region (first `face_region` vertices) filling `fill` of the
/// image height, centred. F: #F×3 triangles. Albedo as for render_shaded. light: the direction
/// toward the light in the camera's frame (x right in the image); render_shaded's by default, from
/// the image's left (the subject's right side lit more).
FaceRender render_face(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXd& albedo,
                       int width, int height, const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity(),
                       int face_region = 9409, double fill = 0.75,
                       const Eigen::Vector3d& light = Eigen::Vector3d(-0.2, 0.3, 1.0));

}  // namespace mien
