#pragma once
// Motion propagation (the paper's Section 6, after Zhang et al. 2003): a hierarchy of PCA
// models over parts of the portrait keeps an edited portrait face-like. Moving a few points
// moves the rest of their region, then the rest of the face, as real faces move.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "mien/io/layout.h"
#include "mien/mocap/frames.h"
#include "mien/pca/pca.h"

namespace mien {

/// Components per leaf of the hierarchy. The paper keeps 3 (≥ 90% of each leaf's variance). With
/// 3, a leaf fitted to a few dragged points moves the rest of its points along its few modes: the
/// lip leaf turned corners pulled in into the data's open "O" and pressed lips into moved corners,
/// and an eye leaf lowered the lower lid with a lid dragged shut. 6 is measured best by
/// `mien probes` (docs/ACCURACY.md).
constexpr int kLeafComponents = 6;

/// The propagation model's file format. A model read from an older format lacks what later ones
/// added (format 6: the upper lip's junctions), so it propagates as that older mien did.
constexpr uint32_t kPropagationFormat = 6;

/// What a model read from `format` lacks, in words a user can act on ("the upper lip's junctions (…)";
/// several joined by "; "), or "" when the format is kPropagationFormat or newer.
std::string propagation_format_lacks(uint32_t format);
/// "`path` was written by an older mien (propagation format F of 6): it lacks …", the one wording
/// the CLI, its demo and the studio use for an older database (what to do next is theirs to add).
std::string older_propagation_format(const std::string& path, uint32_t format);

/// A middle node of the hierarchy: a name and the leaf regions (layout regions) it joins.
struct MiddleNode {
  std::string name;
  std::vector<std::string> regions;
};

/// The default middle nodes: upper_face = both eyes and brows; lower_face = nose and both
/// lips (the nose base moves with the upper lip; measured in docs/ACCURACY.md).
std::vector<MiddleNode> default_hierarchy();

/// One node of the hierarchy: its portrait points and its own PCA over their coordinates.
struct PropagationNode {
  std::string name;          ///< the region name (leaves), the middle node's name, or "face".
  std::vector<int> points;   ///< portrait point indices, ascending.
  int parent = -1;           ///< index into PropagationModel::nodes; -1 at the root.
  std::vector<int> children; ///< indices into PropagationModel::nodes.
  /// Leaves only: the other leaves a layout curve joins this one with (the upper and lower lip
  /// share the lip outlines and their corners). In the Region scope a move in one also re-fits
  /// the others, in their common parent with that parent's other points held: a drawn stroke
  /// moves as one, and a mouth corner moves both lips.
  std::vector<int> linked;
  /// Leaves only: its points that a layout curve joins directly to a point of another leaf, ascending
  /// (the upper lip's four corners, where the lip outlines run on into the lower lip, and the lower
  /// lip's four points beside them). Empty in a database of format ≤ 5.
  std::vector<int> junctions;
  PcaModel pca;              ///< over the 2·#points coordinates (x0,y0,x1,y1,… of `points`), cm.
  /// The captured extent: each kept component's smallest and largest coefficient over the
  /// portraits the node was fitted on (k each). With PropagationOptions::bounded the fit's
  /// coefficients stay inside them. Empty (a database of format ≤ 4): unbounded.
  Eigen::VectorXd score_min, score_max;
};

/// How a node's projection works. δV is the node's part of the displacement being fitted: the
/// portrait minus the node's mean (default), or with `relative` the displacement from the
/// starting portrait (Zhang et al.'s δV; keeps uncorrelated edits, but measured worse in
/// docs/ACCURACY.md). At a node holding dragged points the fit is
///   min_c Σ_dragged r² + free_weight·Σ_others r² + prior·τ²·Σ c_i²/σ_i²,   r = B c − δV
/// (σ_i² = component variances, τ² = the node's unexplained variance per coordinate): with
/// free_weight → 0 and prior 1 this is the probabilistic-PCA estimate given the dragged points.
/// A node without dragged points projects its δV (every point weight 1, same prior).
/// How far a move propagates: the hierarchy's levels. Region: only the leaves holding moved
/// points and the leaves linked to them (PropagationNode::linked, with link_leaves; a lower-lip move
/// also the upper lip, PropagationOptions::relative_leaves); Half: also their middle node (upper or lower face) and its other leaves; Face: the
/// whole hierarchy, as in the paper's Algorithm 1.
enum class PropagationScope { Region, Half, Face };
/// Parses "region", "half" or "face"; throws InvalidInput otherwise.
PropagationScope parse_scope(const std::string& s);
/// Returns "region", "half" or "face".
std::string scope_name(PropagationScope s);

struct PropagationOptions {
  double free_weight = 1e-7;
  double prior = 0.1;
  bool relative = false;
  PropagationScope scope = PropagationScope::Region;  ///< measured best by `mien probes` (docs/ACCURACY.md)
  /// A move whose points all lie on one side of the midline holds the other side's points and
  /// the midline's (within 1 mm of x = 0) in every node it visits: a smirk stays a smirk (the
  /// data's mostly symmetric PCA would mirror it), and one corner pulled out stretches its half of
  /// the mouth instead of shifting the whole mouth sideways (the lip leaf's mouthLeft/Right mode).
  /// Not in the Face scope: the paper's whole-face prediction needs both sides free.
  bool one_sided = true;
  /// Region scope: a move in a leaf also re-fits the leaves linked to it (PropagationNode::linked:
  /// a mouth corner moves both lips), in their common parent with its other points held. Off by
  /// default: with only the dragged corners free, the 10-component lower-face fit extrapolates
  /// (a symmetric 4 mm smile drag lifted the lower lip 15 mm; docs/ACCURACY.md). Not stored in
  /// the database file (a run-time choice, like the studio's toggles).
  bool link_leaves = false;
  /// The prior's floor: λ is at least drag_noise_cm² (a drag is placed to about this precision).
  /// With 6 components a leaf keeps 99.8–100% of its variance, so prior·τ² all but vanishes and a
  /// small drag of a point the data hardly moves (the nose bridge) was met by large coefficients:
  /// 0.4 mm on the bridge moved the nose base 1.8 mm. 0: no floor. Not stored in the database
  /// file (a run-time choice). Measured in docs/ACCURACY.md.
  double drag_noise_cm = 0.0;
  /// Each node's coefficients stay within the data's captured extent (PropagationNode::score_min,
  /// score_max): the fit is a box-constrained least squares. Without it, pinned points in a
  /// configuration the data never shows (an upper lid closed point by point, each point pinned
  /// where it was put) were met by coefficients far past the data along modes of tiny variance,
  /// and the unpinned lower lid rose up to 3.6 cm (docs/ACCURACY.md, seventh round). Not stored
  /// in the database file (a run-time choice).
  bool bounded = true;
  /// The local prediction (propagate_local), Region scope: a move in one of these leaves also
  /// predicts the leaves linked to it (PropagationNode::linked) from the similar frames, as
  /// link_leaves does both ways. {"lower_lip"}: the lower lip rides on the jaw, which pulls the
  /// upper lip and the corners (upper_lip's points) along: the ghost-watching user's median 7 → 6
  /// drags (40 and 120 targets), the probes and the regions protocol kept (docs/ACCURACY.md, the
  /// study's twelfth round). Not the other way for a corner (local_link_from_middle): corners pulled
  /// in are a pucker or an opening jaw alike, and the frames near on them open the lower lip
  /// (pucker's jawOpen 0.08 → 0.29). On by
  /// default (the studio's Similar, the study's thirteenth round: 7 → 6 drags on 40, 80 and 120
  /// targets). Not stored in the database file (a run-time choice).
  std::vector<std::string> local_link_from = {"lower_lip"};
  /// The same for these leaves, except that a move of their junction points only (the corners,
  /// PropagationNode::junctions) links nothing: a drag of the upper lip's middle predicts the lower
  /// lip too. The ghost-watching user spent 3.1 of its first 6 drags on the mouth where it needed more
  /// than 5 (1.6 where it needed 5 or fewer), an upper-lip drag leaving the lower lip to a drag of its
  /// own: with the link its median is 5 drags on 40, 80 and 120 targets (6 without), the probes
  /// unchanged; an earlier region's face area in the regions protocol moves more (98% → 82% within
  /// 0.1 mm; docs/ACCURACY.md, the study's fifteenth round). Not stored in the database file.
  std::vector<std::string> local_link_from_middle = {"upper_lip"};
  /// The local prediction, Region scope: a lower-lip move (local_link_from's link) finds its similar
  /// frames on the fixed points and, weighed by this per squared coordinate, on where the upper lip's
  /// free points are now: of the frames alike on one dragged point (a near tie), those that move the
  /// other lip least, not the data's smiling open mouths (probe lip_point_down: smile 0.52 → 0.13;
  /// Similar's probes 41 → 42 of 44, 805 of 880 held out; the default user's 40 targets: median 5,
  /// reached 92 → 98%, within 5 drags 55 → 60%; docs/ACCURACY.md, the study's twentieth round).
  /// 0.001 leaves the probe failing, 0.004 costs the study. 0: the search on the fixed points only.
  double local_link_hold = 0.002;
  /// The local prediction: a one-sided move (one_sided's: every moved point on one side of the
  /// midline) weighs the other side's fixed points, which one_sided holds where they are, by this in
  /// its search for similar frames and in their regression (their coordinates scaled by its square
  /// root): the data's faces are mostly symmetric, so frames alike on a held, unedited other side are
  /// frames where the moved side has not moved either. 1: every fixed point alike; 0: the move's own
  /// side and the midline only. The other side stays held either way. Not stored in the database file.
  double local_other_side = 1;
  /// Region scope, propagate(): a move in one of these leaves predicts the rest of the leaf as a
  /// displacement from the start (δV relative to `from`, whatever `relative` says), then the leaves
  /// linked to it (PropagationNode::linked) too, in their common parent with its other points held,
  /// again as a displacement: how the data move those points with this leaf, from where the face is.
  /// {"lower_lip"}: the lower lip rides on the jaw. Its middle point dragged 19.2 mm down was fitted from
  /// the data's mean (the lip spread sideways, as the data's wide-open mouths) and the upper lip and
  /// corners stayed at rest: the solve smiled 0.42 beside the jaw (probe lip_point_down); with this,
  /// 0.10 (probes from the neutral 37 → 39 of 44, held out 733 → 739 of 880; docs/ACCURACY.md, the
  /// study's sixteenth round). Not in the local prediction (propagate_local): there the lower lip's
  /// frames are the ghost-watching user's best guess (with it its median went 5 → 7 drags). Not stored
  /// in the database file (a run-time choice).
  std::vector<std::string> relative_leaves = {"lower_lip"};
};

/// The hierarchy: leaves (one per layout region), middle nodes, the root "face".
struct PropagationModel {
  std::vector<PropagationNode> nodes;  ///< leaves first, then middle nodes, the root last.
  PropagationOptions options;
  uint32_t format = kPropagationFormat;  ///< the file's format when read (older: rebuild the database for what it lacks)

