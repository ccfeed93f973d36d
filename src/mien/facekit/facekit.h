#pragma once
// The blendshape face model: V = N + Σ w_i ΔE_i + Σ c_k ΔI_k (ICT-FaceKit by default).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "mien/io/obj.h"

namespace mien {

class FaceKit {
 public:
  /// Loads the neutral mesh, every expression shape listed in vertex_indices.json and up to
  /// `max_identities` identity shapes (identity000…) from an ICT-FaceKit FaceXModel folder.
  static FaceKit load(const std::string& dir, int max_identities = 20);

  /// Builds a kit from a neutral mesh and shapes given as full #V×3 position matrices.
  FaceKit(Mesh neutral, std::vector<std::string> expression_names,
          const std::vector<Eigen::MatrixXd>& expressions,
          const std::vector<Eigen::MatrixXd>& identities);

  const Mesh& neutral() const { return neutral_; }
  int num_vertices() const { return static_cast<int>(neutral_.V.rows()); }
  int num_expressions() const { return static_cast<int>(names_.size()); }
  int num_identities() const { return static_cast<int>(identity_deltas_.cols()); }
  const std::vector<std::string>& expression_names() const { return names_; }
  /// Vertices that at least one expression moves (the rest never move with expression).
  const std::vector<int>& moving_vertices() const { return active_; }
  /// Number of vertices of the face region (ICT: 9409, vertices 0..9408).
  int face_region_size() const { return face_region_; }
  void set_face_region_size(int n) { face_region_ = n; }
  /// Returns the face region's vertex ids, 0 .. face_region_size()-1.
  std::vector<int> face_region() const;

  /// Returns the rest shape of an identity: N + Σ c_k ΔI_k, #V×3 cm. `c` may be shorter
  /// than num_identities() (missing coefficients are 0).
  Eigen::MatrixXd identity_shape(const Eigen::VectorXd& c) const;

  /// Returns `rest` + Σ w_i ΔE_i, #V×3. w: num_expressions() weights.
  Eigen::MatrixXd pose(const Eigen::MatrixXd& rest, const Eigen::VectorXd& w) const;

  /// Adds Σ w_i ΔE_i to `V` in place (only the vertices some expression moves are touched).
  void add_expression(Eigen::MatrixXd& V, const Eigen::VectorXd& w) const;

  /// Returns the rows `ids` of pose(neutral, w) for every row of W: #W×(3·|ids|), xyz per id.
  Eigen::MatrixXd pose_vertices(const Eigen::MatrixXd& W, const std::vector<int>& ids) const;

  /// Returns the expression deltas of vertices `ids`: (3·|ids|)×num_expressions(), xyz per id.
  Eigen::MatrixXd expression_basis(const std::vector<int>& ids) const;

  /// Returns the index of an expression by name, or -1.
  int expression_index(const std::string& name) const;

 private:
  Mesh neutral_;
  std::vector<std::string> names_;
  int face_region_ = 9409;
  std::vector<int> active_;      ///< vertices moved by at least one expression.
  std::vector<int> active_row_;  ///< #V: row of a vertex in active_, or -1.
  Eigen::MatrixXf deltas_;       ///< (3·|active_|)×E, xyz interleaved per active vertex.
  Eigen::MatrixXf identity_deltas_;  ///< (3·#V)×I, xyz interleaved.
};

/// Maps ARKit-52 weights (#F×52, arkit_names() order) onto the kit's expressions (#F×E):
/// XxxLeft → xxx_L, XxxRight → xxx_R; BrowInnerUp and CheekPuff drive both sides;
/// names with no shape (TongueOut) are dropped.
Eigen::MatrixXd ict_from_arkit(const Eigen::MatrixXd& arkit, const std::vector<std::string>& names);

/// The inverse map for export: both-sided ARKit names take the mean of their two shapes.
Eigen::MatrixXd arkit_from_ict(const Eigen::MatrixXd& ict, const std::vector<std::string>& names);

/// Returns identity coefficients drawn from N(0,1) clipped to ±2 (the shapes are stored at +1σ).
Eigen::VectorXd random_identity(int num_identities, unsigned seed);

}  // namespace mien
