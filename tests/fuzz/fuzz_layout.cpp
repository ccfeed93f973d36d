// libFuzzer target: layout CSV (parse_layout) and the layout's invariants.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "mien/core/errors.h"
#include "mien/io/layout.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const mien::Layout L = mien::parse_layout(text, "fuzz.csv");
    for (const auto& p : L.points)
      if (p.vertex < 0 || p.mirror < -1 || p.mirror >= L.size()) std::abort();
    L.check_vertices(1000);
  } catch (const mien::InvalidInput&) {
  }
  return 0;
}