  /// Fits every node's PCA on portraits (#frames×2P, cm), keeping leaf_k, mid_k, root_k
  /// components (each capped at the node's dimension). Leaves are the layout's regions; every
  /// region must belong to exactly one middle node, else InvalidInput.
  static PropagationModel fit(const Eigen::MatrixXd& portraits, const Layout& portrait, int leaf_k = kLeafComponents,
                              int mid_k = 10, int root_k = 20,
                              const std::vector<MiddleNode>& middle = default_hierarchy());

  /// Returns `from` (1×2P) with the `moved` points set to their positions in `to` (1×2P) and
  /// the motion propagated through the hierarchy (Algorithm 1) within options.scope: the moved
  /// points stay exactly where `to` puts them, the `pinned` points exactly where `from` has
  /// them (both are hard constraints of every node's fit), the others follow. A point in both
  /// lists is moved. Throws InvalidInput on bad sizes or indices.
  Eigen::RowVectorXd propagate(const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                               const std::vector<int>& moved, const std::vector<int>& pinned = {}) const;

  /// Returns the nodes Algorithm 1 visits for these moved points, in order: from each leaf
  /// holding a moved point, up before down (no higher than options.scope allows), each node
  /// once. In the Region scope: the moved points' leaves (with link_leaves, also their linked
  /// leaves, and when that is more than one leaf their common parent first, fitted with its other
  /// leaves' points held).
  /// Empty when nothing moved.
  std::vector<int> visit_order(const std::vector<int>& moved) const;
  /// Returns the leaves holding moved points, with (Region scope, link_leaves) their linked leaves, ascending.
  std::vector<int> region_leaves(const std::vector<int>& moved) const;

