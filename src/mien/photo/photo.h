#pragma once
// Pose from a photo: the face kit fitted to 68 detected landmarks. Head pose (weak
// perspective: a rotation, one scale and a 2D translation), the person's identity (the kit's
// identity coefficients, Gaussian prior) and the 53 expression weights (bounded to [0,1],
// small ridge prior) are fitted jointly by alternation: camera by Gauss–Newton, jaw contour
// correspondences re-chosen for the current pose (as eos does), then identity + expression
// by one bounded least-squares solve. GL-free and dlib-free: landmarks come in as points.
#include <Eigen/Core>
#include <optional>
#include <utility>
#include <string>
#include <vector>

#include "mien/facekit/facekit.h"
#include "mien/photo/face_image.h"

namespace mien {

/// layouts/landmarks68.csv: the kit vertex of each dlib landmark, its mirror, and for the jaw
/// line the contour candidates (front to back) the face outline may sit on.
struct LandmarkLayout {
  std::vector<int> vertex;                ///< 68 vertex ids.
  std::vector<int> mirror;                ///< 68 landmark ids.
  std::vector<std::vector<int>> contour;  ///< 68 lists of vertex ids; empty = fixed vertex.
};

/// Reads a landmark layout. Throws InvalidInput naming the file and line when malformed
/// (not 68 rows, bad ids, a vertex past `num_vertices` when given).
LandmarkLayout read_landmark_layout(const std::string& path, int num_vertices = -1);

/// For each of the first `count` vertices of V (rows: x, y, z; the face's midline at x = 0), the
/// vertex among them nearest its mirror image (x negated). On the kit's neutral face a landmark
/// and its mirror partner should sit on vertices this maps to each other.
std::vector<int> mirror_vertices(const Eigen::MatrixXd& V, int count);

/// Landmarks (the midline's included) whose vertex's mirror (`vmirror`, from mirror_vertices) is
/// not their mirror partner's vertex; a landmark whose vertex is outside `vmirror` or whose mirror
/// index is out of range counts as inconsistent.
std::vector<int> mirror_inconsistent_landmarks(const LandmarkLayout& L,
                                               const std::vector<int>& vmirror);

struct PhotoFitOptions {
  int iterations = 12;             ///< alternations of camera / contour / shape.
  double landmark_sigma = 0.25;    ///< cm: the spread of detected landmarks about the model's.
  double camera_nonrigid_weight = 0.1;  ///< camera fit: weight of points expressions move.
  double jaw_weight = 0.5;         ///< weight of the jaw line's 17 points (outline: less sure).
  /// 68 factors on each landmark's weight (empty: all 1). A landmark the user placed by hand is
  /// trusted more than dlib's guess (the studio's Landmarks mode gives it `kPlacedLandmarkWeight`).
  Eigen::VectorXd landmark_weight;
  /// 68×3 cm, model frame: added to each landmark's model point (empty: none). From a neutral
  /// photo of the person (neutral_offsets): where dlib puts their landmarks against the fitted
  /// face at rest, so the expression photo is read as a change from their rest, not the kit's.
  Eigen::MatrixXd landmark_offset;
  double identity_prior = 1.0;     ///< weight of |c|² (c in σ of the kit's identity modes).
  double expression_prior = 1.0;   ///< weight of |w|² (same units as the identity's).
  double expression_l1 = 8.0;      ///< weight of Σw (w ≥ 0: L1): small spurious weights go to 0.
  /// Expressions whose L1 weight is `expression_l1` times a factor (name, factor). The L1 cost
  /// is per unit of weight, but a pucker moves dlib's points little per unit (its lips go
  /// forward, in depth): at the full cost a pucker of 1 on a render read 0.26–0.56. Halved it
  /// reads 0.53–0.71 and no real photo here gains any (docs/PHOTO.md, Session 10, second round).
  std::vector<std::pair<std::string, double>> expression_l1_factor = {{"mouthPucker", 0.5}};
  /// With `landmark_offset` (a neutral photo's rest), browDown's L1 cost times this on a face
  /// within 6° of frontal (ramped back to 1 by 12°): a frown is read against the person's own
  /// brows, so it need not be bought last (docs/PHOTO.md, Session 11). 1: off.
  double brow_down_rest_factor = 0.5;
  /// A one-sided inner brow: where dlib's inner brows (landmarks 22–24 against their mirrors
  /// 21–19, heights above the eye-corner line over its length) differ by more than the fitted
  /// face's at rest by 0.025 or more (full from 0.04; with `landmark_offset`, a neutral photo's
  /// rest, which holds dlib's reading of this person's brows, by 0.015, full from 0.025: the spread
  /// of one person's photos, not of people's, Session 18) on a face within 6° of frontal (ramped off by
  /// 12°), its eye corners 80 px apart or more (off under 50) and neither eye shut (the closure
  /// term off), the raised side's browInnerUp and the lowered side's browDown have their L1 cost
  /// times this: each moves few points (the 68 points' signal of a unit weight, Σ(δ/σ)², is 10.5 and 13.6
  /// against the L1 cost's 8), so at the full cost a one-sided inner raise or frown of 1 read 0
  /// (docs/PHOTO.md, Sessions 17 and 18). 1: off.
  double brow_asymmetry_factor = 0.3;
  /// A frown without a neutral photo: where dlib's inner brow heads (21, 22) sit closer together
  /// than the fitted face's at rest (across the face, over the eye corners' distance: from 0, full
  /// from 0.02), on a face within 6° of frontal (off by 12°), eye corners 80 px apart or more and
  /// neither eye shut, browDown's L1 cost times this and its left / right pair pulled together by
  /// `brow_gather_symmetry`·(w_L − w_R)² (both ramped with the gate). A frown's drop alone is a
  /// low-browed face's; the heads' inward pull is the frown's: renders at rest read +0.001 to
  /// +0.027, browDown 1 −0.014 to −0.027, the real photos here +0.014 and over but Nicolas Cage's
  /// (docs/PHOTO.md, Session 19). Not with `landmark_offset` (brow_down_rest_factor reads the frown
  /// against the rest). 1: off.
  double brow_gather_factor = 0.15;
  /// With brow_gather_factor's gate open: browDown_L and browDown_R pulled together by
  /// ½·this·gate·(w_L − w_R)² (the solve's H gains this·gate on the pair). 0 or less: no pull.
  double brow_gather_symmetry = 20.0;
  /// A frown of one side without a neutral photo: where dlib's inner brow heads' gap, against the
  /// fitted face's at rest, is under +0.008 of the eye corners' distance (full from −0.005: one
  /// head moves, so the gap closes by about half as much as a frown of both sides) and one inner
  /// brow sits lower than the other against the rest (by 0.008, full from 0.018;
  /// brow_asymmetry_factor's measure), under brow_gather_factor's other gates: the lower side's
  /// browDown's L1 cost times this, and the pair's pull (brow_gather_symmetry) eased off by as
  /// much (docs/PHOTO.md, Session 20). The factors compound: this multiplies what the other brow
  /// rules left on that side (brow_gather_factor's on both sides where the heads' gap is under 0,
  /// brow_asymmetry_factor's where its own gate is open), each ramped with its gate; with this gate
  /// and the gather's both full, that side's browDown costs 0.15 × 0.15 = 0.0225 of the full L1
  /// (× 0.3 more if the asymmetry's is full too). Not with `landmark_offset`, nor with
  /// brow_gather_factor 1. 1: off.
  double brow_one_sided_frown_factor = 0.15;
  /// Expressions no 68-point landmark can see (gaze, cheek puff): held at 0.
  std::vector<std::string> unobserved = {"eyeLookDown_L", "eyeLookDown_R", "eyeLookIn_L", "eyeLookIn_R",
                                         "eyeLookOut_L", "eyeLookOut_R", "eyeLookUp_L", "eyeLookUp_R",
                                         "cheekPuff_L", "cheekPuff_R"};
  bool fit_identity = true;        ///< false: keep `identity` fixed (from a neutral photo).
  bool fit_expression = true;      ///< false: weights held at 0 (fitting a neutral photo).
  Eigen::VectorXd identity;        ///< starting (or fixed) identity; empty = the kit's mean.
  Eigen::VectorXd previous_weights;  ///< with temporal > 0: pull toward these (video frames).
  double temporal = 0;               ///< weight of |w − previous_weights|².
  std::optional<ImageCamera> camera;  ///< starting camera (previous frame); else estimated.
  bool silhouette_contour = false;  ///< jaw: the candidate on the silhouette; false: nearest.
  /// Per eye (0: the subject's right, landmarks 36–41; 1: the left, 42–47), the closure the
  /// image shows (measure_eyes, eye_state.h); empty: not measured. Past 0.15 the fitted face's
  /// lid gap is held to (1 − closure) of its rest gap (σ `eye_sigma`, full weight from 0.35 on)
  /// and that eye's four lid landmarks, which dlib leaves open, count for up to a tenth.
  Eigen::VectorXd eye_closure;
  double eye_sigma = 0.02;  ///< cm: the spread of the lid gap about the measured one.
  /// Per eye (right, then left) how far the upper and the lower lid reach from the corner line,
  /// over the eye's width (EyeState::above, below: 4 numbers), on this photo and on a neutral
  /// photo of the person (`eye_lids_rest`); both given: a lid raised or lowered by more than 12%
  /// against its rest is held to that ratio of its rest reach (a squint, a wide-open eye).
  Eigen::VectorXd eye_lids, eye_lids_rest;
  /// Without `eye_lids_rest` (no neutral photo), on a face within 6° of frontal (off from 12°):
  /// the other eye's lower lid is the rest of each lower lid. Faces are near mirror-symmetric at
  /// rest, a one-eyed squint (or one cheek raised) is not; the rest is the lower of the two lower
  /// lids, so only a difference between the eyes is read. Not the upper lids: one raised against
  /// the other may as well be the other eye's half blink. Squints on both sides alike and wide
  /// eyes need the neutral photo (or, in a take, the take's own rest: `take_rest`).
  bool eye_lids_other_eye = true;
  /// fit_sequence without `eye_lids_rest`: each lid read against the take's own rest
  /// (take_eye_lids_rest), so a squint of both eyes or wide eyes in some frames is read as a
  /// change from how this person's lids sit in the rest of the take. false: off.
  bool take_rest = true;
  /// A smile's narrowed eye: where the closure term holds an eye, the mouth on that side smiles
  /// and the image's non-skin band is shorter below the corner line than above it (the lower lid
  /// came up), the closure is read as the cheeks' squint (cheekSquint, eyeSquint) rather than a
  /// blink: the blink's L1 cost ×3, the squints' ×0.1, by how clearly the lower lid moved and how
  /// much the mouth smiles. false: off.
  bool smile_squint = true;
  /// A turned head's far side: past 12° of yaw (full from 25°) the far side's nostril wing,
  /// upper lip, inner upper lip and inner brow count for `far_side_weight` (on real photos dlib
  /// puts them higher than the kit's, which read as the far side's noseSneer, 0.7–0.8), and each
  /// left / right pair of the mouth's (but the smile's) and nose's expressions is pulled together by
  /// `far_side_symmetry`·ramp·(w_L − w_R)², so the far side follows the near side's evidence; the
  /// brows' pairs one way, by the same weight on max(0, w_far − w_near)² (the near side free).
  /// The eyes and cheeks are left alone (the image measures read each eye). 1 and 0: off.
  double far_side_weight = 0.1;
  double far_side_symmetry = 20.0;
  /// The lips' height down the mouth's centre line in pixels (measure_mouth, mouth_state.h); 0:
  /// not measured. Where dlib's outer lip height (landmarks 51 to 57) is off it by more than 15%
  /// (full weight from 30%), the fitted face's is held to it (σ `mouth_sigma`) and dlib's lower
  /// lip points (55–59, 64–67) count for a tenth: dlib's lips can miss an open mouth in a beard.
  double mouth_height = 0;
  double mouth_sigma = 0.05;  ///< cm: the spread of the lips' height about the measured one.
  /// A mouth dlib sees narrowed past what its opening explains (a pucker, a funnel: its width
  /// against the fitted face's at rest, less a jaw drop's narrowing for the inner opening; from
  /// 3%, full from 8%; only where dlib's outer lips stand taller than at rest, as a pucker's and
  /// a funnel's round lips do and a moustache hiding the corners does not; not on a head turned
  /// past 12°, nor where the lips' measure holds dlib's lips): the outer width over the eye corners' distance is held to dlib's ratio (σ
  /// `narrow_mouth_sigma`, cm) and the inner opening's height over its width to dlib's (σ
  /// `narrow_mouth_aspect_sigma`). A pucker's lips go forward, unseen, and at its L1 cost the fit
  /// left the mouth wider than dlib's (pucker 1 read 0.71; docs/PHOTO.md, Session 13). 0: off.
  double narrow_mouth_sigma = 0.05;
  double narrow_mouth_aspect_sigma = 0.02;
  /// A funnel's round opening, without a neutral photo (the identity fitted): where dlib's inner
  /// opening stands tall for its width (height over width from 0.44, full from 0.50) but is not a
  /// wide jaw drop's (its height under 0.28 of the eye corners' distance, full under 0.24) and its
  /// inner lips span less of the outer ones (inner width over outer under 0.785, full under
  /// 0.765), on a head turned under 25° (full to 12°) and where the lips' measure leaves dlib's lips alone, mouthFunnel costs this
  /// factor of its L1. The 68 points cannot tell funnel 0.6 + jaw 0.2 from jaw 0.4 on a face
  /// whose mouth the identity narrows (reprojection 0.0145 against 0.0143), and at the full cost
  /// the cheaper jaw drop won (funnel 0.00–0.15; docs/PHOTO.md, Session 20b). 1: off.
  double funnel_round_factor = 0.25;
};

/// The weight factor of a landmark placed by hand: its spread is 1/5 of a detected one's, so a
/// dragged point is followed, not averaged away against the expression prior.
inline constexpr double kPlacedLandmarkWeight = 25.0;

/// What the fit found. Pixels: x right, y down (the detector's).
struct PhotoFit {
  ImageCamera camera;               ///< weak perspective: pixel = s·(R·X).xy, y flipped, + offset.
  Eigen::VectorXd identity;         ///< kit identity coefficients.
  Eigen::VectorXd weights;          ///< the kit's expressions, in [0,1].
  Eigen::MatrixXd detected;         ///< 68×2, the landmarks fitted to.
  Eigen::MatrixXd fitted;           ///< 68×2, where the posed face's landmark vertices project.
  std::vector<int> vertex;          ///< 68: the vertex used for each (jaw: the contour choice).
  double reprojection = 0;          ///< mean |detected − fitted| / outer-eye-corner distance.
  /// Returns the head's yaw, pitch and roll in degrees (R = Rz(roll)·Ry(yaw)·Rx(pitch), right-handed, model frame y up, z toward the camera).
  Eigen::Vector3d angles_deg() const;
};

/// Holds the rows of the kit a fit needs (landmark vertices and contour candidates).
class PhotoFitter {
 public:
  PhotoFitter(const FaceKit& kit, LandmarkLayout layout);

