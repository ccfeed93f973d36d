#pragma once
// A simulated posing study (the paper's user study, measured): a scripted user drags the worst
// control point onto its target, one drag at a time, until the face is as close as it gets.
// Protocols: the paper's (propagation on/off × from the neutral / from library components);
// regions edited one after another with every placed point pinned (does an earlier region
// move when a later one is edited?); asymmetric targets (the subject's left half of one real
// frame, the right half of another).
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "mien/facekit/facekit.h"
#include "mien/io/layout.h"
#include "mien/mocap/frames.h"
#include "mien/propagation/propagation.h"
#include "mien/refine/refine.h"

namespace mien {

struct StudyOptions {
  int targets = 100;          ///< held-out target frames, spread evenly over the takes.
  int max_drags = 30;
  double tolerance_mm = 0.05; ///< success: face error within this of the solver's floor.
  SolverKind solver = SolverKind::Refine;
  unsigned seed = 1;
  /// Which protocols: "basic" (the four paper variants), "regions", "asymmetric".
  std::vector<std::string> protocols = {"basic", "regions", "asymmetric"};
  std::string scope;          ///< propagation scope (region, half, face); empty: the database's.
  /// "regions": a region is done when each of its points is within this of its target (cm):
  /// 0.2 mm, the precision of a drag (symmetric_cm). At 0.5 mm the user stopped with every region
  /// "done" while the face was still short of the floor (57% of targets reached, none for lack
  /// of drags); at 0.2 mm, 95% (docs/ACCURACY.md).
  double region_done_cm = 0.02;
  /// Which point the simulated user drags next: "portrait" (the point of the edited portrait
  /// farthest from its target) or "ghost" (the point where the posed face's own portrait, the
  /// ghost the studio draws, is farthest from the target, among points not yet on target) or
  /// "lookahead" (of the points not yet on target, the one whose drag leaves the edited portrait,
  /// propagated as the studio shows it live, closest to the target portrait: a user who knows
  /// which point carries a region best; it sees no more than the portrait user, only plans) or
  /// "ghost-lookahead" (the same, judged by the solved face's own portrait, the ghost the studio
  /// draws live during a drag: the drag whose ghost is closest to the target portrait).
  std::string user = "portrait";
  /// What a studio user does besides dragging one point, each counted as one action like a drag:
  /// "symmetric": when the drag's mirror image puts the mirror point within symmetric_cm of its
  /// own target, drag with Symmetric on (both points move, one action); "release": before editing
  /// a region a library click pinned, release that region's pins (the studio's "release region").
  bool symmetric = true;
  double symmetric_cm = 0.02;  ///< 0.2 mm: the mirror point lands on its target as closely as a drag does.
  bool release_library = true;
  /// "regions": when a region is done and a later one is still to edit, the user pins every point
  /// of it not yet placed where it is (the studio's "Pin region"; a mouth corner's handle as one),
  /// one action counted as a drag is, so that later drags' propagation holds the finished region
  /// (the lower lip's link to the upper lip re-predicted an upper lip done with points never
  /// placed: docs/ACCURACY.md, the study's seventeenth round). The region's "done" solve is the one
  /// before the pin: the pin's own change counts in earlier_region_mm. false: main's user.
  bool pin_done_regions = false;
  /// "regions": which region the user edits next, once the one it is editing is done: "layout" (the
  /// layout's order, brows, eyes, nose, then the lips: the mouth, two thirds of the error, last) or
  /// "ghost" (the one whose points the posed face's own portrait, the ghost the studio draws, shows
  /// farthest from the target, summed squared: a user who starts where the face looks most wrong).
  std::string region_order = "layout";
  /// With pin_done_regions: the pinned points are held in propagation only, and the solver takes
  /// them as before the pin (a prediction stays a prediction, no evidence): a "held" state the
  /// studio does not have (its pins are the solver's placed points). false: pinned as the studio pins.
  bool pin_holds_only = false;
  /// > 0: the solver holds the face, in depth, under the points already placed outside the regions a
  /// drag moves, where the solve before the drag put it (RefineSolver's FaceHold), at this weight
  /// (RefineOptions::hold_weight). 0: off (the studio's today).
  double hold_pinned = 0;
  /// With hold_pinned: the mouth's points (upper_lip, lower_lip) are held at this share of it. 1: as
  /// the rest (the jaw's skin left free, RefineOptions::hold_free_shape); 0: not held, the
  /// twenty-second round's rule (held with the jaw, they cost the regions protocol its reach).
  /// docs/ACCURACY.md, twenty-third round.
  double hold_lips = 1;
  /// > 0: a planning user (lookahead, ghost-lookahead, the beam) also tries each drag with
  /// Symmetric on whenever that puts the mirror point within this of its target (cm) and closer
  /// than it is, and keeps whichever looks best: a user who sees both sides need about the same
  /// move. The mirror point is placed where the mirrored offset puts it (not on its target), as
  /// the studio places it. 0: only the symmetric_cm rule.
  double try_symmetric_cm = 0;
  /// Log every drag and library release of the non-trying users (protocol, user, target, action number, the
  /// points moved, the region, the face error after, the floor) through run_study's log ("trace …" lines).
  bool trace = false;
  RefineOptions refine;       ///< the solver's options (the defaults, unless measuring them).
  double drag_noise_cm = -1;  ///< propagation's PropagationOptions::drag_noise_cm; < 0: the default.
  bool prop_bounded = true;   ///< propagation's PropagationOptions::bounded (the captured extent).
  /// Points an earlier drag's propagation moved stay predicted (not evidence for the solve) until
  /// moved again or placed, as in the studio (predicted_after_drag); false: only the last drag's.
  /// Until the eighth round a finished eye drifted under this rule (0.156 mm on the test's targets):
  /// with both eyes placed or predicted the gaze took the whole face's prior, which the mouth's
  /// edits moved; the solver now takes it from the eye's own points (docs/ACCURACY.md).
  bool keep_predicted = true;
  /// > 0: in the basic protocol's "propagation on, from neutral" row, the trying user: a user who
  /// tries drags and takes them back (Ctrl+Z) while planning, keeping the beam_width best-looking
  /// results (by the ghost, as ghost-lookahead judges a drag) after each drag, one per set of placed
  /// points; only the drags of the result it is at count. 1: ghost-lookahead exactly. A bound on
  /// what planning one-point drags can do, not a new user's behaviour.
  int beam_width = 0;
  /// > 0: propagation predicts the points it moves from the local Gaussian of this many database
  /// frames nearest on the scope's fixed points (PropagationModel::propagate_local), not the
  /// hierarchy's global PCA; the scope decides which points move, as before. 0: the hierarchy
  /// (the studio's today). 30 with the half scope: the ghost-lookahead user's median is 5 drags
  /// (docs/ACCURACY.md, ninth round).
  int local_frames = 0;
  /// Basic protocol, propagation on from the neutral, and the asymmetric protocol: also find, per target, the fewest layout
  /// regions whose points, every one placed exactly on the target (the others left at the
  /// neutral), bring the solve within tolerance_mm of the floor (all 2^regions subsets tried).
  /// What the Region scope allows at best: a drag there moves its own region only.
  bool region_bound = false;
  /// Propagation's PropagationOptions::link_leaves (Region scope: a move in one lip re-fits both
  /// lips). With the local prediction (local_frames > 0) both lips come from the similar frames.
  bool link_lips = false;
  /// The local prediction's lower lip moves the upper (PropagationOptions::local_link_from =
  /// {"lower_lip"}); false: each lip alone. The default is propagation's, the studio's
  /// (docs/ACCURACY.md, the study's twelfth and thirteenth rounds).
  bool local_link = !PropagationOptions{}.local_link_from.empty();
  /// …and a drag of the upper lip's middle moves the lower (PropagationOptions::local_link_from_middle,
  /// the studio's; false: not; the study's fifteenth round). Off with local_link off.
  bool local_link_middle = !PropagationOptions{}.local_link_from_middle.empty();
  double local_noise_cm = kLocalNoiseCm;  ///< the local prediction's ridge: a drag's precision (0.2 mm).
  /// The local prediction's hold on a linked lip in its search (PropagationOptions::local_link_hold, the
  /// studio's, 0.002 since the study's twentieth round; 0: the search on the fixed points only).
  double local_link_hold = PropagationOptions{}.local_link_hold;
  /// The local prediction's weight on a one-sided move's other side (PropagationOptions::local_other_side, the studio's).
  double local_other_side = PropagationOptions{}.local_other_side;
};

struct StudyVariant {
  std::string name;                 ///< e.g. "propagation on, from neutral".
  std::string protocol;             ///< "basic", "regions" or "asymmetric".
  /// Who drags (StudyOptions::user's names): StudyOptions::user, or "ghost-lookahead" in the regions and
  /// asymmetric rows that StudyOptions::beam_width > 0 adds. The basic protocol's beam row is the trying user.
  std::string user;
  bool propagation = false;
  bool library_start = false;
  bool pin_library = true;          ///< the library's parts are pinned when placed (as the studio does).
  std::vector<int> drags;           ///< per target: drags used (max_drags+1 when it failed).
  std::vector<double> mean_error_after;  ///< mean face error (mm) after 0, 1, … max_drags drags.
  std::vector<double> floor_mm;     ///< per target: the solver's floor (every point placed exactly).
  int successes = 0;
  /// "regions": per target, the largest rise (mm) of an earlier region's face-area error (its
  /// vertices within 1 cm, against the true face) from the solve that finished it to the last
  /// solve (0 when it only got closer); and the largest 2D movement (mm) of a placed (pinned)
  /// point after it was placed.
  std::vector<double> earlier_region_mm, pinned_moved_mm;
  /// "regions": the same rise for the region's points in the posed face's own portrait (what the
  /// 3D face draws there; mean 2D distance to the target, mm).
  std::vector<double> earlier_region_2d_mm;
  /// "regions": per target, the largest 2D movement (mm) in the edited portrait of any point of a
  /// region done earlier, from when it was done to the end (the lower lip's link re-predicts a done
  /// upper lip's unplaced points; with StudyOptions::pin_done_regions every such point is pinned: 0).
  std::vector<double> earlier_points_moved_mm;
  /// "regions": earlier_region_mm from the solve after the region's pin (StudyOptions::pin_done_regions;
  /// without a pin the same as earlier_region_mm): what later regions' drags did, without the pin's own
  /// change (pinned, the region's predicted points become placed evidence for the solve).
  std::vector<double> earlier_region_from_pin_mm;
  /// "regions": earlier_region_mm split by what a frontal portrait can show: the rise of the face
  /// area's error in the image plane (x, y of each of its vertices, every vertex, not only the drawn
  /// points) and in depth (z, which no frontal drawing constrains); each per target, the largest over
  /// the earlier regions, 0 when it only got closer. The regions protocol's rises are depth: the
  /// earlier region does not move in the image plane (docs/ACCURACY.md, the study's eighteenth round).
  std::vector<double> earlier_region_plane_mm, earlier_region_depth_mm;
  /// "regions": the rise past the solver's own error there: the face area's error at the last solve
  /// less the larger of its error when the region was done and at the floor's solve (every point
  /// placed exactly); a solve part-way that happened to beat the floor is not counted as a move.
  std::vector<double> earlier_region_over_floor_mm;
  /// "regions": the rise with the region's points put back where they were when it was done (the last
  /// solve otherwise as it was): what the solve of the later regions does to it through the weights the
  /// regions share. Not a split of earlier_region_mm: putting the points back can raise the rise
  /// (review18: targets 14 and 26, 0.577 against 0.510 and 0.697 against 0.608 mm).
  std::vector<double> earlier_region_held_mm;
  /// "asymmetric": per target, (left − right) of the one-sided weights in the target and in
  /// the user's last solve, summed over the kit's _L/_R pairs.
  std::vector<double> target_asymmetry, solved_asymmetry;
  /// StudyOptions::region_bound: per target, the fewest regions placed exactly that reach the
  /// bar, and the same counting a left/right pair (both brows, both eyes) as one, as a drag
  /// with Symmetric on may set both; empty without the option.
  std::vector<int> regions_needed, region_units_needed;
  /// Every protocol but the trying user's (beam_width): per target, the actions spent in each layout
  /// region (region_names' order) until the face first reached the bar (all of them when it did not),
  /// and how far each region's actions brought the face error down (mm; a rise counts negative). A
  /// library release or a region's pin counts for its region. Which regions make a user slow.
  std::vector<std::string> region_names;
  std::vector<std::vector<int>> drags_by_region;
  std::vector<std::vector<double>> gain_by_region_mm;
  double median_drags() const;
  double success_rate() const { return drags.empty() ? 0 : static_cast<double>(successes) / drags.size(); }
  /// The fraction of targets reached within n drags (the target: the median within 5).
  double reached_within(int n) const;
};

/// The weights of an asymmetric target: each _L weight (subject's left) from `left`, each _R
/// weight from `right`, every other weight (jaw, midline mouth, cheeks puffed…) from `left`.
Eigen::VectorXd half_and_half(const std::vector<std::string>& names, const Eigen::VectorXd& left,
                              const Eigen::VectorXd& right);

/// Which part of a vertex displacement face_area_error_mm measures: all of it (3D), its image-plane
/// part (x, y: what a frontal portrait draws) or its depth (|z|).
enum class FaceErrorPart { All, Plane, Depth };
/// Mean per-vertex error (mm) between two weight vectors over `verts` (indices of B's vertices; all of
/// them when null): B (3V×E, cm) is linear, so the displacement is B·(a − b). 0 for no vertices.
double face_area_error_mm(const Eigen::MatrixXd& B, const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                          const std::vector<int>* verts = nullptr, FaceErrorPart part = FaceErrorPart::All);

/// StudyOptions::region_bound for one target: the fewest layout regions whose points, every one
/// placed exactly on `target` (the others left where `start` has them), give a solve within `bar`
/// (`error` of that portrait with those points placed, e.g. the solved face's error, mm), and the
/// fewest region units (a region and its mirror, left_X and right_X, counting once) doing so. Every
/// subset of the regions is considered (some skipped once they cannot beat both counts); a count is
/// regions().size() + 1 when no subset reaches the bar. Throws InvalidInput past 16 regions or on
/// portraits of the wrong size.
struct RegionBound {
  int regions = 0, units = 0;
};
RegionBound fewest_regions(const Layout& portrait, const Eigen::RowVectorXd& start, const Eigen::RowVectorXd& target,
                           const std::function<double(const Eigen::RowVectorXd&, const std::vector<int>&)>& error,
                           double bar);

/// Runs the protocols in opt.protocols over held-out targets (leave one take out). The face
/// error is the mean face-region vertex error of the default face, mm. Every solve passes the
/// points the user has placed (as the studio does), which are also pinned in propagation; the
/// floor is the solve of the exact target portrait with every point placed.
std::vector<StudyVariant> run_study(const FaceKit& kit, const Layout& markers, const Layout& portrait,
                                    const MotionFrames& frames, const StudyOptions& opt,
                                    const std::function<void(const std::string&)>& log = {});

/// Markdown: the summary table, and for the regions and asymmetric protocols their own figures.
std::string study_markdown(const std::vector<StudyVariant>& v);

/// JSON (`mien study --json`): an array, one object per variant, with its per-target figures
/// (drags, errors, and for the regions protocol every split of an earlier region's rise that the
/// markdown summarises: image plane, depth, past the floor, the solve's share).
std::string study_json(const std::vector<StudyVariant>& v);

}  // namespace mien
