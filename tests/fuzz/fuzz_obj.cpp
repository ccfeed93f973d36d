// libFuzzer target: OBJ text (parse_obj), then the mesh's own invariants.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "mien/core/errors.h"
#include "mien/io/obj.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const mien::Mesh m = mien::parse_obj(text, "fuzz.obj");
    // Whatever parses must be safe to use: every corner indexes V (and UV), triangles fan out.
    for (int v : m.corner_v)
      if (v < 0 || v >= m.V.rows()) std::abort();
    for (int t : m.corner_uv)
      if (t < -1 || t >= m.UV.rows()) std::abort();
    const Eigen::MatrixXi T = m.triangles();
    if (T.size() && (T.minCoeff() < 0 || T.maxCoeff() >= m.V.rows())) std::abort();
  } catch (const mien::InvalidInput&) {
  }
  return 0;
}