  /// Fits the kit to 68 detected landmarks (68×2 pixels). Throws InvalidInput on bad sizes.
  PhotoFit fit(const Eigen::MatrixXd& landmarks, const PhotoFitOptions& options = {}) const;

  /// Returns the model points (68×3, cm, model frame) for identity c, weights w and vertices.
  Eigen::MatrixXd model_points(const Eigen::VectorXd& c, const Eigen::VectorXd& w, const std::vector<int>& vertex) const;

  const LandmarkLayout& layout() const { return layout_; }

 private:
  int row(int vertex) const;
  Eigen::Vector3d point(int r, const Eigen::VectorXd& c, const Eigen::VectorXd& w) const;
  std::vector<int> choose_contour(const ImageCamera& cam, const Eigen::VectorXd& c, const Eigen::VectorXd& w,
                                  const Eigen::MatrixXd& detected, bool silhouette, const Eigen::MatrixXd& offset) const;

  LandmarkLayout layout_;
  std::vector<std::string> names_;  ///< the kit's expression names.
  int K_ = 0, E_ = 0;
  std::vector<int> ids_;            ///< every vertex the fit can use.
  std::vector<int> row_of_;         ///< #V → row in ids_, or −1.
  Eigen::MatrixXd N_;               ///< |ids|×3 neutral positions.
  Eigen::MatrixXd I_, X_;           ///< (3·|ids|)×K identity and (3·|ids|)×E expression deltas.
  std::vector<Eigen::Vector3d> outward_;  ///< 68: the outline's outward direction (jaw).
  std::vector<std::pair<int, int>> sym_pairs_;   ///< left / right expression pairs pulled together (mouth but the smile, nose).
  std::vector<std::pair<int, int>> brow_pairs_;  ///< the brows' pairs, pulled one way: the far side to at most the near.
};

/// Returns `o` with what the image says that dlib's points may miss, measured around the 68
/// landmarks (68×2 pixels): each eye's closure and lids' reach (eye_state.h) and the lips'
/// height (mouth_state.h). The one route from an image to a fit's options (CLI, studio, bench).
PhotoFitOptions with_image_measures(PhotoFitOptions o, const RgbImage& image, const Eigen::MatrixXd& landmarks);

/// Fits one face's landmarks (68×2 pixels) with `o` and the image's measures around them
/// (with_image_measures); with `alternative` (another reading of the same face, 68×2: dlib's in a
/// smaller box, FaceLandmarks::smaller_box_points; 0 rows: none) both are fitted and the one the
/// face fits better, the lower reprojection error, kept (its points are the fit's `detected`).
/// `used`, when given, is set to the options of the fit kept. The still's route (CLI, bench, tests).
PhotoFit fit_readings(const PhotoFitter& fitter, const RgbImage& image, const Eigen::MatrixXd& landmarks,
                      const Eigen::MatrixXd& alternative, const PhotoFitOptions& o, PhotoFitOptions* used = nullptr);

/// Returns the landmark offsets (68×3 cm, model frame) a fit of a neutral photo leaves: what
/// its identity could not explain of the person's rest face as dlib sees it. Throws InvalidInput
/// when `neutral` is not a fit of 68 landmarks.
Eigen::MatrixXd neutral_offsets(const PhotoFit& neutral);

/// Returns `o` with what a neutral photo of the same person gives (mien photo --neutral): their
/// face shape (its identity, then held), the landmark offsets its fit leaves (neutral_offsets) and
/// their lids at rest (eye_lids_rest). `landmarks`: dlib's 68 on `image`. The one route from a
/// neutral photo to a fit's options (the CLI, the tests).
PhotoFitOptions with_neutral_photo(PhotoFitOptions o, const PhotoFitter& fitter, const RgbImage& image,
                                   const Eigen::MatrixXd& landmarks);

/// Frames with both eyes open a take needs before its own rest is read (take_eye_lids_rest).
inline constexpr int kTakeRestFrames = 5;

/// Returns the lids' rest of a take (4 numbers, as eye_lids: right above, below, left above,
/// below): each the median over the frames whose lids were measured and whose eyes are both
/// open (closure ≤ 0.15), or empty when fewer than kTakeRestFrames such frames. Most of a take is
/// the person at rest or talking, so the median is how their lids sit (docs/PHOTO.md, Session 10).
Eigen::VectorXd take_eye_lids_rest(const std::vector<PhotoFitOptions>& measured);

/// Fits an image sequence's landmarks (one 68×2 matrix a frame; empty = no face found, the
/// previous frame's result is held): identity from `identity` when given, else fitted on the
/// first frame with a face and then held; weights pulled toward the previous frame's
/// (`options.temporal`), camera warm-started. `measured`: empty, or one a frame, what
/// with_image_measures found in that frame (its eye_closure, eye_lids and mouth_height are
/// taken; the rest of `options` holds for every frame). Without `options.eye_lids_rest` and
/// with `options.take_rest`, the lids' rest is the take's own (take_eye_lids_rest; empty frames'
/// measures are skipped). Returns one fit a frame.
std::vector<PhotoFit> fit_sequence(const PhotoFitter& fitter, const std::vector<Eigen::MatrixXd>& frames,
                                   PhotoFitOptions options, const std::vector<PhotoFitOptions>& measured = {});

}  // namespace mien
