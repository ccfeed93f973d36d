// The only translation unit that includes dlib (it is slow to compile and heavy to include).
#include "mien/landmarks/landmarks.h"
#include "mien/landmarks/hog_scan.h"

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "mien/core/errors.h"
#include "mien/core/paths.h"
#include "mien/image/sample.h"
#include "mien/io/file.h"
#include "mien/landmarks/exif.h"

namespace mien {
namespace fs = std::filesystem;

namespace {
constexpr const char* kModel = "shape_predictor_68_face_landmarks.dat";

// The calling thread's CPU time, in ms.
double cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}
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

// A grey image as sample.h reads one.
auto grey_at(const dlib::array2d<unsigned char>& g) {
  return [&g](long x, long y) { return g[y][x]; };
}

// Area-average downscale by an integer factor f (cheap, no aliasing for HOG).
dlib::array2d<unsigned char> downscale(const dlib::array2d<unsigned char>& g, int f) {
  dlib::array2d<unsigned char> s(g.nr() / f, g.nc() / f);
  for (long y = 0; y < s.nr(); ++y)
    for (long x = 0; x < s.nc(); ++x) s[y][x] = rounded_mean(block_sum(grey_at(g), x, y, f), f * f);
  return s;
}

// A point of a W×H image in the image turned clockwise by k quarter turns (exif.h's maps), and back.
Eigen::Vector2d turn_point(const Eigen::Vector2d& p, int k, long W, long H) {
  const PixelPoint q = oriented_point({p.x(), p.y()}, W, H, quarter_turn_orientation(k));
  return {q.x, q.y};
}
Eigen::Vector2d unturn_point(const Eigen::Vector2d& q, int k, long W, long H) {  // W×H: the image before the turn
  const bool swap = k % 2 != 0;
  const PixelPoint p = oriented_point({q.x(), q.y()}, swap ? H : W, swap ? W : H, inverse_orientation(quarter_turn_orientation(k)));
  return {p.x, p.y};
}
dlib::array2d<unsigned char> turned(const dlib::array2d<unsigned char>& g, int k) {
  const long H = g.nr(), W = g.nc();
  dlib::array2d<unsigned char> out(k % 2 ? W : H, k % 2 ? H : W);
  for (long y = 0; y < H; ++y)
    for (long x = 0; x < W; ++x) {
      const Eigen::Vector2d q = turn_point(Eigen::Vector2d(x, y), k, W, H);
      out[static_cast<long>(q.y())][static_cast<long>(q.x())] = g[y][x];
    }
  return out;
}
// A box's pixels through a point map (a quarter turn keeps a box a box).
template <class Map>
dlib::rectangle mapped(const dlib::rectangle& r, Map map) {
  const Eigen::Vector2d a = map(Eigen::Vector2d(r.left(), r.top())), b = map(Eigen::Vector2d(r.right(), r.bottom()));
  return dlib::rectangle(std::lround(std::min(a.x(), b.x())), std::lround(std::min(a.y(), b.y())),
                         std::lround(std::max(a.x(), b.x())), std::lround(std::max(a.y(), b.y())));
}

// A box in pixels as dlib's rectangle, its corners rounded.
dlib::rectangle rounded_rect(const Eigen::AlignedBox2d& b) {
  return dlib::rectangle(std::lround(b.min().x()), std::lround(b.min().y()), std::lround(b.max().x()), std::lround(b.max().y()));
}

FaceLandmarks shape_to_landmarks(const dlib::full_object_detection& d) {
  FaceLandmarks out;
  for (int i = 0; i < 68; ++i) out.points.row(i) << d.part(i).x(), d.part(i).y();
  const dlib::rectangle r = d.get_rect();
  out.box = Eigen::AlignedBox2d(Eigen::Vector2d(r.left(), r.top()), Eigen::Vector2d(r.right(), r.bottom()));
  return out;
}
// dlib's HOG window is 80 px and its smallest box about 72 px across (of the image it scans): a
// smaller face is still found, but in a box of that size, too large for it, and the predictor,
// starting from a mean face that large, misplaces the jaw and mouth by 10–15 px (a 128-px render
// whose face is a 52-px box: docs/PHOTO.md, Session 11, second round). A box under kSmallBox (the
// smallest only: a larger one has a pyramid level below it that fits a smaller face) is found
// again at twice the scan's resolution around it, and taken when under kSmallerBox of the first:
// the face was smaller than the box. One about as large is left alone: dlib's boxes
// come in steps of its pyramid's 6/5 and a grid of 8 of its levels' pixels, and a box moved by
// that alone moves the points by a pixel or two and no nearer the truth (on the real photos at
// 1920 px, sample1's jawLeft 0.17 → 0.37, its mirror image's reading 4× further off).
constexpr double kSmallBox = 80, kSmallerBox = 0.85;

// A region of `grey` resampled: w×h of its pixels from `origin` (outside it: the edge pixel),
// area-averaged by d, then bilinear by `up` (pixel centres kept: a resampled pixel q samples the
// averaged copy at (q + ½) / up − ½). `back` maps a resampled point to grey's pixels.
struct Resampled {
  dlib::array2d<unsigned char> image;
  Eigen::Vector2d origin;
  int d = 1;
  double up = 1;
  Eigen::Vector2d back(const Eigen::Vector2d& q) const {  // the averaged pixel a centres on origin + d a + (d − 1) / 2
    return origin + d * ((q + Eigen::Vector2d::Constant(0.5)) / up - Eigen::Vector2d::Constant(0.5)) + Eigen::Vector2d::Constant((d - 1) / 2.0);
  }
  Eigen::Vector2d to(const Eigen::Vector2d& p) const {  // back's inverse
    return ((p - origin - Eigen::Vector2d::Constant((d - 1) / 2.0)) / d + Eigen::Vector2d::Constant(0.5)) * up - Eigen::Vector2d::Constant(0.5);
  }
};
Resampled resampled(const dlib::array2d<unsigned char>& grey, const Eigen::Vector2d& origin, long w, long h, int d, double up) {
  const long aw = (w + d - 1) / d, ah = (h + d - 1) / d, nr = grey.nr(), nc = grey.nc();
  const long ox = static_cast<long>(origin.x()), oy = static_cast<long>(origin.y());
  auto region = [&](long x, long y) { return grey[std::clamp(oy + y, 0L, nr - 1)][std::clamp(ox + x, 0L, nc - 1)]; };
  Resampled out{dlib::array2d<unsigned char>(static_cast<long>(std::ceil(ah * up)), static_cast<long>(std::ceil(aw * up))), origin, d, up};
  if (d == 1 && up == 1) {  // a copy (the scan at twice of a 1-MP image: grey itself), what bilinear would give
    for (long y = 0; y < ah; ++y)
      for (long x = 0; x < aw; ++x) out.image[y][x] = region(x, y);
    return out;
  }
  std::vector<double> A(static_cast<size_t>(aw * ah));
  for (long y = 0; y < ah; ++y)
    for (long x = 0; x < aw; ++x) A[static_cast<size_t>(y * aw + x)] = static_cast<double>(block_sum(region, x, y, d)) / (d * d);
  auto averaged = [&](long x, long y) { return A[static_cast<size_t>(y * aw + x)]; };
  for (long y = 0; y < out.image.nr(); ++y)
    for (long x = 0; x < out.image.nc(); ++x) {
      const double v = bilinear(averaged, aw, ah, (x + 0.5) / up - 0.5, (y + 0.5) / up - 0.5);
      out.image[y][x] = static_cast<unsigned char>(std::lround(std::clamp(v, 0.0, 255.0)));
    }
  return out;
}
// Twice the resolution of a scan `f` times coarser than grey (f may be ½: a scan of grey upsampled
// twice): area-averaged by ⌊f / 2⌋ (at least 1), then bilinear by what is left.
int twice_average(double f) { return std::max(1, static_cast<int>(std::floor(f / 2))); }

// A face's reading: its landmarks, and the crop they were read on (none: on grey itself), so
// that the face can be read again in another box the same way (detect's second box).
struct Reading {
  FaceLandmarks landmarks;
  std::optional<Resampled> crop;
};

// The predictor's landmarks in `box` (pixels of `grey`), read on `crop` when there is one (the
// box mapped into it, the points mapped back), else on `grey`.
FaceLandmarks read_in(const dlib::shape_predictor& predictor, const dlib::array2d<unsigned char>& grey,
                      const std::optional<Resampled>& crop, const Eigen::AlignedBox2d& box) {
  if (!crop) return shape_to_landmarks(predictor(grey, rounded_rect(box)));
  FaceLandmarks out = shape_to_landmarks(predictor(crop->image, rounded_rect(Eigen::AlignedBox2d(crop->to(box.min()), crop->to(box.max())))));
  for (int i = 0; i < 68; ++i) out.points.row(i) = crop->back(out.points.row(i).transpose()).transpose();
  out.box = Eigen::AlignedBox2d(crop->back(out.box.min()), crop->back(out.box.max()));
  return out;
}

// Returns the landmarks of the face in `rect` (pixels of `grey`, found on a scan `f` times coarser)
// with its box found again on a crop three boxes wide around it at twice the scan's resolution
// (`grey` upsampled at f ≤ 1; for f ≥ 3 area-averaged by ⌊f / 2⌋, then bilinear: the crop stays
// under 3 × 2 × kSmallBox px, one small scan; two boxes wide read the 128-px glasses render at
// 0.76 mm, not 0.50, and moved a real photo, sample6); the predictor runs on the crop, its points
// mapped back to `grey`. No face found there near the box's centre, or none under kSmallerBox of
// `rect`: nothing.
std::optional<Reading> small_face_landmarks(dlib::frontal_face_detector& detector, const dlib::shape_predictor& predictor,
                                            const dlib::array2d<unsigned char>& grey, const dlib::rectangle& rect, double f) {
  const int d = twice_average(f);
  const double side = std::max(rect.width(), rect.height());
  const Eigen::Vector2d c(0.5 * (rect.left() + rect.right()), 0.5 * (rect.top() + rect.bottom()));
  const long na = static_cast<long>(std::ceil(3 * side / d)) * d;
  Resampled crop = resampled(grey, (c - Eigen::Vector2d::Constant(1.5 * side)).array().round().matrix(), na, na, d, 2.0 / f * d);
  const double scale = crop.up / d;  // crop pixels per grey pixel
  const Eigen::Vector2d centre = crop.to(c);
  double best = 0.5 * side * scale;
  std::optional<dlib::rectangle> box;
  for (const dlib::rectangle& r : hog_boxes(detector, crop.image)) {
    const double dist = (Eigen::Vector2d(0.5 * (r.left() + r.right()), 0.5 * (r.top() + r.bottom())) - centre).norm();
    if (dist < best) best = dist, box = r;
  }
  if (!box || std::max(box->width(), box->height()) >= kSmallerBox * side * scale) return std::nullopt;
  Reading out{{}, std::move(crop)};
  const Eigen::AlignedBox2d b(Eigen::Vector2d(box->left(), box->top()), Eigen::Vector2d(box->right(), box->bottom()));
  out.landmarks = read_in(predictor, grey, out.crop, Eigen::AlignedBox2d(out.crop->back(b.min()), out.crop->back(b.max())));
  return out;
}

// The landmarks of the face in `box` (pixels of `grey`, scanned `f` times coarser): a box under
// kSmallBox of the scan is found again (small_face_landmarks) when that finds a smaller one; else
// the predictor's in the box. Its `box` is the one the points were read in.
Reading read_face_in_box(dlib::frontal_face_detector& detector, const dlib::shape_predictor& predictor,
                         const dlib::array2d<unsigned char>& grey, const dlib::rectangle& box, double f) {
  if (std::max(box.width(), box.height()) < kSmallBox * f)
    if (std::optional<Reading> small = small_face_landmarks(detector, predictor, grey, box, f)) return std::move(*small);
  return {shape_to_landmarks(predictor(grey, box)), std::nullopt};
}

// dlib's shape predictor starts from an upright mean face in the box and does not turn far
// from it: on a head rolled 30° its chin and lips land beside the truth (6 px on a 512-px
// render), which the fit reads as jawRight / jawLeft. From this roll of the eye line on, the
// face is turned upright about its landmarks' centre and the predictor run again there; the two
// answers are blended (smoothly) up to kUprightDeg[1], where the upright one is taken alone, so
// the landmarks do not jump with the roll (a photo and its mirror image agree).
constexpr double kUprightDeg[2] = {10, 20};
// A detection confidence (dlib's HOG score, 0 at its threshold) from which the face found as
// given is not questioned, and the margin by which a turned face must outscore a weaker one.
// Measured on the 35 real faces here (docs/PHOTO.md, Session 10): upright they score 0.16–3.12
// (two under 0.5: terminator_crop 0.16, sean_guru2_crop 0.33); the false faces dlib finds in
// them turned score 0.01–0.21 (five franck frames upside down), and 1.12 in one group photo.
constexpr double kSureFace = 0.5, kTurnMargin = 0.3;
// The score from which a box of detect's scan at twice the resolution is a near miss, looked at
// again at four times the resolution in a larger image, and how many of them at most (the best).
constexpr double kNearFace = -1.5;
constexpr size_t kNearRegions = 2;

// Returns the landmarks `first` found on `grey` in `rect`, or, when their eye line (36 → 45) is
// rolled past kUprightDeg[0], those found on the face turned upright (a crop around it, turned
// about the landmarks' centre, bilinear; the face box found again there by `detector`), turned
// back into the image (blended, above). No face found upright: `first`.
FaceLandmarks upright_landmarks(dlib::frontal_face_detector& detector, const dlib::shape_predictor& predictor,
                                const dlib::array2d<unsigned char>& grey, const dlib::rectangle& rect, FaceLandmarks first) {
  const Eigen::Vector2d eyes = (first.points.row(45) - first.points.row(36)).transpose();
  const double a = std::atan2(eyes.y(), eyes.x());
  const double t = std::clamp((std::abs(a) * 180 / M_PI - kUprightDeg[0]) / (kUprightDeg[1] - kUprightDeg[0]), 0.0, 1.0);
  if (!(t > 0)) return first;
  const Eigen::Vector2d c = first.points.colwise().mean().transpose();
  const Eigen::Rotation2Dd turn(a);  // upright → image, about c
  const double half = 0.5 * std::max(rect.width(), rect.height());
  const long nr = grey.nr(), nc = grey.nc();
  // The crop sampled `pitch` times finer than grey: its pixel (x, y) is grey's turn (origin + (x, y) / pitch − c) + c.
  long n = 0;
  double pitch = 1;
  Eigen::Vector2d origin;
  dlib::array2d<unsigned char> up;
  dlib::rectangle box;
  double best = 1e300;
  // A face under the HOG window (found by detect's finer scan: a box of 26–52 px) is not found
  // again on a crop at grey's pitch: it is looked for once more on one sampled twice as finely.
  for (const double p : {1.0, 2.0}) {
    if (p > 1 && (best != 1e300 || 2 * half >= kSmallBox)) break;
    pitch = p;
    n = static_cast<long>(std::ceil(4 * half * pitch)) | 1;  // the crop: n×n, c at its centre
    origin = c - Eigen::Vector2d::Constant((n - 1) / (2 * pitch));
    up.set_size(n, n);
    for (long y = 0; y < n; ++y)
      for (long x = 0; x < n; ++x) {
        const Eigen::Vector2d q = turn * (origin + Eigen::Vector2d(x, y) / pitch - c) + c;
        const double v = bilinear(grey_at(grey), nc, nr, q.x(), q.y());
        up[y][x] = static_cast<unsigned char>(std::lround(std::clamp(v, 0.0, 255.0)));
      }
    // The box: the detector's on the upright crop (nearest the centre). None there: the first
    // landmarks stand (the old box turned upright was tried: a photo and its mirror image then
    // disagreed by 3–4° of roll).
    const Eigen::Vector2d b =
        pitch * (turn.inverse() * (Eigen::Vector2d(0.5 * (rect.left() + rect.right()), 0.5 * (rect.top() + rect.bottom())) - c) + c - origin);
    box = dlib::rectangle(std::lround(b.x() - 0.5 * pitch * rect.width()), std::lround(b.y() - 0.5 * pitch * rect.height()),
                          std::lround(b.x() + 0.5 * pitch * rect.width()), std::lround(b.y() + 0.5 * pitch * rect.height()));
    // Found on a copy of the crop area-averaged to at most 480 px across (the face half of it,
    // over the HOG window's 80 px): a rolled face costs one small scan more, not a large one.
    const int f = std::max(1, static_cast<int>(std::ceil(n / 480.0)));
    std::vector<dlib::rectangle> found = f == 1 ? hog_boxes(detector, up) : hog_boxes(detector, downscale(up, f));
    for (dlib::rectangle& r : found) r = dlib::rectangle(r.left() * f, r.top() * f, (r.right() + 1) * f - 1, (r.bottom() + 1) * f - 1);
    for (const dlib::rectangle& r : found) {
      const double d = (Eigen::Vector2d(0.5 * (r.left() + r.right()), 0.5 * (r.top() + r.bottom())) - b).norm();
      if (d < half * pitch && d < best) best = d, box = r;
    }
  }
  if (best == 1e300) return first;
  const int f = std::max(1, static_cast<int>(std::ceil(n / 480.0)));
  // A small face is found in too large a box upright as well (small_face_landmarks).
  FaceLandmarks out = read_face_in_box(detector, predictor, up, box, f).landmarks;
  const double blend = t * t * (3 - 2 * t);
  for (int i = 0; i < 68; ++i)
    out.points.row(i) = (1 - blend) * first.points.row(i) +
                        blend * (turn * (out.points.row(i).transpose() / pitch + origin - c) + c).transpose();
  out.box = first.box;
  return out;
}

}  // namespace

