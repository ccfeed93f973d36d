// libFuzzer target: the EXIF Orientation parser (exif.h) on any bytes, as decode_image meets it
// in a JPEG's APP1 before stb decodes anything. The tag read must be 1–8; turning a small image
// by it and back by its inverse must give the image back; a tag inserted after a JPEG's SOI
// must be the one read.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "mien/core/errors.h"
#include "mien/landmarks/exif.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const int o = mien::jpeg_orientation(bytes);
  if (o < 1 || o > 8) std::abort();
  mien::RgbImage im(3, 2);
  for (size_t i = 0; i < im.rgb.size(); ++i) im.rgb[i] = static_cast<std::uint8_t>(i < size ? data[i] : i);
  static constexpr int kInverse[9] = {0, 1, 2, 3, 4, 5, 8, 7, 6};
  const mien::RgbImage shown = mien::orient_image(im, o);
  if ((o >= 5 ? shown.height : shown.width) != 3) std::abort();
  if (mien::orient_image(shown, kInverse[o]).rgb != im.rgb) std::abort();
  if (size >= 2 && data[0] == 0xFF && data[1] == 0xD8) {
    const int want = 1 + static_cast<int>(size % 8);
    if (mien::jpeg_orientation(mien::jpeg_with_orientation(bytes, want, size % 2)) != want) std::abort();
  }
  return 0;
}
