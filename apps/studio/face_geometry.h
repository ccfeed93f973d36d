#pragma once
// What the renderer draws of one face, GL-free: its triangles (the drawn materials), per-vertex
// colours, vertex → triangle adjacency, the triangles and vertices expression can move, the
// marker vertices; and the positions + normals buffer updated from posed vertices. Built-in faces
// share the kit's geometry; a character has its own (another mesh, another vertex count).
#include <Eigen/Core>
#include <vector>

#include "mien/character/character.h"
#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"

namespace mien::studio {

struct FaceGeometry {
  using Tris = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
  int num_vertices = 0;
  Tris tris;
  std::vector<int> adj_start, adj_tri;  ///< CSR: triangles around each vertex.
  std::vector<int> moving_tris;         ///< triangles with a vertex that expression moves.
  std::vector<int> affected_verts;      ///< vertices of those triangles.
  std::vector<unsigned> marker_ids;     ///< a vertex per marker (empty: none placed).
  std::vector<float> colors;            ///< #V×3.
  /// Back faces may be culled: true for the kit (closed head, inward mouth); a character's
  /// winding and closure are unknown, so both sides are drawn.
  bool cull = true;
  /// Decimated heads over the same vertices, finest first, drawn while the view moves (the
  /// renderer's interactive LOD; at rest tris are drawn): edge collapses that keep one end
  /// (meshoptimizer's simplifier on the rest shape), so each of their vertices is one of the
  /// mesh's and follows the deformation exactly, with the full mesh's normals. lods[0] has about
  /// the lod_ratio asked for, each next level about kLodStep of the one before, down to about
  /// kLodMinTriangles (a head small on screen needs fewer: Renderer picks one per face by the
  /// head's size in pixels). Built once per geometry; empty: none.
  std::vector<Tris> lods;
  std::vector<std::vector<int>> lod_verts;  ///< per level, the vertices it uses, ascending.
  /// The drawn surface's area at rest (cm², every drawn triangle): with a level's triangle count,
  /// the mean area of its triangles.
  double area_cm2 = 0;
  static constexpr double kLodStep = 0.4;
  static constexpr int kLodMinTriangles = 4000;
  /// The largest mean triangle, in pixels², that a level may show (see lod_for).
  static constexpr double kLodMaxTrianglePx2 = 5.0;

  /// Returns the coarsest level of lods whose mean triangle covers at most kLodMaxTrianglePx2
  /// pixels² when the surface is seen at px_per_cm (pixels per cm at the head's distance);
  /// lods[0] if none does. -1 when there are no lods.
  int lod_for(double px_per_cm) const;

  /// The kit's: triangles without the eyelashes and eye-occlusion shells, colours by material,
  /// irises painted on the scleras.
  /// lod_ratio < 1: with a decimated head of about that fraction of the triangles (build_lod).
  static FaceGeometry of_kit(const FaceKit& kit, const Layout& markers, double lod_ratio = 1);
  /// A character's (or any rig's): every polygon, the kit's colours for the kit's material names,
  /// skin for any other; moving = the vertices its expressions move.
  static FaceGeometry of_rig(const FaceRig& rig, double lod_ratio = 1);

  /// Builds lods from the rest shape V: the first about `ratio` of the triangles (0 < ratio < 1;
  /// 1 or more: none), coarser ones after it. keep[t] (when not empty, one per triangle): 0
  /// simplify, 1 keep whole (the scleras: their painted irises), 2 leave out (the irises behind
  /// the opaque scleras).
  void build_lod(const Eigen::MatrixXd& V, double ratio, const std::vector<char>& keep = {});

  /// Writes V (#V×3) into buf (#V×6: position, normal) with area-weighted vertex normals;
  /// tri_normal (#T×3) keeps the triangle normals between calls. full = false updates only what
  /// expression can move (buf and tri_normal must hold a full update of the same face).
  /// Throws InvalidInput when V has another vertex count.
  void update(std::vector<float>& buf, Eigen::MatrixXf& tri_normal, const Eigen::MatrixXd& V, bool full) const;

  /// Writes V into buf for drawing lods[level]: the positions expression can move, and at the
  /// level's vertices normals area-weighted over the level's own triangles (the full mesh's
  /// normals carry detail that shows as blotches across the level's larger triangles). buf
  /// (#V×6) must hold a full update() of the same face; other normals are left as they are.
  void update_lod(std::vector<float>& buf, const Eigen::MatrixXd& V, int level) const;

  /// The triangles (three vertex ids each, into out) that may face the eye: every triangle but
  /// those whose normal points away from it by more than a margin (~3°, for rounding), so GL's
  /// back-face culling of the rest gives exactly the pixels of culling them all. buf and
  /// tri_normal as update() leaves them.
  void front_facing(const std::vector<float>& buf, const Eigen::MatrixXf& tri_normal, const Eigen::Vector3f& eye,
                    std::vector<unsigned>& out) const;
  /// The same for lods[level] (their normals from buf's positions).
  void lod_front_facing(const std::vector<float>& buf, const Eigen::Vector3f& eye, int level,
                        std::vector<unsigned>& out) const;
};

}  // namespace mien::studio
