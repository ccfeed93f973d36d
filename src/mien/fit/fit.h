#pragma once
// Fitting the face kit to a character's own head mesh: 68 landmarks on the mesh, a similarity
// alignment of the kit to them, a non-rigid registration (optimal-step NICP, Amberg et al.
// 2007) to a dense correspondence, then the kit's expressions, markers and portrait points
// carried onto the character's own vertices. GL-free and dlib-free: automatic landmarks come
// through a detector callback (the dlib one lives in its own target).
//
// Frame: the mesh given to the fit is already in the kit's frame: cm, y up, face toward +z,
// the subject's right at −x (rig's import normalises units and axes; find_head crops a body).
#include <Eigen/Core>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "mien/core/similarity.h"

namespace mien {

class FaceKit;
struct Layout;
struct FrontalImage;

/// A point on a triangle mesh: triangle (row of F), barycentric weights, and the nearest of
/// the triangle's corners (for users who want a vertex id).
struct SurfacePoint {
  int triangle = -1;
  Eigen::Vector3d bary = Eigen::Vector3d(1, 0, 0);
  int vertex = -1;
  /// Returns the point on the mesh: Σ bary_k V(F(triangle, k)).
  Eigen::Vector3d on(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F) const;
};

/// The 68 dlib / iBUG landmarks on the character's mesh, in dlib order (0–16 jaw, 17–26
/// brows, 27–35 nose, 36–47 eyes, 48–67 mouth).
struct FitLandmarks {
  Eigen::MatrixXd points;              ///< 68×3, the mesh's frame (cm).
  std::vector<SurfacePoint> on_mesh;   ///< 68: where each lies on the character's mesh.
  std::string source;                  ///< "given" or "automatic".
};

/// A similarity x ↦ s·R·x + t (kit frame → character frame).
using Similarity = SimilarityTransform<3>;

/// How well the fit went, all distances in cm.
struct FitResiduals {
  double landmark_rms_similarity = 0;  ///< kit landmarks vs mesh landmarks after the similarity.
  double landmark_rms = 0;             ///< … after the non-rigid registration.
  double surface_mean = 0;             ///< registered kit skin vertices to the mesh surface, mean.
  double surface_p95 = 0;              ///< … 95th percentile.
  double coverage = 0;                 ///< fraction of the character's vertices given a kit point.
  double seconds = 0;                  ///< wall time of the whole fit.
};

/// The fitted character: everything the poser, the drawing and the exporters need.
struct FitResult {
  Eigen::MatrixXd rest;                       ///< #V×3: the character's own neutral (input V).
  Eigen::MatrixXi triangles;                  ///< #T×3: the character's triangles (input F).
  std::vector<std::string> expression_names;  ///< the kit's 53, in kit order.
  /// Expression displacements at weight 1: (3·#V)×53, xyz interleaved per vertex, cm.
  /// Posed vertices: rest + Σ_i w_i · deltas.col(i) reshaped #V×3.
  Eigen::MatrixXf deltas;
  std::vector<SurfacePoint> markers;   ///< 90, layouts/markers.csv order, on the character.
  std::vector<SurfacePoint> portrait;  ///< 71, layouts/portrait.csv order, on the character.
  FitLandmarks landmarks;              ///< the landmarks the fit used.
  Similarity similarity;               ///< kit → character alignment found from the landmarks.
  /// For each character vertex: the point of the kit's neutral it corresponds to (triangle of
  /// the kit's triangulated neutral), or triangle −1 where it has none (below the neck, …).
  std::vector<SurfacePoint> kit_point;
  std::vector<int> face_region;        ///< character vertices inside the kit's face region.
  Eigen::MatrixXd registered;          ///< the kit's skin vertices after NICP, #skin×3 (kit ids).
  FitResiduals residuals;

