#pragma once
// The EXIF Orientation tag of a JPEG (APP1) or a PNG (eXIf) and the turn it asks for. A phone
// stores a photo as its sensor saw it and tags how to show it; stb ignores the tag, so a sideways
// photo read as stored finds no face. No dlib, no stb here: the parser is fuzzed on its own (fuzz_exif).
#include <string>

#include "mien/core/image.h"

namespace mien {

/// Returns the EXIF Orientation (1–8, TIFF tag 0x0112) of a JPEG's bytes, 1 when there is none:
/// not a JPEG, no Exif APP1 segment before the first scan, no such tag in IFD0, a value out of
/// 1–8, or a segment or offset past the data (ignored, not an error: the pixels are still good).
int jpeg_orientation(const std::string& bytes);

/// Returns the EXIF Orientation (1–8) of a PNG's bytes, 1 when there is none: the first eXIf
/// chunk (the PNG 1.5 extension, in PNG's third edition; its data a TIFF block, "Exif\0\0"
/// before it accepted as some writers put it) before IEND, its IFD0's tag 0x0112 as in a JPEG.
/// Not a PNG, a chunk past the data, a bad block or value: 1 (ignored, as for a JPEG).
int png_orientation(const std::string& bytes);

/// Returns the EXIF Orientation of an image file's bytes: a PNG's (png_orientation), else a
/// JPEG's (jpeg_orientation); 1 for any other file.
int image_orientation(const std::string& bytes);

/// Returns the image as it is shown under EXIF orientation `orientation` (1–8; 5–8 swap width
/// and height): the stored pixel (x, y) of a W×H image goes to 2: (W−1−x, y), 3: (W−1−x, H−1−y),
/// 4: (x, H−1−y), 5: (y, x), 6: (H−1−y, x) (turned 90° clockwise), 7: (H−1−y, W−1−x),
/// 8: (y, W−1−x) (90° anticlockwise). Throws InvalidInput for another value.
RgbImage orient_image(const RgbImage& stored, int orientation);

/// Where the stored pixel (x, y) of a W×H image lies in the image as shown under EXIF orientation
/// `orientation` (the maps of orient_image; 1, or a value out of 1–8: where it was). The one
/// definition of these maps: orient_image moves pixels by it, the detector its turns' points.
struct PixelPoint {
  double x = 0, y = 0;
};
inline PixelPoint oriented_point(PixelPoint p, double W, double H, int orientation) {
  switch (orientation) {
    case 2: return {W - 1 - p.x, p.y};
    case 3: return {W - 1 - p.x, H - 1 - p.y};
    case 4: return {p.x, H - 1 - p.y};
    case 5: return {p.y, p.x};
    case 6: return {H - 1 - p.y, p.x};
    case 7: return {H - 1 - p.y, W - 1 - p.x};
    case 8: return {p.y, W - 1 - p.x};
    default: return p;
  }
}
/// The orientation that undoes `orientation` (applied to the image as shown): 6 and 8 swap, the
/// others undo themselves.
inline int inverse_orientation(int orientation) { return orientation == 6 ? 8 : orientation == 8 ? 6 : orientation; }
/// The orientation of a clockwise turn by k quarters, k in 0–3 (90°: 6, 180°: 3, 270°: 8).
inline int quarter_turn_orientation(int k) {
  static constexpr int kOrientation[4] = {1, 6, 3, 8};
  return kOrientation[((k % 4) + 4) % 4];
}

/// Returns the image turned clockwise by `quarter_turns` × 90° (any integer; 1 is orientation 6).
RgbImage turn_image(const RgbImage& image, int quarter_turns);

/// Returns `jpeg` with an Exif APP1 segment holding Orientation = `orientation` inserted after
/// its SOI marker (`big_endian`: Motorola byte order, else Intel): for tests and fuzz seeds,
/// which need phone-like files. Throws InvalidInput when `jpeg` does not start with SOI.
std::string jpeg_with_orientation(const std::string& jpeg, int orientation, bool big_endian = false);

/// Returns `png` with an eXIf chunk holding Orientation = `orientation` inserted after its IHDR
/// chunk (its CRC right): for tests and fuzz seeds. Throws InvalidInput when `png` does not
/// start with the PNG signature and an IHDR chunk.
std::string png_with_orientation(const std::string& png, int orientation, bool big_endian = false);

}  // namespace mien
