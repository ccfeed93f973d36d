#include "mien/landmarks/image_io.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <climits>
#include <filesystem>

#include "mien/core/errors.h"
#include "mien/io/file.h"

namespace mien {

RgbImage decode_image(const std::string& bytes, const std::string& name) {
  if (bytes.size() > static_cast<size_t>(INT_MAX)) throw InvalidInput(name + ": image file too large");
  const auto* p = reinterpret_cast<const stbi_uc*>(bytes.data());
  const int n = static_cast<int>(bytes.size());
  // The header's size first: stb would allocate what it declares (a 60-byte PNG can say 20000²).
  int w = 0, h = 0, c = 0;
  if (!stbi_info_from_memory(p, n, &w, &h, &c))
    throw InvalidInput(name + ": not a readable image (" + stbi_failure_reason() + ")");
  if (w <= 0 || h <= 0 || w > kMaxImageSide || h > kMaxImageSide || static_cast<long>(w) * h > kMaxImagePixels)
    throw InvalidInput(name + ": image of " + std::to_string(w) + "×" + std::to_string(h) +
                       " pixels is past the limit (" + std::to_string(kMaxImageSide) + " a side, " +
                       std::to_string(kMaxImagePixels) + " pixels)");
  unsigned char* data = stbi_load_from_memory(p, n, &w, &h, &c, 3);
  if (!data) throw InvalidInput(name + ": not a readable image (" + stbi_failure_reason() + ")");
  RgbImage im;
  im.width = w;
  im.height = h;
  im.rgb.assign(data, data + static_cast<size_t>(w) * h * 3);
  stbi_image_free(data);
  return im;
}

RgbImage read_image(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) throw InvalidInput(path + ": no such image file");
  // read_file: regular files only and a size cap, so a FIFO or /dev/zero is not read for ever.
  return decode_image(read_file(path, 1ull << 30), path);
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
