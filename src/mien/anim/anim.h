#pragma once
// Keys on a timeline and the interpolation of weights between them, sampled at a frame rate.
//
// A key holds a pose at a time: its weights (any fixed count per timeline: the 52 ARKit
// weights for files, the kit's 53 in the studio) and, optionally, the portrait and pins it
// was posed with. The segment from key i to key i+1 is interpolated by key i's mode:
//   Cubic (default): monotone piecewise-cubic Hermite (Fritsch–Butland tangents, as PCHIP),
//     C¹, never leaves the range of its two keys, so weights in [0,1] stay in [0,1];
//   Linear; Step (holds key i's value until key i+1).
#include <Eigen/Core>
#include <string>
#include <vector>

namespace mien {

enum class Interp { Cubic, Linear, Step };

/// Returns "cubic", "linear" or "step"; parse_interp is the inverse (throws InvalidInput).
const char* interp_name(Interp m);
Interp parse_interp(const std::string& s);

struct Key {
  double time = 0;              ///< seconds.
  Eigen::VectorXd weights;      ///< the pose, #weights (same count in every key).
  Eigen::RowVectorXd portrait;  ///< optional: the portrait the pose was made from (1×142).
  std::vector<int> pins;        ///< optional: pinned portrait points.
  Interp interp = Interp::Cubic;  ///< how the segment to the next key is interpolated.
};

/// Same time, mode, pins and the same weights and portrait, value for value (sizes included).
bool operator==(const Key& a, const Key& b);

/// Throws InvalidInput naming the key ("key 3 (t=1.5)…") unless there is at least one key,
/// times are finite, ≥ 0 and strictly increasing, every key has the same number of weights,
/// all finite and within [lo, hi] (the default [0,1]).
void check_keys(const std::vector<Key>& keys, double lo = 0.0, double hi = 1.0);

/// Returns the interpolated weights at time t (clamped to the first/last key's time).
/// Keys must pass check_keys.
Eigen::VectorXd evaluate(const std::vector<Key>& keys, double t);

/// Returns the weights at every frame from time 0 to the last key: frame f is at f/fps, and
/// the last frame is the first at or after the last key (before the first key and after the
/// last, the end keys hold). #frames = ceil(last·fps − 1e-9) + 1. Result: #frames×#weights.
/// More than kMaxFrames frames (9 h at 30 fps) is refused (InvalidInput) before allocating:
/// a key at t = 1e15 s would otherwise ask for 10¹⁶ rows.
inline constexpr long kMaxFrames = 1000000;
Eigen::MatrixXd sample(const std::vector<Key>& keys, double fps);

/// Times of the frames sample() returns.
Eigen::VectorXd sample_times(const std::vector<Key>& keys, double fps);

/// Returns the monotone cubic tangents (Fritsch–Butland) of values y at increasing times t,
/// one per point: 0 at a local extremum, so no segment leaves its end values' range.
Eigen::VectorXd monotone_tangents(const Eigen::VectorXd& t, const Eigen::VectorXd& y);

/// Returns the index of the key at `time` (within `tolerance` seconds), or -1.
int key_at(const std::vector<Key>& keys, double time, double tolerance = 1e-6);

/// Inserts `key` in time order, replacing a key at the same time; returns its index.
int insert_key(std::vector<Key>& keys, Key key, double tolerance = 1e-6);

}  // namespace mien
