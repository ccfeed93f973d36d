#pragma once
// Wavefront OBJ: positions, polygons (triangles and quads alike), UVs and material groups.
#include <Eigen/Core>
#include <string>
#include <vector>

namespace mien {

/// A polygon mesh as an OBJ holds it. Faces are stored compressed (CSR): face f has corners
/// face_start[f] .. face_start[f+1]-1 in `corner_v` (vertex ids) and `corner_uv` (UV ids, or -1).
struct Mesh {
  Eigen::MatrixXd V;              ///< #V×3 positions (cm for the face kit).
  Eigen::MatrixXd UV;             ///< #UV×2 texture coordinates (may be empty).
  std::vector<int> face_start{0}; ///< #F+1 offsets into the corner arrays.
  std::vector<int> corner_v;      ///< vertex id of each corner.
  std::vector<int> corner_uv;     ///< UV id of each corner, -1 when the face has none.
  struct Group {
    std::string material;  ///< `usemtl` name.
    int first_face;        ///< first face of the group; it runs to the next group's first face.
  };
  std::vector<Group> groups;  ///< material groups in face order.
  std::string mtllib;         ///< `mtllib` file name, empty if none.

  int num_faces() const { return static_cast<int>(face_start.size()) - 1; }
  /// Returns the faces fanned into triangles: #T×3 vertex ids.
  Eigen::MatrixXi triangles() const;
  /// Returns the triangles of faces [first, last) only.
  Eigen::MatrixXi triangles(int first_face, int last_face) const;
};

/// Reads an OBJ file, plain or gzip. Throws InvalidInput naming the file and line on
/// malformed content (bad numbers, indices out of range, faces with fewer than 3 corners).
Mesh read_obj(const std::string& path);

/// Parses OBJ text; `name` is used in error messages.
Mesh parse_obj(const std::string& text, const std::string& name);

/// Writes `mesh` with positions `V` (#V×3; defaults to mesh.V when empty) to `path`
/// atomically, keeping UVs, material groups and the mtllib reference; groups with no mtllib get
/// one written beside it (STEM.mtl, a grey material per group, names with spaces made one word).
/// Returns the path of that .mtl, empty when none was written. Throws InvalidInput naming
/// STEM.mtl, writing nothing, when it exists and mien did not write it.
std::string write_obj(const std::string& path, const Mesh& mesh, const Eigen::MatrixXd& V = {});

/// The .mtl write_obj(path, mesh) writes beside the OBJ (empty when none). Throws what write_obj
/// would throw for it, writing nothing: a command writing several files checks them all first.
std::string check_obj_writable(const std::string& path, const Mesh& mesh);

/// Throws InvalidInput naming `mtl_path` when a file is there that mien did not write (every .mtl
/// mien writes starts with "# written by mien"); `used_by` is the file that names it.
void refuse_foreign_mtl(const std::string& mtl_path, const std::string& used_by);

}  // namespace mien
