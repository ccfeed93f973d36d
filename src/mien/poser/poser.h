#pragma once
// The runtime facade: a portrait in, the K nearest real frames blended, every face deformed.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "mien/character/character.h"
#include "mien/database/database.h"
#include "mien/deform/deform.h"
#include "mien/facekit/facekit.h"

namespace mien {

/// What the search found for one portrait.
struct Match {
  std::vector<int> frames;          ///< database rows used, nearest first.
  std::vector<double> distances;    ///< their distances in PCA space (cm).
  std::vector<double> weights;      ///< blend weights, summing to 1.
  Eigen::RowVectorXd markers;       ///< 1×3M blended markers (cm).
  Eigen::RowVectorXd expression;    ///< 1×E blended source weights, in [0,1].
  double distance_to_data = 0;      ///< largest per-point distance (cm) to the nearest frame's portrait.
  bool far = false;                 ///< distance_to_data beyond the database's far_distance.
};

/// Returns the K-nearest-neighbour inverse-distance blend for a portrait (1×2P, cm).
Match match_portrait(const Database& db, const Eigen::RowVectorXd& portrait, int K = 3);

enum class DeformerKind {
  Markers,     ///< the paper's route: blended markers drive a feature-point deformation.
  Blendshapes  ///< blended source weights evaluated on each face's own identity.
};

/// Parses "markers" or "blendshapes"; throws InvalidInput otherwise.
DeformerKind parse_deformer(const std::string& s);

/// One face being posed: its rig (a built-in identity or a character, the same type) and its
/// precomputed marker deformer.
struct Face {
  std::string name;
  Eigen::VectorXd identity;  ///< identity coefficients of a built-in face (empty otherwise).
  std::shared_ptr<const FaceRig> rig;
  Eigen::MatrixXd rest;      ///< #V×3 rest shape (rig->rest()).
  std::shared_ptr<const MarkerDeformer> deformer;
  Eigen::MatrixXd posed;     ///< #V×3 result of the last pose().
  const Mesh& mesh() const { return rig->mesh; }
};

/// Poses faces from portraits. Holds references to the database and kit: they must outlive it.
class Poser {
 public:
  Poser(const Database& db, const FaceKit& kit);
  Poser(const Poser&) = delete;  // holds references; copying would invite dangling
  Poser& operator=(const Poser&) = delete;

  /// Adds a built-in face with the given identity coefficients and returns its index.
  int add_face(const std::string& name, const Eigen::VectorXd& identity = {});
  /// Adds a character (or any rig) and returns its index. Throws InvalidInput when its
  /// expressions, markers or portrait points do not match the database's layouts.
  int add_rig(std::shared_ptr<const FaceRig> rig);
  void remove_face(int index);
  const std::vector<Face>& faces() const { return faces_; }

  /// Deforms every face for a match; the results are in faces()[i].posed.
  void pose(const Match& m, DeformerKind kind = DeformerKind::Markers);
  /// Returns the posed vertices of one face for a match without storing them.
  Eigen::MatrixXd posed(int face, const Match& m, DeformerKind kind = DeformerKind::Markers) const;

  const Database& database() const { return db_; }
  const FaceKit& kit() const { return kit_; }
  /// The anchor vertices every deformer holds still (spread over the kit's rigid back of head).
  const std::vector<int>& anchors() const { return anchors_; }

 private:
  void pose_into(const Face& f, const Match& m, DeformerKind kind, Eigen::MatrixXd& V) const;
  const Database& db_;
  const FaceKit& kit_;
  std::vector<int> anchors_;
  std::shared_ptr<const ExpressionDeltas> kit_deltas_;  ///< shared by every built-in face.
  std::vector<Face> faces_;
};

/// Returns the anchor vertices for a kit: vertices no expression moves, spread by
/// farthest-point sampling (n of them).
std::vector<int> default_anchors(const FaceKit& kit, int n = 48);

}  // namespace mien
