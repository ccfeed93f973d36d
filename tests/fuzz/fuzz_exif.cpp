// libFuzzer target: the EXIF Orientation parsers (exif.h) on any bytes, as decode_image meets
// them in a JPEG's APP1 or a PNG's eXIf chunk before stb decodes anything. The tags read must be
// 1–8; turning a small image by one and back by its inverse must give the image back, and so must
// the point maps; a tag inserted after a JPEG's SOI, or after a PNG's IHDR, must be the one read.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "mien/core/errors.h"
#include "mien/landmarks/exif.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const int o = mien::jpeg_orientation(bytes);
  if (o < 1 || o > 8) std::abort();
  const int p = mien::png_orientation(bytes), any = mien::image_orientation(bytes);
  if (p < 1 || p > 8 || any != (size >= 8 && data[0] == 0x89 ? p : o)) std::abort();
  if (p != 1 && o != 1) std::abort();  // a file is a PNG or a JPEG, not both
  mien::RgbImage im(3, 2);
  for (size_t i = 0; i < im.rgb.size(); ++i) im.rgb[i] = static_cast<std::uint8_t>(i < size ? data[i] : i);
  static constexpr int kInverse[9] = {0, 1, 2, 3, 4, 5, 8, 7, 6};
  const mien::RgbImage shown = mien::orient_image(im, o);
  if ((o >= 5 ? shown.height : shown.width) != 3) std::abort();
  if (mien::orient_image(shown, kInverse[o]).rgb != im.rgb) std::abort();
  for (int q = 1; q <= 8; ++q) {  // the point maps, on the shown image's size, undo each other
    const mien::PixelPoint a{static_cast<double>(size % 3), static_cast<double>(size % 2)};
    const mien::PixelPoint b = mien::oriented_point(a, 3, 2, q);
    const mien::PixelPoint c = mien::oriented_point(b, q >= 5 ? 2 : 3, q >= 5 ? 3 : 2, mien::inverse_orientation(q));
    if (c.x != a.x || c.y != a.y) std::abort();
  }
  if (size >= 33 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n", 8) == 0 && bytes.compare(12, 4, "IHDR") == 0 &&
      data[8] == 0 && data[9] == 0 && data[10] == 0 && data[11] == 13) {
    const int want = 1 + static_cast<int>(size % 8);
    if (mien::png_orientation(mien::png_with_orientation(bytes, want, size % 2)) != want) std::abort();
  }
  if (size >= 2 && data[0] == 0xFF && data[1] == 0xD8) {
    const int want = 1 + static_cast<int>(size % 8);
    if (mien::jpeg_orientation(mien::jpeg_with_orientation(bytes, want, size % 2)) != want) std::abort();
  }
  return 0;
}
