#include "mien/landmarks/image_io.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <cctype>
#include <algorithm>
#include <climits>
#include <cstdint>
#include <filesystem>

#include <zlib.h>

#include "mien/core/errors.h"
#include "mien/io/file.h"
#include "mien/landmarks/exif.h"

namespace mien {
namespace {

bool starts_with(const std::string& b, const char* magic, size_t n) { return b.size() >= n && b.compare(0, n, magic, n) == 0; }

// A PNG chunk's big-endian 32-bit field at b[i, i + 4) (the caller has checked the bounds).
uint64_t be32(const std::string& b, size_t i) {
  return static_cast<uint64_t>(static_cast<unsigned char>(b[i])) << 24 | static_cast<unsigned char>(b[i + 1]) << 16 |
         static_cast<unsigned char>(b[i + 2]) << 8 | static_cast<unsigned char>(b[i + 3]);
}

// stb_image 2.27 (Debian's) writes past its Huffman arrays when a JPEG DHT table declares more
// than 256 codes (fuzz_image found it: h->size[257], then values[256]); 2.28 refuses those. The
// check mirrors stb's own DHT loop at every FF C4 in the file (entropy-coded data cannot hold one:
// FF is stuffed there as FF 00), so no table stb would build can get past it. Returns "" or why.
std::string jpeg_huffman_problem(const std::string& b) {
  auto at = [&](size_t i) -> int { return i < b.size() ? static_cast<unsigned char>(b[i]) : 0; };  // stb reads 0 past the end
  for (size_t i = 0; i + 1 < b.size(); ++i) {
    if (at(i) != 0xFF || at(i + 1) != 0xC4) continue;
    long L = (at(i + 2) << 8 | at(i + 3)) - 2;
    size_t p = i + 4;
    while (L > 0 && p < b.size()) {
      int n = 0;
      for (int k = 0; k < 16; ++k) n += at(p + 1 + k);
      if (n > 256) return "a JPEG Huffman table declares " + std::to_string(n) + " codes (at most 256)";
      p += 17 + n;
      L -= 17 + n;
    }
  }
  return "";
}

// stb 2.27 does not clear its decoder state (2.28 does): a scan that decodes with a Huffman table
// no DHT has defined reads whatever the heap held, and stb's own assert on the code fails (abort,
// in Debian's libstb as in the fuzz build) once an earlier image left the right bytes there
// (fuzz_image, Session 17's CI stop at run 140 k; the file alone decodes to "unknown marker").
// The markers are walked as stb walks them (a segment's payload skipped by its length, a scan's
// entropy-coded data up to the next marker, other bytes up to the next FF), so a thumbnail inside an APP1 segment is not read
// as the image's own. A sequential scan decodes with its DC and AC tables; a progressive one with
// its DC table in a first DC scan and its AC table in an AC scan (as stb does). Returns "" or why;
// whatever else is wrong is left for stb to say.
std::string jpeg_scan_table_problem(const std::string& b) {
  const size_t n = b.size();
  auto u8 = [&](size_t i) -> unsigned { return static_cast<unsigned char>(b[i]); };
  size_t i = b.find_first_not_of('\xFF');
  if (i == std::string::npos || u8(i) != 0xD8) return "";
  ++i;
  bool defined[2][4] = {}, progressive = false;
  while (i < n) {
    // Bytes that are not a marker are skipped to the next FF, as stb skips them ("extra padding").
    while (i < n && u8(i) != 0xFF) ++i;
    while (i < n && u8(i) == 0xFF) ++i;  // fill bytes
    if (i >= n) return "";
    const unsigned m = u8(i++);
    if (m == 0xD9) return "";
    if (m == 0x01 || (m >= 0xD0 && m <= 0xD7)) continue;
    if (i + 2 > n) return "";
    const size_t len = u8(i) << 8 | u8(i + 1);
    if (len < 2 || i + len > n) return "";
    const size_t s = i + 2, e = i + len;  // the payload
    if (m == 0xC4) {
      for (size_t p = s; p + 17 <= e;) {
        const unsigned tc = u8(p) >> 4, th = u8(p) & 15;
        if (tc > 1 || th > 3) return "";
        size_t codes = 0;
        for (size_t k = 1; k <= 16; ++k) codes += u8(p + k);
        defined[tc][th] = true;
        p += 17 + codes;
      }
    } else if (m >= 0xC0 && m <= 0xC2) {
      progressive = m == 0xC2;
    } else if (m == 0xDA) {
      if (s >= e) return "";
      const size_t comps = u8(s);
      if (s + 1 + 2 * comps + 3 > e) return "";
      const unsigned ss = u8(s + 1 + 2 * comps), ah = u8(s + 3 + 2 * comps) >> 4;
      for (size_t k = 0; k < comps; ++k) {
        const unsigned td = u8(s + 2 + 2 * k) >> 4, ta = u8(s + 2 + 2 * k) & 15;
        if (td > 3 || ta > 3) return "";
        const bool dc = !progressive || (ss == 0 && ah == 0), ac = !progressive || ss > 0;
        if ((dc && !defined[0][td]) || (ac && !defined[1][ta]))
          return std::string("a JPEG scan decodes with Huffman table ") + (dc && !defined[0][td] ? "DC " : "AC ") +
                 std::to_string(dc && !defined[0][td] ? td : ta) + ", which no table before it defines";
      }
      // The entropy-coded data: up to the next marker (FF then neither 00, a fill FF nor a restart).
      i = e;
      while (i + 1 < n && !(u8(i) == 0xFF && u8(i + 1) != 0x00 && u8(i + 1) != 0xFF && (u8(i + 1) < 0xD0 || u8(i + 1) > 0xD7)))
        ++i;
      if (i + 1 >= n) return "";
      continue;
    }
    i = e;
  }
  return "";
}

// stb 2.27 calls memcpy(NULL, …, 0) for a zero-length IDAT chunk before any data (UB that
// fuzz_image's UBSan stops on; harmless in practice). Such chunks carry nothing: they are
// dropped (stb checks no CRC). Returns the bytes unchanged when there is none; throws
// InvalidInput (without the file name) for an IDAT longer than the file.
std::string without_empty_idat(const std::string& b) {
  std::string out;
  size_t p = 8, kept = 0;  // b[kept, p) is still to copy
  while (p + 8 <= b.size()) {
    const uint64_t len = be32(b, p);
    // stb 2.27 grows its IDAT buffer to what a chunk declares before reading it: a 619-byte
    // PNG asked for 2 GB (fuzz_image's seventh run). An IDAT past the end of the file is refused.
    if (b.compare(p + 4, 4, "IDAT") == 0 && len > b.size() - p - 8)
      throw InvalidInput("an IDAT chunk of " + std::to_string(len) + " bytes, past the end of the file");
    if (len == 0 && b.compare(p + 4, 4, "IDAT") == 0) {
      out.append(b, kept, p - kept);
      kept = p + 12;  // length, type, CRC
    }
    if (len > b.size() - p - 8) break;
    p += 12 + len;
  }
  if (kept == 0) return b;
  if (kept < b.size()) out.append(b, kept, std::string::npos);
  return out;
}

// stb checks no chunk CRC: a PNG damaged inside its IDAT decodes to garbage pixels (fitted as a face, or "no
// face found"), and one cut at a chunk's end fails with no reason. Critical chunks (IHDR, PLTE,
// IDAT, IEND: an upper-case first letter) must match their CRC, as libpng requires; a walk that
// ends before IEND is a truncated file. Returns "" or why.
std::string png_chunk_problem(const std::string& b) {
  size_t p = 8;
  while (p + 12 <= b.size()) {
    const uint64_t len = be32(b, p);
    if (len > b.size() - p - 12) break;
    const std::string type = b.substr(p + 4, 4);
#ifndef FUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION  // a fuzzer cannot forge CRCs: it would stop here
    if (std::isupper(static_cast<unsigned char>(type[0]))) {
      const auto* d = reinterpret_cast<const Bytef*>(b.data() + p + 4);
      if (crc32(crc32(0L, Z_NULL, 0), d, static_cast<uInt>(len + 4)) != be32(b, p + 8 + len))
        return "the PNG's " + type + " chunk fails its CRC (a corrupt file)";
    }
#endif
    if (type == "IEND") return "";
    p += 12 + len;
  }
  return "truncated (the PNG ends before its IEND chunk)";
}

// stb 2.27 reads a PNM header's numbers into an int with no overflow check (signed overflow,
// UB: fuzz_image's "P6 16106060050055"). The header is read here first, as stb reads it
// (whitespace, # comments, digits); a number past 65535 is refused, and so is a 16-bit PNM.
// Returns "" or why.
std::string pnm_header_problem(const std::string& b) {
  if (b.size() < 2 || b[0] != 'P' || (b[1] != '5' && b[1] != '6')) return "";
  size_t i = 2;
  for (const char* what : {"width", "height", "maximum value"}) {
    while (i < b.size() && (std::isspace(static_cast<unsigned char>(b[i])) || b[i] == '#')) {
      if (b[i] == '#')
        while (i < b.size() && b[i] != '\n' && b[i] != '\r') ++i;
      else
        ++i;
    }
    long v = 0;
    for (; i < b.size() && std::isdigit(static_cast<unsigned char>(b[i])); ++i)
      if ((v = v * 10 + (b[i] - '0')) > 65535) return std::string("a PNM ") + what + " past 65535";
    // 16-bit PNMs: stb 2.27 converts a 16-bit grey one to RGB with its 8-bit routine, then reads
    // twice the buffer (heap overflow, fuzz_image's sixth run). Photos are not 16-bit PNMs.
    if (what[0] == 'm' && v > 255) return "a 16-bit PNM (maximum value " + std::to_string(v) + "), not read";
  }
  return "";
}

// A PNM (P5, P6) holds its pixels raw: a header alone must not make stb allocate and convert
// what it declares (the fuzzer's 19-byte "P6 15999 1600 863" took 51 s). Returns "" or why.
std::string pnm_problem(const std::string& b, int w, int h, int c) {
  if (b.size() < 2 || b[0] != 'P' || (b[1] != '5' && b[1] != '6')) return "";
  const uint64_t need = static_cast<uint64_t>(w) * h * c;
  if (b.size() < need)
    return "a PNM of " + std::to_string(w) + "×" + std::to_string(h) + " pixels needs " + std::to_string(need) +
           " bytes, the file has " + std::to_string(b.size());
  return "";
}

// A TGA declares its size in a header with no magic, and stb decodes every pixel it declares,
// reading zeros past the data (fuzz_image: a 173-byte RLE TGA of 64×16688 took 11 s under
// ASan, a 1 KB one of 4108×5143 more than 60 s). Raw pixels must be present; an RLE packet
// covers at most 128 pixels. Only for files no other reader claims (stb tries TGA last).
std::string tga_problem(const std::string& b, int w, int h) {
  if (b.size() < 18 || starts_with(b, "\x89PNG", 4) || starts_with(b, "BM", 2) || b[0] == 'P' ||
      static_cast<unsigned char>(b[0]) == 0xFF)
    return "";
  const int type = static_cast<unsigned char>(b[2]), bpp = static_cast<unsigned char>(b[16]);
  const uint64_t px = static_cast<uint64_t>(w) * h;
  uint64_t need = 0;
  if (type == 1 || type == 2 || type == 3) need = 18 + px * std::max(1, bpp / 8);
  else if (type == 9 || type == 10 || type == 11) need = 18 + px / 128;
  if (b.size() < need)
    return "a TGA of " + std::to_string(w) + "×" + std::to_string(h) + " pixels needs at least " + std::to_string(need) +
           " bytes, the file has " + std::to_string(b.size());
  return "";
}

// stb leaves its reason empty on some truncated streams ("not a readable image ()").
std::string stb_why() {
  const char* r = stbi_failure_reason();
  return r && *r ? r : "truncated or corrupt";
}

}  // namespace

ImageFile decode_image_file(const std::string& bytes, const std::string& name, long max_pixels) {
  if (bytes.size() > static_cast<size_t>(INT_MAX)) throw InvalidInput(name + ": image file too large");
  // The formats mien reads: stb's GIF, PSD, HDR and PIC decoders are not exposed to files.
  if (starts_with(bytes, "GIF8", 4) || starts_with(bytes, "8BPS", 4) || starts_with(bytes, "#?RADIANCE", 10) ||
      starts_with(bytes, "#?RGBE", 6) || starts_with(bytes, "\x53\x80\xF6\x34", 4))
    throw InvalidInput(name + ": not a PNG, JPEG, BMP, TGA or PNM image");
  // stb takes a file as JPEG when it starts with FF (any number of them, fill bytes) then D8.
  const size_t fill = bytes.find_first_not_of('\xFF');
  if (fill > 0 && fill != std::string::npos && bytes[fill] == '\xD8')
    for (const std::string& why : {jpeg_huffman_problem(bytes), jpeg_scan_table_problem(bytes)})
      if (!why.empty()) throw InvalidInput(name + ": " + why);
  if (const std::string why = pnm_header_problem(bytes); !why.empty()) throw InvalidInput(name + ": " + why);
  std::string png_fixed;
  try {
    if (starts_with(bytes, "\x89PNG", 4)) png_fixed = without_empty_idat(bytes);
  } catch (const InvalidInput& e) {
    throw InvalidInput(name + ": " + e.what());
  }
  const std::string& in = png_fixed.empty() ? bytes : png_fixed;
  const auto* p = reinterpret_cast<const stbi_uc*>(in.data());
  const int n = static_cast<int>(in.size());
  // The header's size first: stb would allocate what it declares (a 60-byte PNG can say 20000²).
  int w = 0, h = 0, c = 0;
  if (!stbi_info_from_memory(p, n, &w, &h, &c))
    throw InvalidInput(name + ": not a readable image (" + stb_why() + ")");
  if (w <= 0 || h <= 0 || w > kMaxImageSide || h > kMaxImageSide || static_cast<long>(w) * h > max_pixels)
    throw InvalidInput(name + ": image of " + std::to_string(w) + "×" + std::to_string(h) +
                       " pixels is past the limit (" + std::to_string(kMaxImageSide) + " a side, " +
                       std::to_string(max_pixels) + " pixels)");
  if (const std::string why = pnm_problem(in, w, h, c); !why.empty()) throw InvalidInput(name + ": " + why);
  // After the size check (a header alone is refused for its size) and on the chunks stb reads
  // (the dropped empty IDATs carry nothing, whatever their CRC).
  if (!png_fixed.empty())
    if (const std::string why = png_chunk_problem(in); !why.empty()) throw InvalidInput(name + ": " + why);
  if (const std::string why = tga_problem(in, w, h); !why.empty()) throw InvalidInput(name + ": " + why);
  unsigned char* data = stbi_load_from_memory(p, n, &w, &h, &c, 3);
  if (!data) throw InvalidInput(name + ": not a readable image (" + stb_why() + ")");
  ImageFile out;
  out.image.width = w;
  out.image.height = h;
  out.image.rgb.assign(data, data + static_cast<size_t>(w) * h * 3);
  stbi_image_free(data);
  // A phone's sideways photo: shown (and read) the way its EXIF tag says (a JPEG's APP1, a PNG's
  // eXIf; stb ignores both).
  out.orientation = image_orientation(in);
  if (out.orientation != 1) out.image = orient_image(out.image, out.orientation);
  return out;
}

RgbImage decode_image(const std::string& bytes, const std::string& name, long max_pixels) {
  return decode_image_file(bytes, name, max_pixels).image;
}

ImageFile read_image_file(const std::string& path) {
  if (std::filesystem::is_directory(path)) throw InvalidInput(path + ": a folder, not an image file");
  if (!std::filesystem::is_regular_file(path)) throw InvalidInput(path + ": no such image file");
  // read_file: regular files only and a size cap, so a FIFO or /dev/zero is not read for ever.
  return decode_image_file(read_file(path, 1ull << 30), path);
}

RgbImage read_image(const std::string& path) { return read_image_file(path).image; }

std::string encode_jpeg(const RgbImage& image, int quality) {
  if (image.empty()) throw InvalidInput("encode_jpeg: empty image");
  std::string jpg;
  auto sink = [](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), size);
  };
  if (!stbi_write_jpg_to_func(sink, &jpg, image.width, image.height, 3, image.rgb.data(), std::clamp(quality, 1, 100)))
    throw IoError("JPEG encoding failed");
  return jpg;
}

void write_png(const std::string& path, const RgbImage& image) {
  if (image.empty()) throw InvalidInput(path + ": cannot write an empty image");
  std::string png;
  auto sink = [](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), size);
  };
  if (!stbi_write_png_to_func(sink, &png, image.width, image.height, 3, image.rgb.data(), image.width * 3))
    throw IoError(path + ": PNG encoding failed");
  write_file_atomic(path, png);
}

}  // namespace mien
