// libFuzzer target: Live Link Face CSV (parse_livelink) and the take's invariants.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "mien/core/errors.h"
#include "mien/io/livelink.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const mien::Take t = mien::parse_livelink(text, "fuzz.csv");
    if (t.weights.cols() != 52 || t.weights.rows() != static_cast<Eigen::Index>(t.timecodes.size())) std::abort();
    if (t.weights.size() && (t.weights.minCoeff() < 0 || t.weights.maxCoeff() > 1)) std::abort();
    if (t.missing_columns != static_cast<int>(t.missing.size())) std::abort();
  } catch (const mien::InvalidInput&) {
  }
  return 0;
}
