#pragma once
// The 68 face landmarks (iBUG 300-W order) of the largest face in an image, found by dlib's
// frontal HOG detector and its shape predictor. Its own target (mien_landmarks): dlib stays
// in landmarks.cpp; this header has no dlib types. Image files: image_io.h (stb).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <string>

#include "mien/core/image.h"
#include "mien/landmarks/image_io.h"  // read_image, write_png

namespace mien {

/// Returns the path of shape_predictor_68_face_landmarks.dat: $MIEN_DLIB_MODEL, else the
/// data folder, else /usr/share/dlib (plain, or .bz2 decompressed into the user folder once).
/// Throws IoError saying how to install it (Debian: apt-get install libdlib-data) when missing.
std::string find_landmark_model();

/// The 68 landmarks of one face, in image pixels (x right, y down, pixel centres at integers)
/// of the image given to the detector, however it had to be turned to find the face.
struct FaceLandmarks {
  Eigen::Matrix<double, 68, 2> points = Eigen::Matrix<double, 68, 2>::Zero();
  Eigen::AlignedBox2d box;  ///< the detector's face box, pixels.
  int faces_found = 0;      ///< faces the detector saw (the largest is kept).
  /// Quarter turns clockwise the image was turned for the face to be found: 0 as given, 1
  /// (90°), 3 (270°) or 2 (180°), tried in that order when no sure face (dlib score ≥ 0.5) is
  /// found as given; a turned face is kept only when it outscores the given one by 0.3.
  int turn = 0;
  /// dlib's detection confidence of the face kept (0 at its threshold). The turns are judged by
  /// the best face's score (any face as given may be a false one), the face kept is the largest.
  double score = 0;
  /// The face read again in a box 10% smaller about the box's centre, when the predictor's mouth
  /// (48–67) moves there by more than kBoxJump of the eye corners' distance (0 rows else; same
  /// pixels as `points`). dlib's boxes come in its pyramid's steps of 6/5, and on a face far from
  /// the adults it learnt (a synthetic infant's short lower face) the answer can jump with the
  /// box: the mouth on the chin in one, right in the other. Which is right the fit tells
  /// (photo.h, fit_readings); on adults the mouth moves 0.05 at most (docs/PHOTO.md, Session 15).
  Eigen::Matrix<double, Eigen::Dynamic, 2> smaller_box_points;
};

/// The mouth's move, over the eye corners' distance, from which a second reading is kept.
inline constexpr double kBoxJump = 0.15;

/// Milliseconds spent in each step of the last detect() call.
/// The scans' split, in the thread's CPU time (what one free core takes, whatever the machine's
/// load): the scan as given, the turned rescans, the scan at twice the resolution (with its
/// resampling), the near misses' regions at four and eight times, and the landmarks step.
struct DetectTimings {
  double convert_ms = 0, detect_ms = 0, landmarks_ms = 0;
  double upright_cpu_ms = 0, turns_cpu_ms = 0, finer_cpu_ms = 0, near_cpu_ms = 0, landmarks_cpu_ms = 0;
};

/// dlib's frontal face detector + 68-point shape predictor, loaded once (the model is ~100 MB,
/// about a second to load). Detection runs on a copy downscaled to at most `detect_pixels`
/// pixels (HOG at upsample 0 finds faces down to a box of about 52 px there, and smaller ones at
/// twice that resolution when none is found: `finer_scan`); landmarks run at full size.
class LandmarkDetector {
 public:
  /// Loads the model from `model_path` (find_landmark_model() when empty). Throws IoError.
  explicit LandmarkDetector(const std::string& model_path = "");
  ~LandmarkDetector();
  LandmarkDetector(const LandmarkDetector&) = delete;
  LandmarkDetector& operator=(const LandmarkDetector&) = delete;

  /// Returns the landmarks of the largest face, or nothing when no face is found.
  /// detect_pixels: the downscaled detection image's area bound (0 = detect at full size).
  /// turns: when no sure face (score ≥ 0.5) is found as given, look again on the image turned 90°,
  /// 270° and 180° (a photo stored sideways with no EXIF tag), each a HOG scan of the downscaled
  /// copy more; a turned face must outscore the given one by 0.3.
  /// finer_scan: when no face is found at all (any turn), scan the image as given once more at
  /// twice the downscaled copy's resolution (dlib's upsample 1, 4× its pixels), which finds faces
  /// down to about 26 px of the copy, not 52; and when that finds none either, at four times its
  /// resolution (faces down to about 16 px of the copy, 13 in a larger image): the whole image
  /// when it is under a quarter of detect_pixels, else only the regions around that scan's two
  /// best near misses (a HOG score of −1.5 to 0: a face under its reach scores so there).
  std::optional<FaceLandmarks> detect(const RgbImage& image, double detect_pixels = 640.0 * 480.0, bool turns = true,
                                      bool finer_scan = true) const;

  /// Returns the landmarks inside a given face box (skips the detection of the box): for
  /// re-fitting a face whose box is known, e.g. from the previous video frame. A face rolled past
  /// 10° is read a second time turned upright, which runs the detector on the upright crop (as
  /// detect() does, not safe to call from two threads at once). The image is not turned: for a
  /// face detect() found turned (FaceLandmarks::turn ≠ 0), call detect() again instead.
  FaceLandmarks landmarks_in_box(const RgbImage& image, const Eigen::AlignedBox2d& box) const;

  const DetectTimings& last_timings() const { return timings_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  mutable DetectTimings timings_;
};

}  // namespace mien
