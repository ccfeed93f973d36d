#pragma once
// A face the poser can pose: a rest mesh, its own expression deltas (the face kit's order) and
// where the markers and portrait points sit on it. The built-in identities and fitted or
// imported characters are the same type, so nothing downstream knows about ICT topology.
#include <Eigen/Core>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "mien/character/blocked_shapes.h"
#include "mien/io/obj.h"

namespace mien {

class FaceKit;
struct Layout;

/// A point on a mesh: a vertex (v = {i, i, i}, w = {1, 0, 0}) or barycentric in a triangle.
struct MeshPoint {
  std::array<int, 3> v{-1, -1, -1};
  std::array<double, 3> w{1, 0, 0};
  static MeshPoint at_vertex(int i) { return {{i, i, i}, {1, 0, 0}}; }
  /// Returns the point on positions V (#V×3).
  Eigen::RowVector3d on(const Eigen::MatrixXd& V) const;
  /// Returns the corner with the largest weight (a vertex to drive when one is needed).
  int nearest_vertex() const;
};

/// Per-vertex expression displacements, stored for the vertices some expression moves.
class ExpressionDeltas {
 public:
  ExpressionDeltas() = default;
  /// names: E expression names (the kit's order). deltas: E matrices of #V×3 displacements (cm).
  /// Vertices whose displacement never exceeds `tol` in any expression are dropped.
  ExpressionDeltas(std::vector<std::string> names, const std::vector<Eigen::MatrixXd>& deltas,
                   double tol = 0);
  /// The same from a packed basis: (3·|active|)×E, xyz interleaved per active vertex.
  ExpressionDeltas(std::vector<std::string> names, int num_vertices, std::vector<int> active,
                   Eigen::MatrixXf basis);

  int num_vertices() const { return num_vertices_; }
  int num_expressions() const { return static_cast<int>(names_.size()); }
  const std::vector<std::string>& names() const { return names_; }
  /// Vertices some expression moves, ascending.
  const std::vector<int>& active() const { return active_; }
  const Eigen::MatrixXf& basis() const { return basis_; }
  /// Adds Σ w_e Δ_e to V (#V×3) in place; w: num_expressions() weights.
  void add_to(Eigen::MatrixXd& V, const Eigen::VectorXd& w) const;
  /// Sets V to rest + Σ w_e Δ_e writing only the active vertices: V must already equal `rest`
  /// elsewhere (a previous pose_into with the same rest), or have another size (then V = rest).
  void pose_into(const Eigen::MatrixXd& rest, const Eigen::VectorXd& w, Eigen::MatrixXd& V) const;
  /// Σ w_e Δ_e in the packed order pose_from_sum reads (BlockedShapes: int16 shapes, each entry
  /// within sum_error_bound(w) of the float basis, plus float rounding). Faces sharing these deltas (the built-in
  /// identities) share one sum.
  void sum_into(const Eigen::VectorXd& w, Eigen::VectorXf& d) const;
  /// The largest int16 rounding error of an entry of sum_into(w) against the float basis (cm).
  double sum_error_bound(const Eigen::VectorXd& w) const { return shapes_.error_bound(w); }
  /// pose_into with the sum already made by sum_into.
  void pose_from_sum(const Eigen::MatrixXd& rest, const Eigen::VectorXf& d, Eigen::MatrixXd& V) const;
  /// Returns the #V×3 displacement of expression e at weight 1.
  Eigen::MatrixXd delta(int e) const;
  /// Returns the same deltas for vertices `map[i]` of this set as vertex i of a new one
  /// (e.g. welded fitting vertices → the source file's own vertices).
  ExpressionDeltas remapped(const std::vector<int>& map) const;

 private:
  /// V(active) = (base or V)(active) + Σ w_e Δ_e.
  void blend(const Eigen::MatrixXd* base, Eigen::MatrixXd& V, const Eigen::VectorXd& w) const;
  /// V(active) = (base or V)(active) + d.
  void apply(const Eigen::MatrixXd* base, const Eigen::VectorXf& d, Eigen::MatrixXd& V) const;
  std::vector<std::string> names_;
  int num_vertices_ = 0;
  std::vector<int> active_;
  Eigen::MatrixXf basis_;  ///< (3·|active|)×E: the shapes as given (delta, remapped, exports).
  BlockedShapes shapes_;   ///< the same, stored for the hot sum.
  std::vector<int> vertex_of_slot_;  ///< the mesh vertex of each slot of the sum.
  void index_slots();
};

/// A face ready to pose, in the face kit's frame (cm, y up, facing +z, subject's right at −x).
struct FaceRig {
  std::string name;
  Mesh mesh;  ///< topology, UVs, material groups; mesh.V is the rest shape.
  std::shared_ptr<const ExpressionDeltas> expressions;  ///< the kit's expressions, its order.
  std::vector<MeshPoint> markers;   ///< in the marker layout's order (empty: not placed).
  std::vector<MeshPoint> portrait;  ///< in the portrait layout's order (empty: not placed).
  std::vector<int> anchors;            ///< vertices the marker deformer holds still.
  const Eigen::MatrixXd& rest() const { return mesh.V; }
  int num_vertices() const { return static_cast<int>(mesh.V.rows()); }
  /// Marker positions on a posed copy V: 1×3M row, xyz per marker.
  Eigen::RowVectorXd marker_row(const Eigen::MatrixXd& V) const;
  /// Portrait points (frontal projection, x, y) on V: 1×2P row.
  Eigen::RowVectorXd portrait_row(const Eigen::MatrixXd& V) const;
  /// Throws InvalidInput (naming the rig) when sizes disagree or a point indexes past the mesh
  /// (markers and portrait points may be absent: a rig of the file's own blendshapes).
  void check(std::size_t num_markers, std::size_t num_portrait, int num_expressions) const;
};

/// The kit's expression deltas as one shared set (the built-in identities all use it).
std::shared_ptr<const ExpressionDeltas> kit_expressions(const FaceKit& kit);

/// Returns the rig of a built-in identity: the kit's mesh at identity `c` (empty = the default
/// face), the kit's deltas, the layouts' vertices as markers and portrait points.
FaceRig identity_rig(const FaceKit& kit, const std::shared_ptr<const ExpressionDeltas>& deltas,
                     const Layout& markers, const Layout& portrait, const std::vector<int>& anchors,
                     const std::string& name, const Eigen::VectorXd& c = {});

}  // namespace mien
