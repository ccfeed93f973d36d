#pragma once
// A small software renderer: frontal orthographic z-buffer with Lambert shading, used for
// silhouette visibility, the detail strokes' edge detection, and (in colour, render_shaded)
// for images of faces that the landmark detector can read (photo tests, character fitting).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "mien/core/image.h"

namespace mien {

/// A frontal view of a mesh: depth, shade and triangle id per pixel, row 0 at the top.
struct FrontalImage {
  int width = 0, height = 0;
  Eigen::AlignedBox2d box;    ///< portrait-space area the image covers (cm).
  double pixel = 0;           ///< pixel size, cm.
  std::vector<float> depth;   ///< z of the nearest surface (cm); -inf where no surface.
  std::vector<float> shade;   ///< Lambert shade in [0, 1] (ambient + diffuse); 1 where empty.
  std::vector<int> face;      ///< triangle (row of F) seen, or -1.
  RgbImage color;             ///< render_shaded only: albedo · shade over the background.

  bool inside(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  int index(int x, int y) const { return y * width + x; }
  /// Returns the portrait-space centre of pixel (x, y) (x right, y up, cm).
  Eigen::Vector2d to_portrait(double x, double y) const;
  /// Returns the continuous pixel coordinates of a portrait-space point.
  Eigen::Vector2d to_pixel(const Eigen::Vector2d& p) const;
};

/// Returns the per-vertex normals of a triangle mesh (area-weighted, unit; zero for vertices
/// no triangle uses). V: #V×3, F: #F×3 counter-clockwise seen from outside. Result #V×3.
Eigen::MatrixXd vertex_normals(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);

/// Renders V, F seen from +z (orthographic onto x–y) over `box` with square pixels of `pixel`
/// cm: z-buffer, per-pixel interpolated normals, Lambert shade ambient + (1-ambient)·max(0,n·l).
/// light: direction toward the light (normalised inside). Throws InvalidInput on bad sizes.
FrontalImage render_frontal(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                            const Eigen::AlignedBox2d& box, double pixel,
                            const Eigen::Vector3d& light = Eigen::Vector3d(-0.4, 0.5, 1.0),
                            double ambient = 0.15);

/// Renders as render_frontal, and also a colour image: per-vertex albedo (#V×3, RGB in [0,1],
/// interpolated across triangles; empty = light grey skin) times the shade, over `background`
/// (RGB in [0,1]). Turn a mesh first (rotate V) for a non-frontal view. Result's `color` set.
FrontalImage render_shaded(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::MatrixXd& albedo,
                           const Eigen::AlignedBox2d& box, double pixel,
                           const Eigen::Vector3d& background = Eigen::Vector3d(0.35, 0.40, 0.45),
                           const Eigen::Vector3d& light = Eigen::Vector3d(-0.2, 0.3, 1.0), double ambient = 0.25);

/// Writes the shade as an 8-bit binary PGM (for looking at it), atomically.
void write_pgm(const std::string& path, const FrontalImage& image);

}  // namespace mien
