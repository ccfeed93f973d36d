// libFuzzer target: the float32 vertex file of solve --out-vertices (read_vertices_f32); the
// first byte picks the vertex count so shapes vary.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "mien/core/errors.h"
#include "mien/io/portrait_csv.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  static const std::string path = "/tmp/mien_fuzz_f32_" + std::to_string(::getpid()) + ".f32";
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data + 1, 1, size - 1, f);
  std::fclose(f);
  try {
    (void)mien::read_vertices_f32(path, static_cast<int>(data[0]) - 8);  // includes 0 and negatives
  } catch (const mien::InvalidInput&) {
  } catch (const mien::IoError&) {
  }
  return 0;
}
