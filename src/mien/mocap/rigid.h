#pragma once
// Head-motion removal: rigid (rotation + translation) alignment by SVD (Kabsch).
#include <Eigen/Core>
#include <vector>

namespace mien {

struct RigidTransform {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::RowVector3d t = Eigen::RowVector3d::Zero();
  /// Returns X·Rᵀ + t for the rows of X (#X×3).
  Eigen::MatrixXd apply(const Eigen::MatrixXd& X) const;
};

/// Returns the proper rotation and translation minimising Σ‖R a_i + t − b_i‖² (A, B: #×3).
RigidTransform kabsch(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B);

/// Removes head motion from marker frames: each row of `frames` (#F×3M, xyz per marker) is
/// rigidly aligned to `reference` (1×3M) on the markers listed in `stable`, and the whole
/// frame is moved by that transform. Returns the aligned frames.
Eigen::MatrixXd remove_head_motion(const Eigen::MatrixXd& frames, const Eigen::RowVectorXd& reference,
                                   const std::vector<int>& stable);

}  // namespace mien
