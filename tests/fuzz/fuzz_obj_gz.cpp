// libFuzzer target: gzip-compressed files through read_file (zlib) and read_obj, as a user's
// .obj.gz reaches them. The input is written to a temporary file because read_file opens paths.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "mien/core/errors.h"
#include "mien/io/obj.h"

namespace {
std::string temp_path() {
  static const std::string p = "/tmp/mien_fuzz_obj_gz_" + std::to_string(::getpid()) + ".obj.gz";
  return p;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = temp_path();
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return 0;
  std::fwrite(data, 1, size, f);
  std::fclose(f);
  try {
    (void)mien::read_obj(path);
  } catch (const mien::InvalidInput&) {
  } catch (const mien::IoError&) {
  }
  return 0;
}
