#pragma once
// Optimal-step non-rigid ICP (Amberg, Romdhani, Vetter, CVPR 2007): one affine transform per
// source vertex, a stiffness term on neighbouring transforms, closest-point data terms and
// landmark terms, solved for a falling stiffness schedule with a sparse Cholesky.
#include <Eigen/Core>
#include <functional>
#include <vector>

namespace mien {

class SurfaceSearch;

struct NicpProblem {
  Eigen::MatrixXd X;                  ///< #n×3 source vertices, already aligned to the target.
  Eigen::MatrixXi F;                  ///< #T×3 source triangles (their edges carry stiffness).
  std::vector<int> landmark_vertex;   ///< source vertex of each landmark.
  Eigen::MatrixXd landmark_target;    ///< #L×3 where each landmark must go.
  Eigen::VectorXd landmark_weight;    ///< #L, relative (1 = normal).
  std::vector<bool> data_allowed;     ///< #n: vertex may take closest-point terms (empty = all).
  std::vector<double> stiffness{50, 20, 8, 3, 1.5};  ///< α schedule (scale-free units).
  double landmark_beta = 10;          ///< β at the first step.
  int iterations = 3;                 ///< closest-point rounds per α.
  double max_distance = 2;            ///< pairs farther than this (source units) are dropped.
  double max_normal_angle = 60;       ///< degrees.
};

struct NicpResult {
  Eigen::MatrixXd X;             ///< #n×3 registered source vertices.
  std::vector<bool> matched;     ///< #n: vertex had a closest-point term at the last round.
  double mean_distance = 0;      ///< over matched vertices at the end.
  double p95_distance = 0;
};

/// Registers the source onto the target surface. progress(f) gets f ∈ [0,1]; returning false
/// cancels (the function then returns the current state with matched empty).
NicpResult nicp(const NicpProblem& problem, const SurfaceSearch& target, const std::function<bool(double)>& progress = {});

}  // namespace mien
