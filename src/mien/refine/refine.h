#pragma once
// Past the paper: solvers that use the whole portrait, not only its nearest frames.
//   refine: blendshape weights in [0,1] whose portrait matches the query (bounded least squares
//           on the face kit's linear model), pulled toward the K-nearest-neighbour blend (the
//           data prior), with inequality constraints that keep eyelids and lips from crossing.
//   local ridge: for marker-only databases, an affine ridge regression from PCA coefficients to
//           markers over the K=20 nearest frames.
#include <Eigen/Core>
#include <mutex>
#include <string>
#include <vector>

#include "mien/database/database.h"
#include "mien/facekit/facekit.h"
#include "mien/poser/poser.h"
#include "mien/search/search.h"

namespace mien {

enum class SolverKind { Paper /* K=3 inverse-distance blend */, Refine };
/// Parses "paper" or "refine"; throws InvalidInput otherwise.
SolverKind parse_solver(const std::string& s);

struct RefineOptions {
  double prior_weight = 30.0;  ///< λ: pull toward the KNN blend (weight² vs cm²); chosen on held-out data.
  double ridge = 1e-4;         ///< μ: pull toward 0 (keeps unobservable weights quiet).
  int K = 3;                   ///< neighbours of the prior.
  int max_sweeps = 60;         ///< projected Gauss–Seidel sweeps of the bounded solve.
  /// Shape the prior by how the K-blend errs: λ(w−w₀)ᵀΣ⁻¹(w−w₀), Σ the covariance of
  /// (true − blended) weights over frames matched against other takes (normalised to mean
  /// variance 1). Off: λ‖w−w₀‖².
  bool prior_covariance = true;
  /// Deliberate edits: the points the user placed (dragged or pinned; passed to solve) weigh
  /// this many times an ordinary point in the portrait fit…
  double placed_weight = 10.0;
  /// …and every weight whose portrait motion falls mostly on placed points has its prior
  /// precision scaled toward this (1: unchanged; 0: no pull back at all; in proportion, full
  /// from a quarter of its motion on). The prior (mostly symmetric real frames) cannot undo the edit.
  /// The prior's covariance also stops coupling those weights to the others (its precision is
  /// split into the two blocks), so an edit does not spread to shapes the data merely correlates
  /// with it (a brow lowered is no frown).
  double placed_prior = 0.02;
  /// Weights whose name starts with one of these keep their prior whatever is placed: the
  /// portrait cannot tell them from others (gaze moves the lids as a blink does).
  std::vector<std::string> keep_prior = {"eyeLook"};
  /// Past the data (the query is "far"): scale the prior by (far distance / distance)², so the
  /// solve follows the portrait within the kit's [0,1] bounds instead of snapping back.
  bool follow_past_data = true;
  /// Local prior: each weight takes its prior from the K frames nearest on the part of the
  /// portrait it moves (its layout region; for the lips, the lips' half on its side, or both
  /// lips for a midline weight), so a smirk's or one brow's neighbours are not the symmetric
  /// frames nearest to the whole face, and a brow edit finds no frown in its prior. Only for
  /// deliberate edits (placed points given): a plain query keeps the whole-face prior.
  bool local_prior = true;
  /// The prior's candidates include the kit's rest pose (every weight 0) as one more frame, taking
  /// the farthest neighbour's place when nearer: in the whole-face search, and in the local groups
  /// the edit has not touched (no point placed or predicted; a touched part is being shaped toward an
  /// expression, and its prior stays the data's). No captured frame is the kit's neutral: each actor
  /// rests with their own eyes and lips, so the untouched neutral portrait (the kit's rest to 0.0000
  /// mm) took its three nearest frames' weights (eyeWide 0.145, and 0.02-0.10 of 30 other shapes), and
  /// a mouth edit gave the untouched eyes the frames nearest on them (eyeWide 0.24). With it, what the
  /// user has not touched is what the portrait shows (docs/ACCURACY.md, probes' twelfth round).
  bool rest_in_prior = true;
  /// Deliberate edits: a weight counts as the edit's own (its prior relaxed, see placed_prior)
  /// in proportion to reach_gain × the share of its squared portrait motion on placed points
  /// (capped at 1). A floor under that share, so that shapes that only touch the edited part keep
  /// their prior, was measured worse at every value tried (docs/ACCURACY.md, probes' second and ninth rounds).
  double reach_gain = 4.0;
  /// Deliberate edits: penalty weight on vertical gaze disparity, (eyeLookDown_L − eyeLookDown_R)²
  /// and the same for eyeLookUp (weight² vs cm², like λ). Real eyes look up and down together,
  /// so a lid dragged on one eye is a blink, not that eye alone looking down. 0: off.
  double gaze_conjugate = 1000.0;
  /// Deliberate edits with propagation off: the points of an edited region that the user left
  /// where they were (`stale` in solve) weigh this much in the portrait fit, not 1. They are not
  /// evidence that the region held still, only that nothing moved them: a mouth corner dragged up
  /// with the rest of the lip left in place is a smile on that side, not a corner that rose while
  /// the lip beside it stayed (which the kit meets by trading frown, stretch and dimple).
  /// Measured by `mien probes` (docs/ACCURACY.md). 1: they count as any point.
  double stale_weight = 0.3;
  /// Deliberate edits with propagation on: the points propagation moved from the placed ones
  /// (`predicted` in solve) weigh this much in the portrait fit. They are the data's guess of the
  /// rest of the part from the dragged points, and the kit often cannot draw the guess and the drag
  /// at once: fitted in full, the guess can outweigh the drag (lips pressed along the kit's rolls
  /// read as a puffed, wider mouth). 0.1 does more of what the probes mean and helps the study's
  /// portrait user, but costs its ghost-lookahead user and the half scope's local prediction, which
  /// rely on a good guess (docs/ACCURACY.md, probes' tenth round): not the default.
  double predicted_weight = 1.0;
  /// Deliberate edits: antagonist shapes, by name stem (each side's _L/_R pair, or the plain name),
  /// do not work against each other: a penalty antagonist_weight · w_a · w_b. The corner raiser and
  /// depressor of one side (mouthSmile/mouthFrown: zygomaticus vs depressor anguli oris) together
  /// move the corner sideways with no vertical motion, so a corner pulled out was met by smiling
  /// and frowning at once beside too little mouthStretch; the mouth shifted left and right at once
  /// narrows it (both corners pulled in), which no user means by a shift (docs/ACCURACY.md, probes'
  /// eighth round). The brow's lowerer (browDown: corrugator, procerus) against the outer raiser
  /// (lateral frontalis): a brow dragged up was met by browDown +0.20 beside the raise, lowering what
  /// the drag raised (docs/ACCURACY.md, probes' ninth round, later). Not against browInnerUp: the
  /// worried brow works the medial frontalis and the corrugator together, and the captured frames do
  /// too (pairing them raised the study's floor, every point placed, 0.104 -> 0.117 mm).
  std::vector<std::pair<std::string, std::string>> antagonists = {{"mouthSmile", "mouthFrown"},
                                                                  {"mouthLeft", "mouthRight"},
                                                                  {"browDown", "browOuterUp"}};
  /// …its weight (weight² units, like λ; 0: off). Measured by `mien probes`.
  double antagonist_weight = 3.0;
  /// Deliberate edits: pairs that cancel each other on the lips, so that together they draw little:
  /// jawOpen drops the lower lip 9.8 mm per unit, mouthClose shuts it again, and both at 0.28 move no
  /// lip point more than 1.5 mm (the corners 0.4 mm inward) while the chin, which the portrait does
  /// not draw, drops. Such a pair is a cheap way to meet a small residual: a pucker's corners pulled
  /// in were met with jawOpen 0.28 beside mouthPucker at its bound. The pair does not co-activate in
  /// an edit (a penalty ρ · w_a · w_b) unless the edit's points see its joint motion: ρ = unseen_weight
  /// · (1 − min(1, reach_gain × the share of the pair's squared joint motion on placed or predicted
  /// points)). With the lips placed (a real frame's lips-closed jaw drop) or predicted by propagation
  /// it is free, as the data uses it; the lips a drag leaves stale do not count (counting only the
  /// placed points held the study's users back: median 7 -> 9 drags from the neutral).
  /// Measured by `mien probes` and `mien study` (docs/ACCURACY.md, probes' twelfth round).
  /// Each side's smile with the pucker, and with the funnel, likewise: per unit the smile moves its
  /// corner (7.1, 10.5) mm, the pucker (−4.6, +2.2), the funnel (−3.4, 0), so together they cancel
  /// sideways and lift the corners (0.36 smile with 0.55 pucker: 5 mm). With propagation off, one
  /// lower-lip point dragged 19 mm down (the rest of the lip stale, the corners and upper lip untouched)
  /// opened the jaw and held the untouched corners up against it with such a pair: mouthSmile 0.36 on
  /// each side with the pucker from the neutral, 0.27-0.33 with the funnel from held-out frames. Placed
  /// or predicted corners see the pairs and free them (a corner lift, a symmetric smile with Similar's
  /// prediction), as the data uses them (docs/ACCURACY.md, probes' nineteenth round).
  std::vector<std::pair<std::string, std::string>> unseen_pairs = {
      {"jawOpen", "mouthClose"},     {"mouthSmile_L", "mouthPucker"}, {"mouthSmile_R", "mouthPucker"},
      {"mouthSmile_L", "mouthFunnel"}, {"mouthSmile_R", "mouthFunnel"}};
  double unseen_weight = 3.0;  ///< weight² units, like λ; 0: off.
  /// How much a predicted point counts toward seeing a pair with jawOpen (placed points count in full,
  /// and predicted points in full for the other pairs). The jaw's pair draws the lips closing over a
  /// dropped jaw, the chin undrawn: a little motion on every lip point (≤ 1.5 mm at 0.28 each), so a lip
  /// that propagation guessed around a dragged corner or a pucker saw it by its share and freed it, and
  /// the edit's small residuals on that guess were met by dropping the jaw: jawOpen +0.15–0.21 for a
  /// corner pulled down (hierarchy), up to +0.5 for a pucker (Similar). The smile's pairs are not
  /// discounted: their joint motion is the corners' lift, which a predicted corner shows outright (a
  /// corner pulled out needs them). 1: predicted points count as placed (Session 20's rule); 0: only
  /// placed points free the pair (cost a probe from the neutral). Measured by `mien probes` and `mien
  /// study` (docs/ACCURACY.md, probes' twenty-fourth round).
  double unseen_jaw_predicted = 0.25;
  /// Deliberate edits whose placed points all lie on one side of the midline (points within 1 mm of
  /// it aside): the untouched side's one-sided weights (_L or _R shapes, by where they move the
  /// portrait) keep their prior uncoupled from the other weights', as the edit's block is split off
  /// above. The data's errors are mostly symmetric, so the coupling carried the untouched side's
  /// state over: a brow edited first was held near the other brow's rest, 0.13 mm from what the user
  /// drew, and followed the drawing only once the other brow was edited (`mien study`, regions one
  /// after another: that earlier region moved 0.111 mm; split, 0.058; docs/ACCURACY.md, the study's
  /// tenth round).
  /// The edited weights' prior is then also their marginal over the weights of the region that mirrors
  /// an edited one (the other brow for one brow, the other eye for one eye): dropping the coupling alone
  /// left each edited weight its precision *given* its mirror twin at the prior, which the data's
  /// near-symmetric errors make much tighter than its own, so one brow point dragged up 3 mm reached a
  /// raise of 0.19 of the kit's 0.28. The lips' halves are one region and are not mirrored so: with them
  /// a corner lift was met by dimple and cheek puff beside the smile (docs/ACCURACY.md, probes'
  /// eighteenth round).
  bool split_sides = true;
  /// Deliberate edits with propagation off (stale points given): every weight the drag does not reach
  /// (reach ≤ 0.2, see reach_gain) has its prior precision raised by its shortfall below this, in the
  /// units of the prior's normalised precision, whose diagonal averages 1 (0: off): a weight the drag
  /// does not reach at all keeps at least this precision; one it reaches a little (reach in (0, 0.2],
  /// its prior scaled by d < 1) somewhat less (review18). The prior's precision is the data's
  /// confidence in its guess, so a weight the nearest frames guess poorly is left to the portrait
  /// (mouthPucker's 0.025): in a plain query every point is what the face shows, but in such an edit
  /// the portrait is the drag beside points left where they were, and a loose weight the drag does
  /// not reach took up the difference: one lower-lip point dragged 19 mm down opened the jaw, and the
  /// untouched corners were held up against it by mouthDimple 0.40 / 0.46 beside mouthPucker 0.47
  /// (each pair that holds them found cheap in turn: the smile, the dimples, the stretch). Measured
  /// by `mien probes` (docs/ACCURACY.md, probes' twentieth round).
  double unreached_floor = 1.0;
  /// …and, likewise, such a weight takes its local prior from its region's points the edit left
  /// untouched (neither placed, stale nor predicted; at least 2 of them), not from all of them: the
  /// drag says nothing of a weight it does not reach, and a lip with one point 19 mm below the rest
  /// (left stale) finds frames whose mouths pucker (mouthPucker 0.40 in the prior against 0.14 before
  /// the drag).
  bool unreached_local_prior = true;
  /// FaceHold: each held point's face (its vertices' mean squared motion, cm²) weighs this much in
  /// the fit, against a placed point's placed_weight (0: holds nothing). 0.3 is what the study's
  /// regions protocol settled on (`--hold-pinned`); every stronger hold measured cost reach
  /// (docs/ACCURACY.md, twenty-second round).
  double hold_weight = 0.3;
  /// FaceHold: hold the depth (z) of the held points' faces only, what the portrait cannot show;
  /// false: their whole 3D motion.
  bool hold_depth_only = true;
  /// FaceHold: the skin under a held point that this shape moves more than hold_free_mm (mm at weight
  /// 1) is not held (0, or an empty name: all of it is; a name the kit lacks is refused). The jaw's: a mouth corner's or the
  /// upper lip's face reaches onto the lower lip and the cheeks the jaw carries (638 of the upper
  /// lip's 952 vertices move over 5 mm with jawOpen, the chin ~30 mm), so a held upper lip held the
  /// jaw against a lower-lip drag and cost the regions protocol its reach; freed, the lips are held
  /// like the rest (docs/ACCURACY.md, twenty-third round).
  std::string hold_free_shape = "jawOpen";
  double hold_free_mm = 5.0;
};

/// Points whose 3D face is held (RefineSolver::solve): the face under each point (the face-region
/// vertices nearest to it at rest, within 1 cm) is pulled toward where `weights` put it, in depth
/// (RefineOptions::hold_depth_only) or in 3D. A frontal portrait draws only the image plane, so a
/// pinned point holds its face there but not in depth: later edits elsewhere change the weights the
/// portrait barely sees (jawForward, cheekPuff, the funnel) and move the pinned region's skin in
/// depth. `weights` holds one vector for every point, or one per point.
struct FaceHold {
  std::vector<int> points;
  std::vector<Eigen::VectorXd> weights;
  /// Each point's hold as a share of hold_weight (finite, >= 0), one per point; empty: 1 for every point.
  std::vector<double> scale;
  bool empty() const { return points.empty(); }
};

/// The points of the regions holding a placed point that are not placed themselves: what a
/// drag with propagation off leaves stale (RefineOptions::stale_weight). Indices ascending.
std::vector<int> stale_points(const Layout& portrait, const std::vector<int>& placed);

/// The refine solver for a database built on a face kit: the portrait of the default face is
/// p(w) = p0 + Bp·w, so fitting w to a query is a small (E-dimensional) quadratic program.
class RefineSolver {
 public:
  /// Keeps references to `db` and `kit`: both must outlive the solver.
  RefineSolver(const Database& db, const FaceKit& kit, RefineOptions opt = {});
  RefineSolver(const RefineSolver&) = delete;  // holds references to the database and the kit
  RefineSolver& operator=(const RefineSolver&) = delete;