  int num_vertices() const { return static_cast<int>(rest.rows()); }
  /// Returns rest + Σ w_i Δ_i: #V×3. w: 53 weights in kit order.
  Eigen::MatrixXd pose(const Eigen::VectorXd& w) const;
};

/// Thrown when no face can be found on the mesh (no landmarks detected, a sphere, …).
struct NoFaceFound : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Thrown when the progress callback asks to stop.
struct FitCancelled : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Finds 68 landmarks in an image: returns 68×2 pixel coordinates (x right, y down, row 0 at
/// the top) of the largest face, or an empty matrix when it finds none.
using LandmarkCallback = std::function<Eigen::MatrixXd(const FrontalImage&)>;

/// Progress: stage name and fraction in [0, 1] of the whole fit; return false to cancel.
using FitProgress = std::function<bool(const std::string& stage, double fraction)>;

struct FitOptions {
  int nicp_iterations = 2;   ///< closest-point iterations per stiffness step.
  std::vector<double> stiffness{30, 5, 1};  ///< NICP α schedule (decreasing, scale-free).
  double landmark_weight = 1;  ///< NICP β at the first step (falls with α), landmarks given by hand.
  /// … for landmarks found by the detector, which are trusted less (measured on the test
  /// character: 0.110 relative error at 1, 0.087 at 0.2, 0.086 at 0.1; docs/CHARACTERS.md).
  double automatic_landmark_weight = 0.2;
  int identity_iterations = 4;  ///< ICP rounds of the kit's identity (PCA) fit; 0 skips it.
  double identity_regularisation = 1e-4;  ///< ridge on identity coefficients (per cm² residual).
  double max_distance = 2.0;   ///< closest-point pairs farther than this (cm × scale) are dropped.
  double max_normal_angle = 60;  ///< … or whose normals differ by more (degrees).
  double render_pixel = 0.08;   ///< cm per pixel of the frontal render for automatic landmarks.
  bool close_lids = true;  ///< scale each blink so the lids meet on the character's own eyes.
  /// Weight of the 17 jaw-line landmarks against the others (similarity and NICP). A frontal
  /// detector puts them on the silhouette, which slides with the view, not on fixed flesh.
  double jaw_weight = 0.5;
  bool scale_deltas = true;  ///< scale displacements by the similarity's scale (a bigger head moves more).
};

/// Returns the 68 landmark vertex ids of the kit's neutral (vertex_indices.json
/// idx_to_landmark_verts). dir: the FaceXModel folder. Throws InvalidInput if missing/broken.
std::vector<int> kit_landmark_vertices(const std::string& dir);

/// Reads 68 landmarks for a mesh from a CSV: `#` comments, an optional header, then 68 rows
/// of either a vertex id, or x,y,z, or index,x,y,z (positions in V's frame: the caller
/// converts file units first). Points are snapped onto the mesh. Throws InvalidInput naming
/// the file and line.
FitLandmarks read_landmarks(const std::string& path, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);
/// Builds FitLandmarks from 68×3 points by snapping each onto the mesh (source "given").
FitLandmarks landmarks_from_points(const Eigen::MatrixXd& P, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F);
/// Writes landmarks as index,x,y,z,vertex rows (atomically).
void write_landmarks(const std::string& path, const FitLandmarks& L);

/// Renders the mesh frontally, runs the detector and lifts the 68 points onto the surface
/// (the front-most surface under each pixel). Throws NoFaceFound when the detector finds none
/// or the points do not land on the mesh.
FitLandmarks detect_landmarks(const Eigen::MatrixXd& V, const Eigen::MatrixXi& F, const LandmarkCallback& detect,
                              double pixel = 0.08);

/// Returns the vertices of the head of a mesh in the kit frame (cm, y up, +z front): the whole
/// mesh when it is already head-sized, else the part above the neck of a standing body.
std::vector<int> find_head(const Eigen::MatrixXd& V);

/// Fits the kit to a character mesh (V #V×3, F #T×3, kit frame) and transfers its 53
/// expressions, the 90 markers and the 71 portrait points. `kit_dir` is the FaceXModel folder
/// (for the landmark ids). Landmarks: `given` if non-null, else found with `detect`.
/// Throws InvalidInput (bad mesh), NoFaceFound, FitCancelled, SolverError.
FitResult fit_character(const FaceKit& kit, const std::string& kit_dir, const Layout& markers,
                        const Layout& portrait, const Eigen::MatrixXd& V, const Eigen::MatrixXi& F,
                        const FitLandmarks* given, const LandmarkCallback& detect = {},
                        const FitOptions& options = {}, const FitProgress& progress = {});

}  // namespace mien
