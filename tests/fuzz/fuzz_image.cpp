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
    // 4 MP: the cap is what is tested; decoding 134 MP under ASan would take minutes a run.
    const mien::RgbImage im =
        mien::decode_image(std::string(reinterpret_cast<const char*>(data), size), "fuzz.img", 1L << 22);
    if (im.width <= 0 || im.height <= 0 || static_cast<long>(im.width) * im.height > (1L << 22)) std::abort();
    if (im.rgb.size() != static_cast<size_t>(im.width) * im.height * 3) std::abort();
  } catch (const mien::InvalidInput&) {
  }
  return 0;
}
