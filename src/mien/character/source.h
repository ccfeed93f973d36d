#pragma once
// A mesh file's own frame and the face kit's: units, up axis, facing, the head of a full body,
// and the welding of seam-duplicated vertices. Everything a fit needs is in the kit's frame
// (cm, y up, face toward +z, subject's right at −x); results go back through SourceFrame.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "mien/io/obj.h"

namespace mien {

/// What a separate object of the file is, from its name (eyes and teeth are kept rigid).
enum class PartKind { Skin, Eye, Teeth, Other };
const char* part_kind_name(PartKind k);
/// Returns the kind an object's name suggests ("Eyeball_L" → Eye, "teeth_lower" → Teeth,
/// "eyelashes", "hair" → Other, anything else → Skin).
PartKind part_kind_from_name(const std::string& name);

/// A morph target (shape key, blendshape) as the file names it.
struct MorphTarget {
  std::string name;
  Eigen::MatrixXd delta;  ///< #V×3 displacement at weight 1, file units and frame.
};

/// A mesh as a file holds it: every object's vertices one after another, in the file's order
/// (OBJ: its `v` lines; glTF: node order, primitive order, accessor order; assimp: its mesh order),
/// positions in the file's own units and frame (node transforms applied).
struct SourceMesh {
  std::string path;
  Mesh mesh;  ///< positions, polygons, UVs (per corner), one material group per object/primitive.
  struct Part {
    std::string name;
    PartKind kind = PartKind::Skin;
    int first_face = 0, num_faces = 0;
    /// The rotation of its node's world transform (glTF, assimp), its scale aside: the rotation an
    /// object still had on it in the tool that wrote the file. Identity for OBJ and PLY.
    Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  };
  std::vector<Part> parts;            ///< the file's separate objects (OBJ: its material groups).
  std::vector<int> vertex_part;       ///< #V: the part of the first face using a vertex, -1 if none.
  std::vector<MorphTarget> morphs;    ///< over all vertices (zero outside their own object).
  std::string up_axis;                ///< "y" or "z" when the file says so, else empty.
  double cm_per_unit = 0;             ///< from the file's metadata (FBX, DAE), 0 = not stated.
  std::string format;                 ///< "obj", "ply", "gltf", "assimp".
  /// The rotation every skin part shares (Part::rotation), identity when they differ. Positions
  /// have it applied; a head turned by its object (rotated in Blender, not applied) is fitted with
  /// the turn undone when the file's frame shows no face (rig_mesh).
  Eigen::Matrix3d object_rotation = Eigen::Matrix3d::Identity();
};

/// True when R is a signed axis permutation (every entry within 1e-6 of 0 or ±1): a rotation
/// detect_frame's up and facing rules already cover.
bool is_axis_rotation(const Eigen::Matrix3d& R);
/// The signed axis permutation with determinant 1 nearest the rotation R (largest trace(Pᵀ·R)).
Eigen::Matrix3d nearest_axis_rotation(const Eigen::Matrix3d& R);


/// Overrides for frame detection; "auto" applies the rule in detect_frame.
struct FrameOptions {
  std::string units = "auto";   ///< m, dm, cm, mm, in, or auto
  std::string up = "auto";      ///< y, z, -y, -z, x, -x (the axis the top of the head points to), or auto
  std::string facing = "+z";    ///< +z (glTF's, OBJ's usual front), -z, +x, -x, or auto
};

/// The map from a file's frame to the kit's: kit = scale · R · source + t.
struct SourceFrame {
  double scale = 1;                                    ///< cm per file unit.
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();     ///< a signed axis permutation (a rotation).
  Eigen::RowVector3d t = Eigen::RowVector3d::Zero();   ///< cm.
  std::string units, up, facing;                       ///< what was decided.
  bool full_body = false;                              ///< the head was cut from a taller mesh.
  /// Why each was decided, in parts a caller may change (rig_mesh's search: "where a face was
  /// found"): "given", "file", "default", "tallest along z", "the nose's side"; the units part
  /// whole ("units cm (height 24.1 nearest a head's 25 cm)"); a note after them, or empty.
  std::string up_how, facing_how, units_text, note;
  std::string reason;  ///< one line: frame_reason of the parts (a rig file's own, as it was written).