  /// Returns the match for a portrait (1×2P, cm): the prior's frames and weights, with
  /// `expression` and `markers` replaced by the refined solution. `placed`: the points the
  /// user placed (see RefineOptions::placed_weight); empty for a plain query.
  /// `stale`: points the user left behind in an edited region with propagation off (stale_points).
  /// `predicted`: with propagation on, the points propagation moved from the placed ones (not placed
  /// themselves). They are no evidence of their own about what the portrait cannot show (gaze,
  /// RefineOptions::keep_prior), so those weights take their local prior from the region's points
  /// neither placed nor predicted, or, with fewer than 2 of those, from its mirror region's (gaze is
  /// conjugate: the other eye); with both eyes placed or predicted, from all of the eye's own points
  /// (not the whole face's, which the mouth's edits move), except that an eye drawn shut (lid gap at
  /// most 8% of the rest portrait's, blending up to 12%) takes the rest gaze: a closed eye shows no
  /// gaze, and the frames nearest to it look down.
  /// `hold`: points whose 3D face is held where given weights put it (FaceHold); the caller keeps
  /// the weights (the solver has no memory of earlier solves).
  Match solve(const Eigen::RowVectorXd& portrait, const std::vector<int>& placed = {},
              const std::vector<int>& stale = {}, const std::vector<int>& predicted = {},
              const FaceHold& hold = {}) const;
  /// Returns the refined weights (E, in [0,1]) for a query given the prior weights; the prior
  /// counts prior_scale times its usual weight (follow_past_data).
  Eigen::VectorXd refine_weights(const Eigen::RowVectorXd& portrait, const Eigen::VectorXd& prior,
                                 const std::vector<int>& placed = {}, double prior_scale = 1.0,
                                 const std::vector<int>& stale = {}, const std::vector<int>& predicted = {},
                                 const FaceHold& hold = {}) const;
  /// Returns the face-region vertices under a held point (nearest to it at rest, within 1 cm); those
  /// RefineOptions::hold_free_shape moves far are not held.
  const std::vector<int>& hold_area(int point) const;
  /// Returns the 2P×E portrait basis of the default face (p(w) = p0 + Bp·w).
  const Eigen::MatrixXd& portrait_basis() const { return Bp_; }
  /// Returns the portrait (1×2P) of the default face posed with weights w.
  Eigen::RowVectorXd portrait_of_weights(const Eigen::VectorXd& w) const;
  /// Returns how far (cm) the eyelid and inner-lip pairs of a portrait cross beyond anything in
  /// the database: the largest (data's smallest upper−lower gap) − (this gap); ≤ 0 means fine.
  double crossing(const Eigen::RowVectorXd& portrait) const;
  const RefineOptions& options() const { return opt_; }