  /// Returns x (1×2P) with node `n`'s free points replaced by the projection of the node's
  /// δV (x − base if options.relative, else x − mean) onto its truncated PCA space, fitted so
  /// the `fixed` points (a flag per portrait point) are matched closely. Fixed points are
  /// returned unchanged. base: 1×2P, the portrait before the move.
  Eigen::RowVectorXd project_node(int n, const Eigen::RowVectorXd& x, const Eigen::RowVectorXd& base,
                                  const std::vector<char>& fixed) const;
  /// The same with δV relative to `base` or not, whatever options.relative says.
  Eigen::RowVectorXd project_node(int n, const Eigen::RowVectorXd& x, const Eigen::RowVectorXd& base,
                                  const std::vector<char>& fixed, bool relative) const;

  /// propagate() with another prediction for the points it would move: the local Gaussian of
  /// the K captured portraits (`frames`, #F×2P, cm) nearest on the scope's fixed points (the
  /// moved and pinned ones and what one_sided holds, among the points of the visited nodes; the
  /// rest of the face, mostly at rest, would pick frames that look at rest), conditioned on them
  /// (their mean plus the regression of the rest on the fixed points over those K frames, ridge
  /// noise_cm² per coordinate). The
  /// hierarchy's PCA is global: one linear model for every face, so a drag predicts the rest of
  /// its scope as the average face would move, not as the faces that look like this one do.
  /// Which points move is the scope's, exactly as propagate() moves them (the points of the nodes
  /// visit_order visits), and in the Region scope also those of the leaves linked to a moved leaf
  /// named in options.local_link_from; the others stay where `from` has them. Throws InvalidInput
  /// on bad sizes or indices, or K < 2.
  Eigen::RowVectorXd propagate_local(const Eigen::MatrixXd& frames, int K, double noise_cm,
                                     const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                                     const std::vector<int>& moved, const std::vector<int>& pinned = {}) const;

