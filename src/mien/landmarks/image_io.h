#pragma once
// Image files (PNG, JPEG, BMP, TGA, PNM through stb): read, decoded from bytes, written as PNG.
// Separate from landmarks.cpp (dlib), so the decoder can be fuzzed on its own (tests/fuzz).
#include <string>

#include "mien/core/image.h"

namespace mien {

/// The largest image decoded: a side of 32768 pixels and 2²⁷ pixels (134 MP, 400 MB of RGB).
/// A header declaring more is refused before anything is allocated.
constexpr int kMaxImageSide = 32768;
constexpr long kMaxImagePixels = 1L << 27;

/// An image as it is shown, and the EXIF orientation (1–8, exif.h) that turned it there from
/// the pixels as stored (1: none, or neither a JPEG nor a PNG).
struct ImageFile {
  RgbImage image;
  int orientation = 1;
};

/// Decodes an image file's bytes as RGB, upright: a JPEG's or PNG's EXIF Orientation is applied, so
/// every pixel coordinate downstream is in the image as a viewer shows it. `name` is for
/// messages. Throws InvalidInput naming it when the bytes are not a readable image, declare a
/// size past the limits above (`max_pixels`: a smaller cap, as the fuzzer uses) or more pixels
/// than a raw PNM or TGA file holds.
ImageFile decode_image_file(const std::string& bytes, const std::string& name, long max_pixels = kMaxImagePixels);
RgbImage decode_image(const std::string& bytes, const std::string& name, long max_pixels = kMaxImagePixels);

/// Reads a PNG, JPEG, BMP, TGA or PNM file as RGB, upright (decode_image_file). Throws
/// InvalidInput naming the file when it is missing or not a readable image.
ImageFile read_image_file(const std::string& path);
RgbImage read_image(const std::string& path);

/// Returns `image` encoded as a baseline JPEG (quality 1–100, stb's encoder).
std::string encode_jpeg(const RgbImage& image, int quality = 90);

/// Writes `image` as a PNG, atomically. Throws IoError on failure.
void write_png(const std::string& path, const RgbImage& image);

}  // namespace mien
