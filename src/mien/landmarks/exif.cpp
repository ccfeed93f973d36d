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

// A TIFF block whose IFD0 holds one entry, Orientation = `orientation` (SHORT, one value).
std::string tiff_with_orientation(int orientation, bool big_endian) {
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
  return tiff;
}

const char kPngSignature[] = "\x89PNG\r\n\x1a\n";

uint32_t be32(const unsigned char* p) { return uint32_t{p[0]} << 24 | uint32_t{p[1]} << 16 | uint32_t{p[2]} << 8 | p[3]; }

// PNG's chunk CRC (ISO 3309, as zlib's crc32), over the type and the data.
uint32_t png_crc(const std::string& bytes) {
  uint32_t c = 0xFFFFFFFFu;
  for (const char ch : bytes) {
    c ^= static_cast<unsigned char>(ch);
    for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
  }
  return c ^ 0xFFFFFFFFu;
}

}  // namespace

int png_orientation(const std::string& bytes) {
  const auto* b = reinterpret_cast<const unsigned char*>(bytes.data());
  const size_t n = bytes.size();
  if (n < 8 || bytes.compare(0, 8, kPngSignature, 8) != 0) return 1;
  // Chunks: length (4, big-endian, at most 2³¹ − 1), type (4), data, CRC (4). The CRC is not
  // checked (stb checks none either); every length is checked against what is left.
  for (size_t p = 8; p + 8 <= n;) {
    const uint64_t len = be32(b + p);
    if (len > 0x7FFFFFFFu || len > n - p - 8) return 1;
    const std::string type = bytes.substr(p + 4, 4);
    if (type == "IEND") return 1;
    if (type == "eXIf") {  // one at most, by the standard: the first counts
      const unsigned char* d = b + p + 8;
      size_t dn = static_cast<size_t>(len);
      if (dn >= 6 && bytes.compare(p + 8, 6, std::string("Exif\0\0", 6)) == 0) d += 6, dn -= 6;
      const int o = tiff_orientation(d, dn);
      return o ? o : 1;
    }
    p += 12 + static_cast<size_t>(len);
  }
  return 1;
}

int image_orientation(const std::string& bytes) {
  return bytes.compare(0, 8, kPngSignature, 8) == 0 ? png_orientation(bytes) : jpeg_orientation(bytes);
}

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
  const std::string tiff = tiff_with_orientation(orientation, big_endian);
  const std::string body = std::string("Exif\0\0", 6) + tiff;
  const size_t len = body.size() + 2;
  std::string seg = "\xFF\xE1";
  seg += static_cast<char>(len >> 8), seg += static_cast<char>(len & 0xFF);
  return jpeg.substr(0, 2) + seg + body + jpeg.substr(2);
}

std::string png_with_orientation(const std::string& png, int orientation, bool big_endian) {
  if (png.size() < 33 || png.compare(0, 8, kPngSignature, 8) != 0 || png.compare(12, 4, "IHDR") != 0 ||
      be32(reinterpret_cast<const unsigned char*>(png.data()) + 8) != 13)
    throw InvalidInput("png_with_orientation: not a PNG (no signature and IHDR chunk)");
  const std::string body = "eXIf" + tiff_with_orientation(orientation, big_endian);
  auto put32 = [](std::string& s, uint32_t v) {
    for (int k = 3; k >= 0; --k) s += static_cast<char>((v >> (8 * k)) & 0xFF);
  };
  std::string chunk;
  put32(chunk, static_cast<uint32_t>(body.size() - 4));
  chunk += body;
  put32(chunk, png_crc(body));
  return png.substr(0, 33) + chunk + png.substr(33);
}

}  // namespace mien
