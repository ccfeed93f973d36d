// libFuzzer target: image files (PNG, JPEG, BMP, TGA, PNM, GIF, PSD, HDR …: whatever stb reads)
// through decode_image, the decoder of `mien photo`. A decoded image must have the size it says
// and stay within the limits; nothing may be allocated past them.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "mien/core/errors.h"
#include "mien/landmarks/image_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const mien::RgbImage im = mien::decode_image(std::string(reinterpret_cast<const char*>(data), size), "fuzz.img");
    if (im.width <= 0 || im.height <= 0 || im.width > mien::kMaxImageSide || im.height > mien::kMaxImageSide) std::abort();
    if (im.rgb.size() != static_cast<size_t>(im.width) * im.height * 3) std::abort();
  } catch (const mien::InvalidInput&) {
  }
  return 0;
}
