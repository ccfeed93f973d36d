// libFuzzer target: studio --script JSON (parse_script).
#include <cstdint>
#include <string>

#include "mien/core/errors.h"
#include "script.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    (void)mien::studio::parse_script(std::string(reinterpret_cast<const char*>(data), size), "fuzz.json");
  } catch (const mien::InvalidInput&) {
  }
  return 0;
}
