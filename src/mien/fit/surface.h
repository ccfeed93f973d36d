#pragma once
// Closest points on a triangle mesh (the fit's correspondence search), and mesh helpers.
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <vector>

#include "mien/fit/fit.h"

namespace mien {

/// Returns the closest point of triangle (a, b, c) to p, with its barycentric weights.
Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                    const Eigen::Vector3d& c, Eigen::Vector3d& bary);

/// Returns the exact closest point of mesh (V, F) to p, testing every triangle: for a few
/// queries on any mesh (SurfaceSearch is for many). Throws InvalidInput when F is empty or
/// indexes past V.
SurfacePoint closest_point_exhaustive(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::Vector3d& p);

/// Where a ray first meets a mesh: the point, and its distance along the ray's unit direction.
struct RayHit {
  SurfacePoint at;
  double distance = 0;
};

/// Returns the first triangle of (V, F) the ray from + t·dir (t > 0, dir of unit length) meets,
/// or nothing (Möller–Trumbore over every triangle; edge-on triangles are missed). Throws
/// InvalidInput when F indexes past V.
std::optional<RayHit> first_ray_hit(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const Eigen::Vector3d& from,
                                    const Eigen::Vector3d& dir);

/// A closest point found on a mesh.
struct ClosestPoint {
  SurfacePoint at;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< the triangle's unit normal.
  double distance = 0;
  bool on_boundary = false;  ///< the point lies on a boundary edge or vertex (an open border).
};

/// Closest points on a fixed triangle mesh: candidates are the triangles around the k nearest
/// vertices (KD-tree), tested exactly. Exact for reasonably even meshes; owns its data.
class SurfaceSearch {
 public:
  /// V: #V×3, F: #T×3. Throws InvalidInput on bad sizes or indices.
  SurfaceSearch(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, int k = 8);
  ~SurfaceSearch();
  SurfaceSearch(SurfaceSearch&&) noexcept;
  SurfaceSearch& operator=(SurfaceSearch&&) noexcept;

  /// Returns the closest point to p.
  ClosestPoint query(const Eigen::Vector3d& p) const;
  const Eigen::MatrixXd& vertices() const;
  const Eigen::MatrixXi& triangles() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Returns, per vertex, whether it lies on a boundary edge (an edge used by one triangle).
std::vector<bool> boundary_vertices(const Eigen::MatrixXi& F, int num_vertices);

/// Returns the unique undirected edges of F: #E×2, first < second.
Eigen::MatrixXi mesh_edges(const Eigen::MatrixXi& F);

}  // namespace mien