 private:
  const Database& db_;
  const FaceKit& kit_;  ///< for FaceHold's areas, built on first use
  RefineOptions opt_;
  Eigen::MatrixXd Bp_;        ///< 2P×E portrait basis.
  Eigen::RowVectorXd p0_;     ///< 1×2P rest portrait.
  Eigen::RowVectorXd c0_;     ///< its PCA coefficients (rest_in_prior).
  Eigen::MatrixXd Bm_;        ///< 3M×E marker basis.
  Eigen::RowVectorXd m0_;     ///< 1×3M rest markers.
  Eigen::MatrixXd H_;         ///< BpᵀBp + λP + μI.
  Eigen::MatrixXd P_;         ///< E×E prior precision (identity, or the normalised Σ⁻¹).
  std::vector<char> keep_;    ///< per weight: never relaxed (keep_prior).
  /// Per weight: +1 / −1 when 3× more of its squared portrait motion falls on points at x > 1 mm /
  /// x < −1 mm than on the other side, else 0 (split_sides).
  std::vector<int> side_;
  std::vector<std::pair<int, int>> gaze_pairs_;  ///< (left, right) vertical gaze weights that move together.
  std::vector<std::pair<int, int>> antagonist_pairs_;  ///< weights that do not co-activate in an edit (antagonists).
  std::vector<std::pair<int, int>> unseen_pairs_;      ///< RefineOptions::unseen_pairs, as weight indices.
  std::vector<char> unseen_jaw_pair_;                  ///< per unseen pair: it holds jawOpen (unseen_jaw_predicted).
  Eigen::MatrixXd unseen_share_;  ///< P×pairs: each point's share of each unseen pair's squared joint motion.
  Eigen::MatrixXd motion_share_;  ///< P×E: each point's share of each weight's squared portrait motion.
  Eigen::MatrixXd influence_; ///< P×E: how far each weight moves each portrait point (cm), over its largest.
  std::vector<std::vector<int>> group_cols_;  ///< portrait coordinates of each local-prior group.
  /// The local prior's nearest frames on a group's coordinates (or the unplaced part of them):
  /// a KD-tree per coordinate subset, exact (the brute-force scan's answer, bit for bit).
  ColumnSubsetKnn group_knn_;
  std::vector<int> shape_group_;              ///< per weight: its group, or −1 (keeps the global prior).
  /// Returns the prior with each weight taken from the K nearest frames on its group's points
  /// (keep_prior weights: on the group's points neither placed nor predicted, or, with fewer than 2
  /// of those (4 coordinates), on the mirror group's: the other eye; with fewer there too, on all of
  /// the group's own points, scaled to 0 as the eye's mean lid gap (pairs_) falls from 12% to 8% of
  /// the rest portrait's p0_).
  /// (unreached_local_prior: with stale points, the weights `placed` does not reach from the group's
  /// untouched points.)
  Eigen::VectorXd local(const Eigen::RowVectorXd& q, Eigen::VectorXd prior, const std::vector<int>& placed,
                        const std::vector<int>& predicted, const std::vector<int>& stale) const;
  /// Returns each weight's reach for these placed points: reach_gain × its share of squared portrait
  /// motion on them, at most 1.
  Eigen::VectorXd reach_of(const std::vector<int>& placed) const;
  /// Throws InvalidInput unless q is a finite portrait and every point index is in range.
  void check_query(const Eigen::RowVectorXd& q, const std::vector<int>& placed, const std::vector<int>& stale,
                   const std::vector<int>& predicted) const;
  /// Throws InvalidInput unless every held point is in range and the weights are E finite values,
  /// one vector or one per point.
  void check_hold(const FaceHold& hold) const;
  /// FaceHold's data, built on first use (holds()).
  struct HoldAreas {
    std::vector<std::vector<int>> area;  ///< per portrait point: the face-region vertices it holds.
    std::vector<Eigen::MatrixXd> G;      ///< per portrait point: its area's mean BᵀB (E×E, cm²; depth rows only with hold_depth_only).
  };
  const HoldAreas& holds() const;
  mutable std::once_flag holds_once_;
  mutable HoldAreas holds_;
  int hold_free_ = -1;  ///< RefineOptions::hold_free_shape's weight, or −1.
  std::vector<int> group_mirror_;             ///< per local-prior group: its mirror region's group, or −1.
  std::vector<std::vector<int>> point_groups_;  ///< per portrait point: the local-prior groups holding it.
  std::vector<std::pair<int, int>> pairs_;  ///< (upper, lower) portrait point pairs that must not cross.
  std::vector<double> bound_;               ///< per pair: the smallest gap (cm) seen in the data.
};

/// One entry point for the studio and the CLI: the paper's blend or the refine solver.
class PortraitSolver {
 public:
  PortraitSolver(const Database& db, const FaceKit& kit, SolverKind kind = SolverKind::Refine, RefineOptions opt = {})
      : db_(db), kind_(kind), refine_(db, kit, opt) {}
  /// Returns the match for a portrait (1×2P, cm) with the chosen solver; `placed` as in
  /// RefineSolver::solve (the paper's blend ignores them).
  Match solve(const Eigen::RowVectorXd& portrait, const std::vector<int>& placed = {},
              const std::vector<int>& stale = {}, const std::vector<int>& predicted = {},
              const FaceHold& hold = {}) const {
    return kind_ == SolverKind::Refine ? refine_.solve(portrait, placed, stale, predicted, hold)
                                       : match_portrait(db_, portrait, refine_.options().K);
  }
  SolverKind kind() const { return kind_; }
  void set_kind(SolverKind k) { kind_ = k; }
  const RefineSolver& refiner() const { return refine_; }

 private:
  const Database& db_;
  SolverKind kind_;
  RefineSolver refine_;
};

/// Local ridge regression for marker databases: fits markers ≈ [1 c]·β over the K nearest
/// frames in PCA space (ridge α on β's non-constant rows) and evaluates it at the query.
Match match_local_ridge(const Database& db, const Eigen::RowVectorXd& portrait, int K = 20, double alpha = 1e-2);

}  // namespace mien