  /// The points every node's fit holds for this move: the moved, the pinned, and with
  /// options.one_sided a one-sided move's other side and midline. Checks sizes and indices.
  std::vector<char> fixed_points(const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                                 const std::vector<int>& moved, const std::vector<int>& pinned) const;

  bool empty() const { return nodes.empty(); }
  int root() const { return static_cast<int>(nodes.size()) - 1; }
  /// Number of portrait points the model covers.
  int num_points() const;
  /// Returns the index of the node with this name, or -1.
  int find(const std::string& name) const;
  /// The model as bytes (BinaryWriter) and back; deserialize throws InvalidInput on bad bytes.
  std::string serialize() const;
  static PropagationModel deserialize(const std::string& bytes);
};

/// The local prediction's settings (PropagationModel::propagate_local) that `mien study`
/// measured: the 30 nearest frames, a 0.2 mm ridge; with the half scope the ghost-watching
/// user's median is 5 drags (docs/ACCURACY.md, the study's ninth round). The studio's "Similar"
/// toggle uses them.
inline constexpr int kLocalFrames = 30;
inline constexpr double kLocalNoiseCm = 0.02;

/// Returns `from` with only the `moved` points set to their positions in `to`: propagation off.
Eigen::RowVectorXd move_points(const Eigen::RowVectorXd& from, const Eigen::RowVectorXd& to,
                               const std::vector<int>& moved);

/// One row of the propagation measurement: one region's points moved to real target frames.
struct PropagationScore {
  std::string region;
  long trials = 0;
  double error_on_mm = 0;   ///< mean 2D error of all the other points to the target, mm.
  double error_off_mm = 0;  ///< the same with propagation off (they stay at the start portrait).
  double error_root_mm = 0; ///< baseline: the root node's projection alone (one PCA, no hierarchy).
  double error_mean_mm = 0; ///< baseline: the other points at the training frames' mean portrait.
};

/// Leave one take out: for each take, fits a model on the other takes' portraits; for every
/// stride-th frame of the held-out take, starts from `start` (1×2P, e.g. the neutral portrait),
/// moves one leaf region's points to the frame and scores the other points (mm), per region.
/// The last row is "all" (every trial). Needs at least two takes.
std::vector<PropagationScore> evaluate_propagation(const MotionFrames& frames, const Eigen::RowVectorXd& start,
                                                   const Layout& portrait, int stride = 10,
                                                   const PropagationOptions& opt = {}, int leaf_k = kLeafComponents,
                                                   int mid_k = 10, int root_k = 20,
                                                   const std::vector<MiddleNode>& middle = default_hierarchy());

}  // namespace mien
