#pragma once
// The motion database: real frames (markers, portraits, weights), the PCA search space and
// whatever the runtime needs, in one versioned, checksummed file.
#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"
#include "mien/library/library.h"
#include "mien/mocap/frames.h"
#include "mien/pca/pca.h"
#include "mien/propagation/propagation.h"
#include "mien/search/ivf.h"
#include "mien/search/search.h"

namespace mien {

/// The PCA dimension used when none is given; chosen by leave-one-take-out error
/// (docs/ACCURACY.md, "Choosing k").
inline constexpr int kDefaultPcaDims = 12;
/// From this many frames nearest() searches the IVF index: below it the exact tree answers a
/// noisy query in ≤ 10 µs (10^5 frames), above it the tree's time grows past 20 µs.
inline constexpr int kApproximateSearchFrames = 250000;

struct BuildOptions {
  int pca_dims = kDefaultPcaDims;  ///< k; 0 = the smallest k keeping 95% of the variance.
};

struct Database {
  Layout marker_layout, portrait_layout;
  MotionFrames frames;
  std::vector<std::string> weight_names;  ///< expression names of frames.weights' columns.
  Eigen::RowVectorXd neutral_markers;     ///< 1×3M markers of the default face at rest.
  Eigen::RowVectorXd neutral_portrait;    ///< 1×2P portrait of the default face at rest.
  PcaModel pca;                           ///< 2P → k.
  Eigen::MatrixXd coeffs;                 ///< #frames×k PCA coefficients of the portraits.
  double far_distance = 0;  ///< largest per-point distance (cm) to the nearest frame beyond which a query is "far".
  PropagationModel propagation;           ///< hierarchical PCA for motion propagation (Section 6).
  ComponentLibrary library;               ///< k-means eye/mouth components (Section 5).
  /// Serialised payloads of other modules, by section name.
  std::map<std::string, std::string> sections;

  /// The KD-tree over coeffs, built on first use (and by load/build): exact.
  const KdTree& tree() const;
  /// The k frames nearest to PCA coefficients c (1×k): the exact tree, or for a database of
  /// kApproximateSearchFrames frames or more the IVF index (recall@3 0.996 at 10^6 frames with
  /// noisy queries, 3× faster: docs/PERFORMANCE.md). Load and build make the index.
  Neighbors nearest(const Eigen::RowVectorXd& c, int k) const;
  /// Builds the search indexes from coeffs (after they change): the exact tree, and the IVF
  /// index when the database has `approximate_from` frames or more.
  void build_index(int approximate_from = kApproximateSearchFrames);
  /// Drops the tree and the index (after coeffs change).
  void reset_tree() { tree_.reset(), ivf_.reset(); }
  /// Whether nearest() is approximate (the IVF index is built).
  bool approximate_search() const { return ivf_ != nullptr; }
  int size() const { return frames.size(); }
  int num_points() const { return portrait_layout.size(); }

 private:
  mutable std::shared_ptr<KdTree> tree_;
  std::shared_ptr<const IvfIndex> ivf_;
};

/// Builds a database from motion frames (the takes driving the default face). The frames are
/// taken by value: pass std::move(frames) to spare a copy (3.7 GB at 10^6 frames).
Database build_database(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                        MotionFrames frames, const BuildOptions& opt = {});

/// Refits the PCA space (and tree, threshold) of a database for a new k, keeping the frames.
void refit_search_space(Database& db, int pca_dims);

/// Writes the database file atomically (magic, version, checksum, sections).
void save_database(const std::string& path, const Database& db);

/// Reads a database file. Throws InvalidInput naming the file on a wrong magic, an unknown
/// version, a size or checksum mismatch (truncated or corrupt) or inconsistent content.
Database load_database(const std::string& path);
/// Parses the bytes of a database file; `path` names it in errors (load_database, fuzzing).
Database parse_database(const std::string& bytes, const std::string& path);

/// Returns the RMS per-point distance (cm) between two portraits (1×2P each).
double portrait_rms(const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& b);
/// Returns the largest per-point distance (cm) between two portraits (1×2P each).
double portrait_max_distance(const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& b);

}  // namespace mien
