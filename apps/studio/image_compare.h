#pragma once
// PNG screenshots: write one, and compare two inside a rectangle (for the end-to-end tests).
#include <string>
#include <vector>

namespace mien::studio {

/// Writes an RGBA8 image (w×h, rows top to bottom) as PNG, atomically. Throws IoError on failure.
void write_png(const std::string& path, int w, int h, const std::vector<unsigned char>& rgba);

/// How two images differ inside a region.
struct ImageDiff {
  long pixels = 0;          ///< pixels compared.
  long changed = 0;         ///< pixels whose largest channel difference exceeds the threshold.
  double mean_abs = 0;      ///< mean absolute channel difference (0..255) over the region.
  int max_abs = 0;          ///< largest channel difference.
  double changed_fraction() const { return pixels ? double(changed) / pixels : 0; }
};

/// Compares PNGs a and b (same size) inside x,y,w,h (pixels, clipped to the image; w or h ≤ 0
/// means the whole image). A pixel counts as changed when a channel differs by > threshold.
/// Throws IoError if a file cannot be read, InvalidInput if the sizes differ.
ImageDiff compare_png(const std::string& a, const std::string& b, int x, int y, int w, int h, int threshold = 8);

}  // namespace mien::studio
