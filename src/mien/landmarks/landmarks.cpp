// The only translation unit that includes dlib (it is slow to compile and heavy to include).
#include "mien/landmarks/landmarks.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "mien/core/errors.h"
#include "mien/core/paths.h"
#include "mien/io/file.h"

namespace mien {
namespace fs = std::filesystem;

namespace {
constexpr const char* kModel = "shape_predictor_68_face_landmarks.dat";

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// Luma (BT.601) at full size: the detector and the predictor both work on grey.
dlib::array2d<unsigned char> to_grey(const RgbImage& im) {
  dlib::array2d<unsigned char> g(im.height, im.width);
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const std::uint8_t* p = im.at(x, y);
      g[y][x] = static_cast<unsigned char>((77 * p[0] + 150 * p[1] + 29 * p[2] + 128) >> 8);
    }
  return g;
}

// Area-average downscale by an integer factor f (cheap, no aliasing for HOG).
dlib::array2d<unsigned char> downscale(const dlib::array2d<unsigned char>& g, int f) {
  const long h = g.nr() / f, w = g.nc() / f;
  dlib::array2d<unsigned char> s(h, w);
  const int n = f * f;
  for (long y = 0; y < h; ++y)
    for (long x = 0; x < w; ++x) {
      int sum = 0;
      for (int dy = 0; dy < f; ++dy)
        for (int dx = 0; dx < f; ++dx) sum += g[y * f + dy][x * f + dx];
      s[y][x] = static_cast<unsigned char>((sum + n / 2) / n);
    }
  return s;
}

FaceLandmarks shape_to_landmarks(const dlib::full_object_detection& d) {
  FaceLandmarks out;
  for (int i = 0; i < 68; ++i) out.points.row(i) << d.part(i).x(), d.part(i).y();
  const dlib::rectangle r = d.get_rect();
  out.box = Eigen::AlignedBox2d(Eigen::Vector2d(r.left(), r.top()), Eigen::Vector2d(r.right(), r.bottom()));
  return out;
}
}  // namespace

std::string find_landmark_model() {
  if (const char* env = std::getenv("MIEN_DLIB_MODEL"); env && *env) {
    if (fs::is_regular_file(env)) return env;
    throw IoError(std::string("MIEN_DLIB_MODEL=") + env + ": no such file");
  }
  const std::vector<fs::path> dirs = {fs::path(default_data_dir()) / "dlib", fs::path(default_data_dir()),
                                      "/usr/share/dlib", "/usr/local/share/dlib"};
  for (const fs::path& d : dirs)
    if (fs::is_regular_file(d / kModel)) return (d / kModel).string();
  // Some packagings ship it bz2-compressed: decompress once into the user folder.
  const fs::path cached = fs::path(user_data_dir()) / kModel;
  if (fs::is_regular_file(cached)) return cached.string();
  for (const fs::path& d : dirs) {
    const fs::path bz = d / (std::string(kModel) + ".bz2");
    if (!fs::is_regular_file(bz)) continue;
    fs::create_directories(cached.parent_path());
    const std::string tmp = cached.string() + ".tmp";
    const std::string cmd = "bzip2 -dc '" + bz.string() + "' > '" + tmp + "'";
    if (std::system(cmd.c_str()) != 0) throw IoError(bz.string() + ": could not decompress (is bzip2 installed?)");
    fs::rename(tmp, cached);
    return cached.string();
  }
  throw IoError(std::string(kModel) +
                " not found (looked in $MIEN_DLIB_MODEL, DATA/dlib, /usr/share/dlib): install it with "
                "`sudo apt-get install libdlib-data` or download dlib.net/files/" + kModel +
                ".bz2, decompress it and set MIEN_DLIB_MODEL to its path");
}

struct LandmarkDetector::Impl {
  dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  dlib::shape_predictor predictor;
};

LandmarkDetector::LandmarkDetector(const std::string& model_path) : impl_(std::make_unique<Impl>()) {
  const std::string path = model_path.empty() ? find_landmark_model() : model_path;
  try {
    dlib::deserialize(path) >> impl_->predictor;
  } catch (const std::exception& e) {
    throw IoError(path + ": not a dlib shape predictor (" + e.what() + ")");
  }
  if (impl_->predictor.num_parts() != 68)
    throw IoError(path + ": a shape predictor of " + std::to_string(impl_->predictor.num_parts()) +
                  " points, 68 expected");
}

LandmarkDetector::~LandmarkDetector() = default;

std::optional<FaceLandmarks> LandmarkDetector::detect(const RgbImage& image, double detect_pixels) const {
  if (image.empty()) throw InvalidInput("detect: empty image");
  auto t0 = std::chrono::steady_clock::now();
  const dlib::array2d<unsigned char> grey = to_grey(image);
  timings_.convert_ms = ms_since(t0);

  t0 = std::chrono::steady_clock::now();
  const double area = static_cast<double>(image.width) * image.height;
  const int f = detect_pixels > 0 ? std::max(1, static_cast<int>(std::ceil(std::sqrt(area / detect_pixels)))) : 1;
  std::vector<dlib::rectangle> faces;
  if (f == 1) {
    faces = impl_->detector(grey, 0);
  } else {
    faces = impl_->detector(downscale(grey, f), 0);
    for (dlib::rectangle& r : faces)  // back to full-size pixels
      r = dlib::rectangle(r.left() * f, r.top() * f, (r.right() + 1) * f - 1, (r.bottom() + 1) * f - 1);
  }
  timings_.detect_ms = ms_since(t0);
  if (faces.empty()) {
    timings_.landmarks_ms = 0;
    return std::nullopt;
  }
  const auto largest = std::max_element(faces.begin(), faces.end(),
                                        [](const dlib::rectangle& a, const dlib::rectangle& b) { return a.area() < b.area(); });
  t0 = std::chrono::steady_clock::now();
  FaceLandmarks out = shape_to_landmarks(impl_->predictor(grey, *largest));
  timings_.landmarks_ms = ms_since(t0);
  out.faces_found = static_cast<int>(faces.size());
  return out;
}

FaceLandmarks LandmarkDetector::landmarks_in_box(const RgbImage& image, const Eigen::AlignedBox2d& box) const {
  if (image.empty()) throw InvalidInput("landmarks_in_box: empty image");
  const dlib::array2d<unsigned char> grey = to_grey(image);
  const dlib::rectangle r(std::lround(box.min().x()), std::lround(box.min().y()), std::lround(box.max().x()),
                          std::lround(box.max().y()));
  FaceLandmarks out = shape_to_landmarks(impl_->predictor(grey, r));
  out.faces_found = 1;
  return out;
}

}  // namespace mien
