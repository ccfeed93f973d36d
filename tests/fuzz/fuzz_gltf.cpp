// libFuzzer target: glTF binary (.glb) through parse_gltf, and the parsed mesh's invariants.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "mien/core/errors.h"
#include "mien/io/gltf.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const mien::GltfMesh m = mien::parse_gltf(std::string(reinterpret_cast<const char*>(data), size), "fuzz.glb");
    for (const Eigen::MatrixXi& T : m.triangles)
      if (T.size() && (T.minCoeff() < 0 || T.maxCoeff() >= m.V.rows())) std::abort();
    for (const Eigen::MatrixXd& D : m.targets)
      if (D.rows() != m.V.rows()) std::abort();
  } catch (const mien::InvalidInput&) {
  }
  return 0;
}
