// libFuzzer target: KEYS.json (mien animate --keys) through parse_keys_json, then what animate
// does with the keys: check_keys, sample at 30 fps. Properties: what the parser accepts passes
// check_keys; sampled weights are finite and stay in [0,1] (the cubic is monotone); a key's
// time gives back its weights; a timeline too long is refused, not allocated.
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "mien/anim/anim.h"
#include "mien/anim/keys_json.h"
#include "mien/core/errors.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::vector<mien::Key> keys;
  try {
    for (auto& r : mien::parse_keys_json(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json")) {
      if (r.has_portrait) {
        if (r.key.portrait.size() && !r.key.portrait.allFinite()) std::abort();  // NaN must be refused
        continue;                                                               // solved with a database
      }
      keys.push_back(std::move(r.key));
    }
  } catch (const mien::InvalidInput&) {
    return 0;
  }
  if (keys.empty()) return 0;
  try {
    mien::check_keys(keys, 0.0, 1.0);
  } catch (const mien::InvalidInput&) {
    std::abort();  // the parser accepted keys the animation refuses
  }
  const double fps = 30;
  const double frames = std::ceil(keys.back().time * fps - 1e-9) + 1;
  if (frames > 5000) {  // long timelines: only the cap is checked (sampling would be slow)
    if (frames > mien::kMaxFrames + 1) {
      try {
        mien::sample_times(keys, fps);
        std::abort();
      } catch (const mien::InvalidInput&) {
      }
    }
    return 0;
  }
  const Eigen::MatrixXd W = mien::sample(keys, fps);
  if (W.rows() != mien::sample_times(keys, fps).size() || !W.allFinite()) std::abort();
  if (W.minCoeff() < -1e-9 || W.maxCoeff() > 1 + 1e-9) std::abort();
  for (const mien::Key& k : keys)
    if ((mien::evaluate(keys, k.time) - k.weights).cwiseAbs().maxCoeff() > 1e-9) std::abort();
  return 0;
}
