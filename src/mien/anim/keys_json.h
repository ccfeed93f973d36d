#pragma once
// KEYS.json, the key list of `mien animate --keys` (format: mien animate --help):
//   {"keys": [{"time": 0.0, "weights": {"jawOpen": 0.5}}, {"time": 1.0, "portrait": [...], "interp": "linear"}]}
// Every error is one InvalidInput line naming the file and the key.
#include <string>
#include <vector>

#include "mien/anim/anim.h"

namespace mien {

// One key of KEYS.json as read: weights or a portrait still to solve.
struct RawKey {
  Key key;
  bool has_portrait = false;
};

/// Parses KEYS.json text (`path` for messages): weights by ARKit name (either form) in [0,1],
/// finite, or a portrait (numbers) still to be solved; times ≥ 0 and strictly increasing.
std::vector<RawKey> parse_keys_json(const std::string& text, const std::string& path);
/// Reads and parses a KEYS.json file.
std::vector<RawKey> read_keys_json(const std::string& path);

}  // namespace mien
