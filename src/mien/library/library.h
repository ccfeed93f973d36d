#pragma once
// The portrait component library (the paper's Section 5): k-means cluster centres of the
// left eye area, right eye area and mouth over the database's portraits. Picking a component
// replaces those points of the current portrait, placed by the part's own anchors (place()).
#include <Eigen/Core>
#include <string>
#include <vector>

#include "mien/io/layout.h"

namespace mien {

/// The result of k-means: centres, the label of every row, the objective after each step.
struct KMeansResult {
  Eigen::MatrixXd centres;        ///< K×D.
  std::vector<int> labels;        ///< #X: index of the nearest centre (lowest index on ties).
  std::vector<int> counts;        ///< K: rows per cluster.
  std::vector<double> objective;  ///< Σ squared distance to the assigned centre, after seeding
                                  ///< and after each Lloyd iteration (never increases).
  int iterations = 0;             ///< Lloyd iterations run (stops when no label changes).
};

/// Clusters the rows of X (#samples×D) into K groups: k-means++ seeding from `seed`, then
/// Lloyd iterations (at most max_iter). An empty cluster takes the row farthest from its
/// centre. Deterministic for a seed. Throws InvalidInput when K < 1 or K > #rows.
KMeansResult kmeans(const Eigen::MatrixXd& X, int K, unsigned seed, int max_iter = 300);

/// One category of components: its portrait points and K components (cluster centres).
struct ComponentCategory {
  std::string name;              ///< "left_eye_area", "right_eye_area" or "mouth".
  std::vector<std::string> regions;  ///< the layout regions it joins.
  std::vector<int> points;       ///< portrait point indices, ascending.
  Eigen::MatrixXd centres;       ///< K×2·#points: each row x0,y0,… of `points`, cm.
  std::vector<int> counts;       ///< K: database frames in each cluster.
};

/// The default categories: left eye area (left eye + left brow), right eye area, mouth
/// (upper + lower lip), each as (name, regions).
std::vector<std::pair<std::string, std::vector<std::string>>> default_categories();

struct ComponentLibrary {
  std::vector<ComponentCategory> categories;

  /// Fits K components per category by k-means on the portraits (#frames×2P, cm).
  /// Throws InvalidInput when a category's region is missing from the layout.
  static ComponentLibrary fit(const Eigen::MatrixXd& portraits, const Layout& portrait, int K = 10,
                              unsigned seed = 1,
                              const std::vector<std::pair<std::string, std::vector<std::string>>>& cats =
                                  default_categories());

  /// Returns `portrait` (1×2P) with category c's points replaced by component j, placed by its
  /// own anchors and scaled to this face: an eye area so that its eye corners land on the
  /// portrait's eye corners; the mouth with its corners' midpoint under the portrait's nose, as
  /// far below it as in the component's frames, never over the nose. `reference` (1×2P) is a
  /// portrait of the face the library was fitted on (the database's neutral portrait); the face's
  /// scale is the portrait's inner eye corner distance over the reference's. The one placement:
  /// the studio's click and drop, its thumbnails, `mien assemble` and the study all use it.
  /// Needs the layout's point names (eye corners, nose_base); a category without them keeps the
  /// centroid of the points it replaces (translation only). The rest of the portrait is kept.
  Eigen::RowVectorXd place(const Eigen::RowVectorXd& portrait, int category, int component,
                           const Eigen::RowVectorXd& reference, const Layout& layout) const;

  /// Returns the component's points (1×2·#points) translated so their centroid is at the origin.
  Eigen::RowVectorXd centred(int category, int component) const;

  bool empty() const { return categories.empty(); }
  /// Returns the index of the category with this name, or -1.
  int find(const std::string& name) const;
  /// The library as bytes (BinaryWriter) and back; deserialize throws InvalidInput on bad bytes.
  std::string serialize() const;
  static ComponentLibrary deserialize(const std::string& bytes);
};

}  // namespace mien
