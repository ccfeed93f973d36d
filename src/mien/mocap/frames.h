#pragma once
// Motion frames: what the database holds for each real captured frame.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"
#include "mien/io/livelink.h"

namespace mien {

struct MotionFrames {
  Eigen::MatrixXd markers;    ///< #F×(3·90): FRM_i, 3D virtual markers, xyz per marker, cm.
  Eigen::MatrixXd portraits;  ///< #F×(2·71): P_i, 2D control points, xy per point, cm.
  Eigen::MatrixXd weights;    ///< #F×E: the source blendshape weights W_i (face kit order).
  std::vector<int> take;      ///< #F: index into take_names.
  std::vector<int> frame;     ///< #F: frame number within its take.
  std::vector<std::string> take_names;

  int size() const { return static_cast<int>(markers.rows()); }
  /// Appends the frames of another set (take indices are renumbered).
  void append(const MotionFrames& other);
  /// Returns the frames whose take is (keep == true) or is not (keep == false) `take_index`.
  MotionFrames select_take(int take_index, bool keep) const;
  /// Returns the frames with the given row indices.
  MotionFrames rows(const std::vector<int>& idx) const;
};

/// Returns the 2D portrait of a posed mesh: frontal orthographic projection (x, y) of the
/// layout's vertices, 1×(2·#points).
Eigen::RowVectorXd portrait_of(const Eigen::MatrixXd& V, const Layout& portrait);

/// Returns the markers of a posed mesh: 1×(3·#markers).
Eigen::RowVectorXd markers_of(const Eigen::MatrixXd& V, const Layout& markers);

/// Drives the kit's default (neutral) face with a take and records the frames.
MotionFrames frames_from_take(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                              const Take& take);

/// Returns the portraits alone (#F×2·#points) of a take driving the default face.
Eigen::MatrixXd portraits_from_take(const FaceKit& kit, const Layout& portrait, const Take& take);

}  // namespace mien
