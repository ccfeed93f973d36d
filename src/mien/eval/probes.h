#pragma once
// Probes: deliberate one-region edits, as a user makes them (raise one brow, pull one mouth
// corner, drop the jaw by the lower lip, close one lid, press or pucker the lips), scored on
// what the solved face does: the intended shapes on the moved side, the same shapes on the
// other side, and leakage into regions the edit has nothing to do with.
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "mien/database/database.h"
#include "mien/facekit/facekit.h"
#include "mien/propagation/propagation.h"
#include "mien/refine/refine.h"

namespace mien {

/// One deliberate edit. The moved points go to start + offset (per point, cm) except for
/// `close_lid`, where the upper-lid points go `close_fraction` of the way onto their lower partners.
struct Probe {
  std::string name;                   ///< e.g. "brow_up_L".
  std::vector<int> points;            ///< the portrait points the user drags.
  Eigen::Vector2d offset{0, 0};       ///< cm, portrait space (x to the subject's left).
  std::vector<int> inward;            ///< for pucker: these points move toward the midline by |offset.x|.
  std::vector<Eigen::Vector2d> offsets;  ///< when given, one per point (cm), in place of offset and inward.
  bool close_lid = false;
  double close_fraction = 1.0;        ///< close_lid: 1 onto the lower lid, 0.85 most of the way.
  int side = 0;                       ///< +1 subject's left, −1 right, 0 both / the midline.
  std::vector<std::string> intended;  ///< expression names (moved side) the edit means.
  std::vector<std::string> other;     ///< the same shapes on the other side (empty for side 0).
  /// The moved side's antagonists: shapes that move the dragged points against the drag (a raised
  /// brow's browInnerUp/OuterUp for brow_down, mouthSmile for corner_down, a wide eye's eyeWide for a
  /// lid dragged down). A drag from a face already posed with one is met by releasing it as well as by
  /// the intended shapes, so their change counts in the moved side's score, in the intended shapes'
  /// units (ProbeTrial::moved)…
  std::vector<std::string> released;
  std::vector<std::string> other_released;  ///< …and the same shapes on the other side, in its score.
  std::vector<std::string> unrelated_groups;  ///< of "brow", "eye", "cheek", "nose", "jaw", "mouth".
  /// Shapes of the edited part that the edit does not mean, scored as unrelated ones (≤ 0.15): a
  /// smile's mouthPucker, a lid's eyeLookDown (their groups are the intended shapes' own).
  std::vector<std::string> unwanted;
};

/// The default probes on a portrait layout (layouts/portrait.csv names) and face kit:
/// brow up/down, mouth corner up/out/down (each side), jaw via the lower lip, lid down (each
/// side), lips pressed, pucker; and drags as the studio's user makes them: one brow point up
/// and one outer mouth corner up and out (a smirk), each side, and with Symmetric on both outer
/// corners up and out (a smile) and both upper lids' middle points 85% of the way down.
/// Throws InvalidInput when the layout or kit lacks a name.
std::vector<Probe> default_probes(const Layout& portrait, const FaceKit& kit);

/// Returns the group of an expression name: "brow", "eye" (lids and gaze), "cheek", "nose",
/// "jaw", "mouth", or "other".
std::string expression_group(const std::string& name);

/// Returns the portrait the probe asks for from `start` (1×2P): the moved points only.
Eigen::RowVectorXd probe_target(const Probe& p, const Layout& portrait, const Eigen::RowVectorXd& start);

/// The linear model's share: the weights of the probe's intended shapes that put the moved
/// points where they were dragged, by bounded least squares (w_start + Δ in [0,1]) over the
/// intended shapes only, every other weight held at w_start, no prior. Returns the largest Δ.
/// Bp: 2P×E portrait basis, p0: rest portrait, names: the kit's expression names.
double linear_share(const Probe& p, const Eigen::MatrixXd& Bp, const Eigen::RowVectorXd& p0,
                    const std::vector<std::string>& names, const Eigen::VectorXd& w_start,
                    const Eigen::RowVectorXd& target);

/// Scores of one trial (one probe from one start, propagation on or off).
struct ProbeTrial {
  double share = 0;      ///< linear_share.
  /// The moved side's intended motion, in the share's units: the largest rise of an intended shape
  /// (solved − the start solved with the same placed points) plus what the change of its antagonists
  /// (Probe::released) draws on the moved points, fitted by the intended shapes (least squares). With
  /// no antagonist changed it is the intended shapes' own rise (moved_own).
  double moved = 0;
  double moved_own = 0;  ///< the largest rise of an intended shape alone.
  double other = 0;      ///< the same on the other side (its shapes and antagonists, on the mirror points).
  double unrelated = 0;  ///< largest |change| of a shape in an unrelated group or an unwanted one.
  std::string unrelated_name;  ///< which shape.
  bool ok = false;       ///< moved ≥ 0.9·share, other ≤ 0.5·moved, unrelated ≤ 0.15.
};
/// The three ways a trial fails: the moved side short of 0.9·share, the other side above half of
/// the moved side, an unrelated shape past 0.15 (ok is none of them).
bool probe_weak(const ProbeTrial& t);
bool probe_other_strong(const ProbeTrial& t);
bool probe_leaks(const ProbeTrial& t);

/// How a trial edits and solves: propagate(start, target, moved points) or move only those.
/// The default is db.propagation.propagate / move_points; callers (the studio's settings, the
/// sweep over scopes) pass their own.
using ProbeEdit = std::function<Eigen::RowVectorXd(const Eigen::RowVectorXd& start, const Eigen::RowVectorXd& target,
                                                   const std::vector<int>& moved, bool propagation)>;
/// Solves a portrait to weights (E); `placed`: the points the user dragged; `stale`: with propagation
/// off, the other points of their regions (stale_points); `predicted`: with propagation on, the points
/// propagation moved (propagated_points); as RefineSolver::solve takes them.
using ProbeSolve = std::function<Eigen::VectorXd(const Eigen::RowVectorXd& portrait, const std::vector<int>& placed,
                                                 const std::vector<int>& stale, const std::vector<int>& predicted)>;

/// The points that `after` has elsewhere than `before` (by more than 1e-9 cm) and that are not in
/// `placed`: what propagation moved on its own. Ascending.
std::vector<int> propagated_points(const Eigen::RowVectorXd& before, const Eigen::RowVectorXd& after,
                                   const std::vector<int>& placed);
/// The points still predicted after a drag from `before` to `after`: those its propagation moved
/// (propagated_points), and those of `earlier` (predicted before the drag) that it left exactly
/// where they were; none of `placed`. Ascending. An earlier drag's prediction stays a prediction
/// until something moves the point or the user places it, as the studio keeps them
/// (apps/studio/app_state.cpp predicted_points); the study (`mien study`) follows this rule.
std::vector<int> predicted_after_drag(const Eigen::RowVectorXd& before, const Eigen::RowVectorXd& after,
                                      const std::vector<int>& placed, const std::vector<int>& earlier);

/// Runs one probe from one start (portrait + its true weights, E) and scores it.
ProbeTrial run_probe(const Probe& p, const Database& db, const Eigen::MatrixXd& Bp, const Eigen::RowVectorXd& p0,
                     const Eigen::RowVectorXd& start, const Eigen::VectorXd& w_start, bool propagation,
                     const ProbeEdit& edit, const ProbeSolve& solve);

/// A row of the probe table: one probe, propagation on or off.
struct ProbeRow {
  std::string probe;
  bool propagation = false;
  ProbeTrial neutral;           ///< from the neutral portrait.
  int frames = 0;               ///< held-out frames tried (those where the share is ≥ 0.1).
  int frames_ok = 0;
  double share_mean = 0, moved_mean = 0, other_mean = 0, unrelated_mean = 0;  ///< over those frames.
  /// Failing held-out trials by kind (a trial may fail in more than one way): the intended shapes
  /// short of 0.9·share, the other side above half the moved side, an unrelated shape above 0.15…
  int failed_weak = 0, failed_other = 0, failed_leak = 0;
  /// …and the leaking trials by the leaking shape's group ("mouth", "jaw", …) and by shape.
  std::vector<std::pair<std::string, int>> leak_groups, leak_shapes;
  /// The failing held-out trials themselves: the frame (row of the held-out take) and its scores.
  std::vector<std::pair<int, ProbeTrial>> failed;
};

struct ProbeOptions {
  int frames = 20;              ///< held-out frames per held-out take (spread evenly).
  int held_out_take = -1;       ///< −1: the last take.
};

/// Runs every probe, propagation on and off, from the neutral and from held-out frames of one
/// take, against a database built from the other takes (`db`). held_out: that take's frames.
std::vector<ProbeRow> run_probes(const std::vector<Probe>& probes, const Database& db, const FaceKit& kit,
                                 const MotionFrames& held_out, const ProbeOptions& opt, const ProbeEdit& edit,
                                 const ProbeSolve& solve);

/// Markdown table of probe rows, and a summary line (trials passing).
std::string probes_markdown(const std::vector<ProbeRow>& rows);
/// Markdown table of the failing held-out trials by probe and kind (weak, other side, leak and into
/// which group and shape), with totals; rows with no failure are left out.
std::string probe_failures_markdown(const std::vector<ProbeRow>& rows);
/// Markdown list of every failing held-out trial (probe, propagation, frame, share, moved, other,
/// unrelated and its shape, and which of the three clauses fail): `mien probes --failures FILE`.
std::string probe_failed_trials_markdown(const std::vector<ProbeRow>& rows);

}  // namespace mien
