#pragma once
// Larger motion databases for scaling studies: real frames plus exact convex blends of them.
#include "mien/mocap/frames.h"

namespace mien {

/// Returns `target_size` frames made from `real` (markers, portraits, weights). If target_size
/// ≤ real.size(): a random subset of real frames (in their order). Otherwise: every real frame,
/// then blends Σ a_j F_j of 2 or 3 distinct random real frames with random convex weights a
/// (a_j ≥ 0, Σ a_j = 1). Portraits and markers are linear in the weights (p = p0 + Bp·w), so a
/// blend's rows are exactly the portrait and markers of its blended weights. Blends get a take
/// named "augmented" and frame = their row. Deterministic for a seed. Throws InvalidInput on
/// target_size < 1, or on fewer than 2 real frames when blends are needed.
MotionFrames augment_frames(const MotionFrames& real, int target_size, unsigned seed);

}  // namespace mien
