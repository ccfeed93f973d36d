#pragma once
// How open each eye is, read from the image around dlib's eye points. dlib's 68-point model
// hardly moves its lid points when an eye shuts (on a render of a shut eye they stay where an
// open eye's would be), so a blink or a wink never reaches the fit through them. The image
// shows it plainly: an open eye is a band of non-skin (lash lines, iris, sclera) about 0.4 eye
// widths tall; a shut one is a lash line only.
#include <Eigen/Core>

#include "mien/core/image.h"

namespace mien {

/// Openness at which an eye reads as fully open (0 closure), and as shut (1): the non-skin
/// band's height over the eye width. Measured on renders of the kit (open 0.475, shut 0.075) and
/// on the two test photos (open: 0.44–0.60); docs/PHOTO.md.
inline constexpr double kEyeOpen = 0.40;
inline constexpr double kEyeShut = 0.07;
/// The least openness an open eye reads at full resolution (renders and photos: 0.45–0.60). On a
/// small eye the scan's one-pixel sample may cost it more than the margin to kEyeOpen; the open
/// end of the closure is then lowered by the excess (measure_eyes).
inline constexpr double kEyeOpenRead = 0.45;
/// How far the lid scan runs across the corner line each way, over the eye width: a lid's reach
/// (EyeState::above / below) at this end is a bound (lashes, liner or a brow's shadow run on),
/// not a measure.
inline constexpr double kLidScanReach = 0.5;

struct EyeState {
  /// Per eye (0: landmarks 36–41, the subject's right eye; 1: 42–47, the left): the height of
  /// the non-skin band through the eye's middle half, over the corner-to-corner width.
  Eigen::Vector2d openness = Eigen::Vector2d::Constant(kEyeOpen);
  /// Per eye: how far that band reaches above the corner line (the upper lid) and below it (the
  /// lower lid), over the width (upper quartiles over the eye's middle half, each on its own).
  Eigen::Vector2d above = Eigen::Vector2d::Constant(kEyeOpen / 2);
  Eigen::Vector2d below = Eigen::Vector2d::Constant(kEyeOpen / 2);
  /// Per eye, in [0, 1]: 0 at kEyeOpen and above, 1 at kEyeShut and below, linear between (on an
  /// eye under 20 px wide, 0 from kEyeOpen less what a pixel costs past kEyeOpenRead − kEyeOpen).
  Eigen::Vector2d closure = Eigen::Vector2d::Zero();
};

/// Measures both eyes of a face whose 68 landmarks (68×2, pixels) are given: skin colour from
/// the cheek under each eye; along each line across the eye (perpendicular to the corner line,
/// over its middle half) the longest run of pixels that are darker than the skin or whiter
/// (less saturated) than it and that crosses the corner line; the openness is the upper quartile
/// of those runs. Throws InvalidInput on bad sizes. Eyes outside the image read as open.
EyeState measure_eyes(const RgbImage& image, const Eigen::MatrixXd& landmarks);

/// Returns the lids' reach (above and below the corner line) of both eyes as PhotoFitOptions
/// takes them: (right above, right below, left above, left below).
Eigen::VectorXd eye_lids(const EyeState& eyes);

}  // namespace mien