std::string find_landmark_model() {
  if (const char* env = std::getenv("MIEN_DLIB_MODEL"); env && *env) {
    if (fs::is_regular_file(env)) return env;
    // Missing: how to get the model too, as the other misses say (Session 21's closure audit).
    throw IoError(std::string("MIEN_DLIB_MODEL=") + env +
                  (fs::is_directory(env) ? ": a folder, not the model file " + std::string(kModel)
                                         : ": no such file (" + std::string(kModel) +
                                               ": `sudo apt-get install libdlib-data` puts it in /usr/share/dlib, "
                                               "found there once MIEN_DLIB_MODEL is unset)"));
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

// The detector held to its pyramid's first `levels` levels (scales 1, 5/6, 25/36: boxes of about
// 72, 86 and 104 px; its window is 80). The scan at twice the resolution (detect's finer_scan)
// looks only for faces the scan at upsample 0 could not find, under ~52 px of it, so under
// ~104 px of the finer one; the levels below would look again for faces the first scan looked for, at half its cost again.
dlib::frontal_face_detector first_levels(const dlib::frontal_face_detector& d, unsigned long levels) {
  dlib::frontal_face_detector::image_scanner_type scanner;
  scanner.copy_configuration(d.get_scanner());
  scanner.set_max_pyramid_levels(levels);
  std::vector<dlib::frontal_face_detector::feature_vector_type> w;
  for (unsigned long i = 0; i < d.num_detectors(); ++i) w.push_back(d.get_w(i));
  return dlib::frontal_face_detector(scanner, d.get_overlap_tester(), w);
}

struct LandmarkDetector::Impl {
  dlib::frontal_face_detector detector = dlib::get_frontal_face_detector();
  dlib::frontal_face_detector finer = first_levels(detector, 3);
  dlib::shape_predictor predictor;
};

LandmarkDetector::LandmarkDetector(const std::string& model_path) : impl_(std::make_unique<Impl>()) {
  const std::string path = model_path.empty() ? find_landmark_model() : model_path;
  // A path that is not there is not "not a shape predictor": say so, and how to get one.
  // A folder given for the file (`--model /usr/share/dlib`) is said to be one, not "no such file".
  if (fs::is_directory(path))
    throw IoError(path + ": a folder, not a shape predictor file (give the file itself, e.g. " + path + "/" + kModel + ")");
  if (!fs::is_regular_file(path))
    throw IoError(path + ": no such file (" + kModel + ": `sudo apt-get install libdlib-data` puts it in /usr/share/dlib)");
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

std::optional<FaceLandmarks> LandmarkDetector::detect(const RgbImage& image, double detect_pixels, bool turns, bool finer_scan) const {
  if (image.empty()) throw InvalidInput("detect: empty image");
  auto t0 = std::chrono::steady_clock::now();
  const dlib::array2d<unsigned char> grey = to_grey(image);
  timings_.convert_ms = ms_since(t0);

  t0 = std::chrono::steady_clock::now();
  const double area = static_cast<double>(image.width) * image.height;
  const int f = detect_pixels > 0 ? std::max(1, static_cast<int>(std::ceil(std::sqrt(area / detect_pixels)))) : 1;
  dlib::array2d<unsigned char> small_copy;
  if (f > 1) small_copy = downscale(grey, f);
  const dlib::array2d<unsigned char>& small = f == 1 ? grey : small_copy;
  auto scan = [&](const dlib::array2d<unsigned char>& img, dlib::frontal_face_detector& detector) { return hog_scan(detector, img, 0.0); };
  auto best_score = [](const std::vector<dlib::rect_detection>& d) {
    double b = -1e300;
    for (const auto& r : d) b = std::max(b, r.detection_confidence);
    return b;
  };
  timings_ = {timings_.convert_ms};
  double c0 = cpu_ms();
  auto lap = [&c0](double& into) {
    const double c = cpu_ms();
    into += c - c0;
    c0 = c;
  };
  std::vector<dlib::rect_detection> found = scan(small, impl_->detector);
  lap(timings_.upright_cpu_ms);
  // None, or only a weak one, as given: the photo may be stored sideways (no EXIF tag, or one
  // an editor stripped). A quarter turn first (phones are held either way), the half turn last.
  // A weak face as given is often a false one in a turned photo, and a weak true face must not
  // lose to a false one turned: a turn stands when its best face outscores the given one by
  // kTurnMargin (any face, when none was found as given).
  int turn = 0;
  if (turns && best_score(found) < kSureFace) {
    const double given = found.empty() ? -1e300 : best_score(found) + kTurnMargin;
    for (int k : {1, 3, 2}) {
      std::vector<dlib::rect_detection> t = scan(turned(small, k), impl_->detector);
      if (best_score(t) > std::max(given, turn ? best_score(found) : -1e300)) found = std::move(t), turn = k;
      if (turn && best_score(found) >= kSureFace) break;
    }
  }
  lap(timings_.turns_cpu_ms);
  // No face in any orientation: it may be under the detector's reach at this scale (a box of
  // about 52 px of the scan; its window is 80 px). One scan more, as given, at twice the scan's
  // resolution (dlib's upsample 1; 4× the pixels): a face found at upsample 0 costs nothing more.
  double scan_f = f;  // grey pixels per pixel of the scan the faces were found on
  std::optional<Resampled> finer;
  if (found.empty() && finer_scan) {
    const int d = twice_average(f);
    finer = resampled(grey, Eigen::Vector2d::Zero(), grey.nc(), grey.nr(), d, 2.0 / f * d);
    // One scan gives the faces (score ≥ 0) and the near misses (kNearFace ≤ score < 0), the
    // faces the same as a scan at 0 would give (dlib's overlap test keeps the higher score).
    std::vector<dlib::rect_detection> near = hog_scan(impl_->finer, finer->image, kNearFace);
    for (dlib::rect_detection& r : near)
      if (r.detection_confidence >= 0) found.push_back(r);
    scan_f = f / 2.0;
    lap(timings_.finer_cpu_ms);
    // Still none, in a small image (under a quarter of detect_pixels: a thumbnail, a crop): once
    // more at four times its resolution, faces down to a box of about 16 px, not 26. Its cost is
    // at most the scan above on a full-size copy; on a larger image it would be 4× that (a
    // faceless 1-MP image 123 → 334 ms), so it is not made there (docs/PHOTO.md, Session 15).
    if (found.empty() && area * 4 <= detect_pixels) {  // (f is 1 there)
      finer = resampled(grey, Eigen::Vector2d::Zero(), grey.nc(), grey.nr(), 1, 4.0);
      found = scan(finer->image, impl_->finer);
      scan_f = 0.25;
    } else if (found.empty()) {
      // In a larger image, at four times the copy's resolution only around the near misses
      // (kNearRegions of them, the best first): a face under a 26-px box of the copy scores near
      // the threshold there, in a box about its place (Session 16: renders of 18–36 px in a 1-MP
      // frame, each the only near miss, its centre within 8 px). Each region: twice the near
      // miss's box across.
      std::sort(near.begin(), near.end(), [](const dlib::rect_detection& a, const dlib::rect_detection& b) {
        return a.detection_confidence > b.detection_confidence;
      });
      // The best `count` near misses at `times` the copy's resolution, each region `across` near-miss
      // boxes wide; a face found there makes that region the finer image.
      auto scan_near = [&](size_t count, double times, double across) {
        const int d = std::max(1, static_cast<int>(std::floor(f / times)));
        for (size_t k = 0; k < std::min(near.size(), count) && found.empty(); ++k) {
          const dlib::rectangle r = mapped(near[k].rect, [&](const Eigen::Vector2d& q) { return finer->back(q); });
          const double side = std::max(r.width(), r.height());
          const Eigen::Vector2d c(0.5 * (r.left() + r.right()), 0.5 * (r.top() + r.bottom()));
          const long na = static_cast<long>(std::ceil(across * side / d)) * d;
          Resampled region =
              resampled(grey, (c - Eigen::Vector2d::Constant(0.5 * across * side)).array().round().matrix(), na, na, d, times / f * d);
          found = scan(region.image, impl_->finer);
          if (!found.empty()) finer = std::move(region), scan_f = f / times;
        }
      };
      scan_near(kNearRegions, 4.0, 2.0);
      // None there either: the best near miss at eight times the copy's resolution, a region one
      // near miss's box across (a face under the scan at four times's reach, a box under 13 px of
      // the copy, is under a third of the near miss's box, whose centre is within 8 px of it),
      // faces down to a box of about 9 px of the copy (Session 18: renders ÷9 to ÷12 in a 1-MP
      // frame, each the best near miss). The best alone: each region costs a faceless 1 MP ~11 ms.
      scan_near(1, 8.0, 1.0);
    }
    lap(timings_.near_cpu_ms);
  }
  std::vector<dlib::rectangle> faces;
  std::vector<double> scores;
  for (const dlib::rect_detection& d : found) {
    scores.push_back(d.detection_confidence);
    if (finer) {
      faces.push_back(mapped(d.rect, [&](const Eigen::Vector2d& q) { return finer->back(q); }));
      continue;
    }
    // Back to the small copy as given, then to full-size pixels, then into the full image turned.
    dlib::rectangle r = mapped(d.rect, [&](const Eigen::Vector2d& q) { return unturn_point(q, turn, small.nc(), small.nr()); });
    r = dlib::rectangle(r.left() * f, r.top() * f, (r.right() + 1) * f - 1, (r.bottom() + 1) * f - 1);
    faces.push_back(mapped(r, [&](const Eigen::Vector2d& p) { return turn_point(p, turn, grey.nc(), grey.nr()); }));
  }
  timings_.detect_ms = ms_since(t0);
  if (faces.empty()) {
    timings_.landmarks_ms = 0;
    return std::nullopt;
  }
  const auto largest = std::max_element(faces.begin(), faces.end(),
                                        [](const dlib::rectangle& a, const dlib::rectangle& b) { return a.area() < b.area(); });
  t0 = std::chrono::steady_clock::now();
  c0 = cpu_ms();
  // The predictor starts from an upright mean face: it runs on the image turned as the face was found.
  dlib::array2d<unsigned char> grey_turned;
  if (turn) grey_turned = turned(grey, turn);
  const dlib::array2d<unsigned char>& g = turn ? grey_turned : grey;
  const Reading in_box = read_face_in_box(impl_->detector, impl_->predictor, g, *largest, scan_f);
  FaceLandmarks out = upright_landmarks(impl_->detector, impl_->predictor, g, rounded_rect(in_box.landmarks.box), in_box.landmarks);
  {
    // The box 10% smaller (FaceLandmarks::smaller_box_points): one predictor run more (a rolled
    // face: its upright reading too), read as the first reading was: a small face on its
    // upsampled crop, not on grey (read on grey, the 25 small faces of the photo tests moved
    // their mouth 0.007–0.042 of the eye corners' distance, the resolution's change more than
    // the box's; on the crop 0.000–0.019; the gate at 0.15 shut on all, either way).
    const Eigen::Vector2d c = in_box.landmarks.box.center(), h = 0.45 * in_box.landmarks.box.sizes();
    const Eigen::AlignedBox2d smaller_box(c - h, c + h);
    const dlib::rectangle smaller = rounded_rect(smaller_box);
    // Compared as read (a rolled face upright, both): the predictor on a rolled face moves with
    // its box more than on an upright one (cage2_crop's mouth 0.12 of its eye corners' distance
    // as first read, 0.048 upright; the adults here 0.050 at most).
    const FaceLandmarks again =
        upright_landmarks(impl_->detector, impl_->predictor, g, smaller, read_in(impl_->predictor, g, in_box.crop, smaller_box));
    const double iod = (out.points.row(45) - out.points.row(36)).norm();
    const double jump = (again.points.middleRows(48, 20) - out.points.middleRows(48, 20)).rowwise().norm().mean();
    if (jump > kBoxJump * iod) out.smaller_box_points = again.points;
  }
  if (turn) {
    for (int i = 0; i < 68; ++i)
      out.points.row(i) = unturn_point(out.points.row(i).transpose(), turn, grey.nc(), grey.nr()).transpose();
    for (Eigen::Index i = 0; i < out.smaller_box_points.rows(); ++i)
      out.smaller_box_points.row(i) = unturn_point(out.smaller_box_points.row(i).transpose(), turn, grey.nc(), grey.nr()).transpose();
    const Eigen::Vector2d a = unturn_point(out.box.min(), turn, grey.nc(), grey.nr());
    const Eigen::Vector2d b = unturn_point(out.box.max(), turn, grey.nc(), grey.nr());
    out.box = Eigen::AlignedBox2d(a.cwiseMin(b), a.cwiseMax(b));
  }
  out.turn = turn;
  out.score = scores[static_cast<size_t>(largest - faces.begin())];  // the kept face's, not the best one's
  timings_.landmarks_ms = ms_since(t0);
  lap(timings_.landmarks_cpu_ms);
  out.faces_found = static_cast<int>(faces.size());
  return out;
}

FaceLandmarks LandmarkDetector::landmarks_in_box(const RgbImage& image, const Eigen::AlignedBox2d& box) const {
  if (image.empty()) throw InvalidInput("landmarks_in_box: empty image");
  const dlib::array2d<unsigned char> grey = to_grey(image);
  const dlib::rectangle r = rounded_rect(box);
  FaceLandmarks out = upright_landmarks(impl_->detector, impl_->predictor, grey, r, shape_to_landmarks(impl_->predictor(grey, r)));
  out.faces_found = 1;
  return out;
}

}  // namespace mien
