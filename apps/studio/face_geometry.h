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
  int num_vertices = 0;
  Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor> tris;
  std::vector<int> adj_start, adj_tri;  ///< CSR: triangles around each vertex.
  std::vector<int> moving_tris;         ///< triangles with a vertex that expression moves.
  std::vector<int> affected_verts;      ///< vertices of those triangles.
  std::vector<unsigned> marker_ids;     ///< a vertex per marker (empty: none placed).
  std::vector<float> colors;            ///< #V×3.
  /// Back faces may be culled: true for the kit (closed head, inward mouth); a character's
  /// winding and closure are unknown, so both sides are drawn.
  bool cull = true;

  /// The kit's: triangles without the eyelashes and eye-occlusion shells, colours by material,
  /// irises painted on the scleras.
  static FaceGeometry of_kit(const FaceKit& kit, const Layout& markers);
  /// A character's (or any rig's): every polygon, the kit's colours for the kit's material names,
  /// skin for any other; moving = the vertices its expressions move.
  static FaceGeometry of_rig(const FaceRig& rig);

  /// Writes V (#V×3) into buf (#V×6: position, normal) with area-weighted vertex normals;
  /// tri_normal (#T×3) keeps the triangle normals between calls. full = false updates only what
  /// expression can move (buf and tri_normal must hold a full update of the same face).
  /// Throws InvalidInput when V has another vertex count.
  void update(std::vector<float>& buf, Eigen::MatrixXf& tri_normal, const Eigen::MatrixXd& V, bool full) const;

  /// The triangles (three vertex ids each, into out) that may face the eye: every triangle but
  /// those whose normal points away from it by more than a margin (~3°, for rounding), so GL's
  /// back-face culling of the rest gives exactly the pixels of culling them all. buf and
  /// tri_normal as update() leaves them.
  void front_facing(const std::vector<float>& buf, const Eigen::MatrixXf& tri_normal, const Eigen::Vector3f& eye,
                    std::vector<unsigned>& out) const;
};

}  // namespace mien::studio
