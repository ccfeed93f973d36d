#pragma once
// How tall the lips are, read from the image down the mouth's centre line. dlib's lip points
// can miss an open mouth: inside a dark beard they land on a closed one (the lower lip 30 px
// high on a 512-px render of jawOpen 0.5), though the lips and the mouth's inside still show
// red against the beard and against skin.
#include <Eigen/Core>

#include "mien/core/image.h"

namespace mien {

struct MouthState {
  /// true: lips framed by a beard, the case dlib misses: a run of lip colour (at least 70% of it)
  /// with dark hair below it. false: none, or not in a beard (dlib's points are then the better).
  bool found = false;
  double top = 0;      ///< pixels along the centre line from the corners' midpoint (negative: above).
  double bottom = 0;   ///< the last lip-coloured pixel before the chin, same units.
  double height() const { return bottom - top; }
};

/// Measures the lips of a face whose 68 landmarks (68×2, pixels) are given: the skin's colour
/// from the cheekbones (above any beard); down the line through the mouth corners' midpoint,
/// perpendicular to the corner line, from the nose's base (landmark 33) to the chin (8), the
/// pixels redder than the skin and not darker than a third of it (lips, and the mouth's inside;
/// not skin, beard, teeth or a dark opening); `top` is the first of them, `bottom` the last,
/// `found` when a beard frames them (see MouthState::found).
/// Throws InvalidInput on bad sizes.
MouthState measure_mouth(const RgbImage& image, const Eigen::MatrixXd& landmarks);

}  // namespace mien
