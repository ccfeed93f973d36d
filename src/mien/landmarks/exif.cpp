#include "mien/landmarks/exif.h"

#include <algorithm>
#include <cstdint>

#include "mien/core/errors.h"

namespace mien {
namespace {

// Bytes are read through these: every offset is checked against the end first (the file is
// untrusted; offsets inside the TIFF block are 32-bit and may point anywhere).
struct Reader {
  const unsigned char* p;
  size_t n;
  bool big = false;
  bool has(uint64_t at, uint64_t len) const { return at <= n && len <= n - at; }
  unsigned u16(size_t at) const { return big ? (p[at] << 8 | p[at + 1]) : (p[at + 1] << 8 | p[at]); }
  uint32_t u32(size_t at) const {
    return big ? (uint32_t{p[at]} << 24 | uint32_t{p[at + 1]} << 16 | uint32_t{p[at + 2]} << 8 | p[at + 3])
               : (uint32_t{p[at + 3]} << 24 | uint32_t{p[at + 2]} << 16 | uint32_t{p[at + 1]} << 8 | p[at]);
  }
};

// The Orientation in a TIFF block (the APP1 segment after "Exif\0\0"), 0 when absent or bad.
int tiff_orientation(const unsigned char* p, size_t n) {
  Reader r{p, n};
  if (!r.has(0, 8)) return 0;
  if (p[0] == 'M' && p[1] == 'M') r.big = true;
  else if (!(p[0] == 'I' && p[1] == 'I')) return 0;
  if (r.u16(2) != 42) return 0;
  const uint32_t ifd = r.u32(4);
  if (!r.has(ifd, 2)) return 0;
  const unsigned count = r.u16(ifd);
  for (unsigned i = 0; i < count; ++i) {
    const uint64_t e = uint64_t{ifd} + 2 + 12ull * i;
    if (!r.has(e, 12)) return 0;
    if (r.u16(e) != 0x0112) continue;
    const unsigned type = r.u16(e + 2);
    const uint32_t values = r.u32(e + 4);
    // SHORT, as the standard says; LONG from a few writers. One value, stored in the entry.
    const uint32_t v = values != 1 ? 0 : type == 3 ? r.u16(e + 8) : type == 4 ? r.u32(e + 8) : 0;
    return v >= 1 && v <= 8 ? static_cast<int>(v) : 0;
  }
  return 0;
}

}  // namespace

int jpeg_orientation(const std::string& bytes) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t n = bytes.size();
  if (n < 4 || b[0] != 0xFF || b[1] != 0xD8) return 1;
  size_t p = 2;
  while (p + 4 <= n) {
    if (b[p] != 0xFF) return 1;  // not a marker: the header is corrupt, stb will say so
    const unsigned m = b[p + 1];
    if (m == 0xFF) {  // fill byte before a marker
      ++p;
      continue;
    }
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD8)) {  // markers without a length
      p += 2;
      continue;
    }
    if (m == 0xDA || m == 0xD9) return 1;  // the scan or the end: the tag comes before them
    const size_t len = static_cast<size_t>(b[p + 2]) << 8 | b[p + 3];  // counts itself
    if (len < 2 || len > n - p - 2) return 1;
    // APP1 also carries XMP ("http://ns.adobe.com/xap/1.0/"): only the first Exif one counts.
    if (m == 0xE1 && len >= 2 + 6 + 8 && bytes.compare(p + 4, 6, std::string("Exif\0\0", 6)) == 0) {
      const int o = tiff_orientation(b + p + 10, len - 8);
      return o ? o : 1;
    }
    p += 2 + len;
  }
  return 1;
}

RgbImage orient_image(const RgbImage& stored, int orientation) {
  if (orientation < 1 || orientation > 8) throw InvalidInput("orient_image: EXIF orientation " + std::to_string(orientation) + " (1–8)");
  const int W = stored.width, H = stored.height;
  if (orientation == 1) return stored;
  const bool swap = orientation >= 5;
  RgbImage out(swap ? H : W, swap ? W : H);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const PixelPoint q = oriented_point({static_cast<double>(x), static_cast<double>(y)}, W, H, orientation);
      std::copy_n(stored.at(x, y), 3, out.at(static_cast<int>(q.x), static_cast<int>(q.y)));
    }
  return out;
}

RgbImage turn_image(const RgbImage& image, int quarter_turns) {
  return orient_image(image, quarter_turn_orientation(quarter_turns));
}

std::string jpeg_with_orientation(const std::string& jpeg, int orientation, bool big_endian) {
  if (jpeg.size() < 2 || static_cast<unsigned char>(jpeg[0]) != 0xFF || static_cast<unsigned char>(jpeg[1]) != 0xD8)
    throw InvalidInput("jpeg_with_orientation: not a JPEG (no SOI marker)");
  auto put16 = [&](std::string& s, unsigned v) {
    if (big_endian) s += static_cast<char>(v >> 8), s += static_cast<char>(v & 0xFF);
    else s += static_cast<char>(v & 0xFF), s += static_cast<char>(v >> 8);
  };
  auto put32 = [&](std::string& s, uint32_t v) {
    if (big_endian) put16(s, v >> 16), put16(s, v & 0xFFFF);
    else put16(s, v & 0xFFFF), put16(s, v >> 16);
  };
  // TIFF header, IFD0 at offset 8 with one entry (Orientation, SHORT, 1 value), no next IFD.
  std::string tiff = big_endian ? "MM" : "II";
  put16(tiff, 42);
  put32(tiff, 8);
  put16(tiff, 1);
  put16(tiff, 0x0112);
  put16(tiff, 3);
  put32(tiff, 1);
  put16(tiff, static_cast<unsigned>(orientation));
  put16(tiff, 0);
  put32(tiff, 0);
  const std::string body = std::string("Exif\0\0", 6) + tiff;
  const size_t len = body.size() + 2;
  std::string seg = "\xFF\xE1";
  seg += static_cast<char>(len >> 8), seg += static_cast<char>(len & 0xFF);
  return jpeg.substr(0, 2) + seg + body + jpeg.substr(2);
}

}  // namespace mien
