#pragma once
// Typed errors: bad input, I/O failure, numerical failure. Apps catch them at the edge.
#include <stdexcept>
#include <string>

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

}  // namespace mien
