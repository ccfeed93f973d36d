#pragma once
// Typed errors: bad input, I/O failure, numerical failure. Apps catch them at the edge.
#include <stdexcept>
#include <string>
#include <string_view>

namespace mien {

/// Input that is malformed or inconsistent (a broken file, a wrong layout, a bad argument).
struct InvalidInput : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// A file that cannot be opened, read or written.
struct IoError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A decomposition or solve that failed.
struct SolverError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Returns `s` fit to quote in a one-line message: at most `max` characters, bytes outside
/// printable ASCII shown as '?', "…" when cut (a binary file's "header" can be anything).
inline std::string printable(std::string_view s, size_t max = 40) {
  std::string out;
  for (size_t i = 0; i < s.size() && i < max; ++i) out += (s[i] >= 0x20 && s[i] < 0x7f) ? s[i] : '?';
  if (s.size() > max) out += "...";
  return out;
}

}  // namespace mien
