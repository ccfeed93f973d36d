// libFuzzer target: portrait CSV (parse_portraits).
#include <cstdint>
#include <cstdlib>
#include <string>

#include "mien/core/errors.h"
#include "mien/io/portrait_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const Eigen::MatrixXd P = mien::parse_portraits(text, "fuzz.csv");
    if (P.rows() < 1 || P.cols() < 2 || P.cols() % 2 || !P.allFinite()) std::abort();
  } catch (const mien::InvalidInput&) {
  }
  return 0;
}