  /// Returns V (#V×3, file frame) in the kit's frame, and back.
  Eigen::MatrixXd to_kit(const Eigen::MatrixXd& V) const;
  Eigen::MatrixXd to_source(const Eigen::MatrixXd& V) const;
  /// Displacements (no translation) to the file's frame.
  Eigen::MatrixXd delta_to_source(const Eigen::MatrixXd& D) const;
  Eigen::MatrixXd delta_to_kit(const Eigen::MatrixXd& D) const;
};

/// Decides a file's frame from its skin vertices (#V×3, file units) and the file's own hints
/// (up_hint "y"/"z"/"", cm_per_unit_hint 0 = none). The rule, in order:
///  * up: --up, else the file's metadata, else z when the z extent is over twice both others
///    (a standing body exported Z-up), else y.
///  * full body when the up extent is over 3× the front-back depth; the head is then the top
///    16% of the height (within 0.12·height of the top's axis).
///  * units: --units, else the file's metadata (unless it makes the height more than 5 times off
///    25 cm, or a body's 170 cm), else the power of ten (mm, cm, dm, m) that makes the head's
///    height nearest 25 cm (a body's: nearest 170 cm).
///  * facing: --facing, +z by default (glTF's front; OBJ, ICT, MakeHuman and MediaPipe face
///    +z too; a Z-up file's −y front becomes +z with its up axis); "auto" takes the side the
///    nose points to: the head vertex farthest from the vertical axis through the centroid of
///    the head's middle third of height, snapped to ±x/±z.
/// Throws InvalidInput on an option value it does not know or a degenerate (flat, empty) mesh.
SourceFrame detect_frame(const Eigen::MatrixXd& V, const FrameOptions& opt, const std::string& up_hint = "",
                         double cm_per_unit_hint = 0);

/// Returns the reason line of f's parts: "up y (file), units cm (given), facing +z (default)".
std::string frame_reason(const SourceFrame& f);

/// Vertices of the head region in the kit's frame (full bodies: the top of the body; heads: all).
std::vector<int> head_region(const Eigen::MatrixXd& Vkit, bool full_body);

/// Seam-duplicated vertices joined: `of[i]` is the welded id of vertex i, `first[w]` the
/// lowest source vertex of welded vertex w. Positions closer than tol are the same.
struct Weld {
  std::vector<int> of;
  std::vector<int> first;
  int size() const { return static_cast<int>(first.size()); }
};
Weld weld_vertices(const Eigen::MatrixXd& V, double tol);

/// A file's mesh ready to fit: every vertex in the kit's frame (file order), and the welded
/// skin of its head as a triangle mesh (what the fit takes).
struct PreparedMesh {
  SourceFrame frame;
  Eigen::MatrixXd V;              ///< #source V×3, kit frame, file order.
  Eigen::MatrixXd fit_V;          ///< #fit V×3: welded head skin, kit frame.
  Eigen::MatrixXi fit_F;          ///< #T×3 triangles of fit_V (polygons fanned).
  std::vector<int> fit_source;    ///< #fit V: the (lowest) source vertex of each fit vertex.
  std::vector<int> source_fit;    ///< #source V: its fit vertex, or -1 (outside the head, eyes, teeth).
  bool inside_out = false;        ///< the head's polygons were wound inward; fit_F is turned outward.
};

/// Normalises a file's mesh: detect_frame on the vertices its faces use, the head region,
/// seams welded (within 1e-4 of the head's size). Throws InvalidInput naming the file when the
/// head has no skin polygons.
PreparedMesh prepare_mesh(const SourceMesh& src, const FrameOptions& opt);

}  // namespace mien
