#pragma once
// Feature-point (marker-driven) mesh deformation, after Kshirsagar et al. 2000: a linear operator,
// precomputed once per face mesh, maps marker displacements to vertex displacements.
#include <Eigen/Core>
#include <vector>

namespace mien {

enum class RbfKernel { Linear /* φ(r) = r, biharmonic */, Cubic /* φ(r) = r³ */ };

class MarkerDeformer {
 public:
  /// rest: #V×3 rest positions of the face mesh. markers: vertex ids of the M markers.
  /// anchors: vertex ids held still (e.g. the back of the head), so motion does not spread
  /// past the face. Builds the RBF interpolant (kernel + linear polynomial) on the markers'
  /// and anchors' rest positions and folds it into a #V×M operator.
  /// movable: the vertices allowed to move (e.g. those any expression moves); empty = all.
  MarkerDeformer(const Eigen::MatrixXd& rest, const std::vector<int>& markers,
                 const std::vector<int>& anchors = {}, RbfKernel kernel = RbfKernel::Linear,
                 const std::vector<int>& movable = {});
  /// The same with the markers' rest positions given (M×3): points on the surface that need
  /// not be vertices (a coarse mesh has fewer vertices near a lid than the layout has markers).
  /// Markers (and anchors) at the same position are one centre of the interpolant, asked to
  /// move by the mean of their displacements (an anchor's is zero): the least-squares answer
  /// for one point given several values. Throws SolverError when fewer than 4 distinct,
  /// non-coplanar centres remain.
  MarkerDeformer(const Eigen::MatrixXd& rest, const Eigen::MatrixXd& marker_points,
                 const std::vector<int>& anchors = {}, RbfKernel kernel = RbfKernel::Linear,
                 const std::vector<int>& movable = {});

  /// Returns the vertex displacements (#V×3) for marker displacements dM (M×3).
  Eigen::MatrixXd displacements(const Eigen::MatrixXd& dM) const;
  /// Returns rest + displacements(dM), #V×3.
  Eigen::MatrixXd deform(const Eigen::MatrixXd& dM) const;
  /// Writes rest + displacements(dM) into V (resized to #V×3); no allocation when V fits.
  void deform_into(const Eigen::Ref<const Eigen::MatrixXd>& dM, Eigen::MatrixXd& V) const;

  const Eigen::MatrixXd& rest() const { return rest_; }
  int num_markers() const { return static_cast<int>(op_.cols()); }

 private:
  Eigen::MatrixXd rest_;
  std::vector<int> movable_;  ///< vertex of each operator row.
  Eigen::MatrixXf op_;  ///< #movable×M: float halves the memory traffic of the hot product.
};

/// Chooses up to n well-spread vertices among `candidates` by farthest-point sampling.
std::vector<int> farthest_point_sample(const Eigen::MatrixXd& V, const std::vector<int>& candidates, int n);

}  // namespace mien
