#include "image_compare.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cstdlib>
#include <memory>
#include <string>

#include "mien/core/errors.h"
#include "mien/io/file.h"

namespace mien::studio {

void write_png(const std::string& path, int w, int h, const std::vector<unsigned char>& rgba) {
  std::string png;
  auto sink = [](void* ctx, void* data, int size) { static_cast<std::string*>(ctx)->append(static_cast<char*>(data), size); };
  if (!stbi_write_png_to_func(sink, &png, w, h, 4, rgba.data(), w * 4) || png.empty())
    throw IoError(path + ": PNG encoding failed");
  write_file_atomic(path, png);
}

ImageDiff compare_png(const std::string& a, const std::string& b, int x, int y, int w, int h, int threshold) {
  int wa, ha, ca, wb, hb, cb;
  auto free_img = [](unsigned char* p) { stbi_image_free(p); };
  std::unique_ptr<unsigned char, decltype(free_img)> A(stbi_load(a.c_str(), &wa, &ha, &ca, 3), free_img);
  if (!A) throw IoError(a + ": cannot read PNG");
  std::unique_ptr<unsigned char, decltype(free_img)> B(stbi_load(b.c_str(), &wb, &hb, &cb, 3), free_img);
  if (!B) throw IoError(b + ": cannot read PNG");
  if (wa != wb || ha != hb)
    throw InvalidInput(a + " is " + std::to_string(wa) + "x" + std::to_string(ha) + ", " + b + " is " +
                       std::to_string(wb) + "x" + std::to_string(hb));
  if (w <= 0 || h <= 0) x = 0, y = 0, w = wa, h = ha;
  const int x0 = std::clamp(x, 0, wa), y0 = std::clamp(y, 0, ha);
  const int x1 = std::clamp(x + w, 0, wa), y1 = std::clamp(y + h, 0, ha);
  ImageDiff d;
  double sum = 0;
  for (int r = y0; r < y1; ++r)
    for (int c = x0; c < x1; ++c) {
      int m = 0;
      for (int k = 0; k < 3; ++k) {
        const int diff = std::abs(int(A.get()[(r * wa + c) * 3 + k]) - int(B.get()[(r * wa + c) * 3 + k]));
        m = std::max(m, diff);
        sum += diff;
      }
      d.max_abs = std::max(d.max_abs, m);
      d.changed += m > threshold;
      ++d.pixels;
    }
  d.mean_abs = d.pixels ? sum / (3.0 * d.pixels) : 0;
  return d;
}

}  // namespace mien::studio
