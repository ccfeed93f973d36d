// Pose from a photo on a 1-megapixel image (the astronaut scaled ×2: 1024×1024, 1.05 MP):
// the detection split (grey, HOG on the downscaled copy, 68 landmarks at full size), the eyes'
// closure read from the image, and the fit, after the model is loaded. Run: build/mien_bench --benchmark_filter=Photo (docs/PHOTO.md).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <map>

#include "mien/core/paths.h"
#include "mien/landmarks/landmarks.h"
#include "mien/io/layout.h"
#include "mien/photo/eye_state.h"
#include "mien/photo/face_image.h"
#include "mien/photo/photo.h"

using namespace mien;

namespace {

struct PhotoFixture {
  FaceKit kit;
  PhotoFitter fitter;
  LandmarkDetector detector;
  RgbImage image;  // 1024×1024: the astronaut scaled ×2 (nearest)
  Eigen::MatrixXd landmarks;
  PhotoFixture()
      : kit(FaceKit::load(default_data_dir() + "/ICT-FaceKit/FaceXModel")),
        fitter(kit, read_landmark_layout(default_layout_dir() + "/landmarks68.csv", kit.num_vertices())) {
    const RgbImage small = read_image("/usr/lib/python3/dist-packages/skimage/data/astronaut.png");
    image = RgbImage(2 * small.width, 2 * small.height);
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) std::copy_n(small.at(x / 2, y / 2), 3, image.at(x, y));
    landmarks = detector.detect(image).value().points;
  }
};

const PhotoFixture& photo_fixture() {
  static const PhotoFixture f;
  return f;
}

// The scans' split in CPU ms per call (DetectTimings: as given, turned, at twice, near misses' regions, landmarks).
struct ScanSplit {
  double up = 0, turns = 0, finer = 0, near = 0, lm = 0;
  void add(const DetectTimings& t) {
    up += t.upright_cpu_ms, turns += t.turns_cpu_ms, finer += t.finer_cpu_ms, near += t.near_cpu_ms, lm += t.landmarks_cpu_ms;
  }
  void report(benchmark::State& state) const {
    const double n = static_cast<double>(state.iterations());
    state.counters["cpu_upright"] = up / n;
    state.counters["cpu_turns"] = turns / n;
    state.counters["cpu_finer"] = finer / n;
    state.counters["cpu_near"] = near / n;
    state.counters["cpu_lm"] = lm / n;
  }
};

void BM_PhotoDetect1MP(benchmark::State& state) {
  const PhotoFixture& f = photo_fixture();
  double grey = 0, hog = 0, lm = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(f.detector.detect(f.image));
    grey += f.detector.last_timings().convert_ms;
    hog += f.detector.last_timings().detect_ms;
    lm += f.detector.last_timings().landmarks_ms;
  }
  const double n = static_cast<double>(state.iterations());
  state.counters["grey_ms"] = grey / n;
  state.counters["hog_ms"] = hog / n;
  state.counters["landmarks_ms"] = lm / n;
}

void BM_PhotoFit(benchmark::State& state) {
  const PhotoFixture& f = photo_fixture();
  for (auto _ : state) benchmark::DoNotOptimize(f.fitter.fit(f.landmarks));
}

// A side × side grey ramp (one grey level every `ramp` px along x + y) with deterministic noise:
// no face in it, and HOG's cost hardly depends on the content.
RgbImage faceless(int side, int ramp) {
  RgbImage im(side, side);
  std::uint32_t r = 12345;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      r = r * 1664525u + 1013904223u;
      std::fill_n(im.at(x, y), 3, static_cast<std::uint8_t>((x + y) / ramp + static_cast<int>(r >> 28)));
    }
  return im;
}

void BM_PhotoEyes1MP(benchmark::State& state) {
  const PhotoFixture& f = photo_fixture();
  for (auto _ : state) benchmark::DoNotOptimize(measure_eyes(f.image, f.landmarks));
}

// A 1-MP image with no face (a grey ramp with deterministic noise; HOG's cost hardly depends on
// the content): as given only (arg 0), and with the three turns tried after it (arg 1, the
// default): what a faceless photo or frame costs since Session 10; arg 2: with the scan at twice
// the resolution after them (the default since Session 12: LandmarkDetector::detect's finer_scan).
void BM_PhotoDetectNoFace1MP(benchmark::State& state) {
  const PhotoFixture& f = photo_fixture();
  static const RgbImage blank = faceless(1024, 8);
  ScanSplit split;
  for (auto _ : state) {
    if (f.detector.detect(blank, 640.0 * 480.0, state.range(0) != 0, state.range(0) == 2)) state.SkipWithError("a face in the blank image");
    split.add(f.detector.last_timings());
  }
  split.report(state);
}

// A small image with no face (277×277, the largest scanned again at four times its resolution
// when nothing is found: LandmarkDetector::detect, Session 15), all its scans as the default.
void BM_PhotoDetectNoFaceSmall(benchmark::State& state) {
  const PhotoFixture& f = photo_fixture();
  static const RgbImage blank = faceless(277, 4);
  ScanSplit split;
  for (auto _ : state) {
    if (f.detector.detect(blank)) state.SkipWithError("a face in the blank image");
    split.add(f.detector.last_timings());
  }
  split.report(state);
}

// A small face in a 1-MP image: the default face rendered at 256² (smile 0.8; its face a
// 104-px box, 52 px in the ×2-downscaled scan, under dlib's smallest box) at the centre of a 1024²
// grey frame, as PhotoTest.GlassesStrongExpressionsRollAndSmallFaces's 128-px faces are to their
// scan. Its box is found again around it at twice the scan's resolution (landmarks.cpp's
// small_face_landmarks): what that costs, in the landmarks step; box_px: the box kept. Arg: the
// render's size; at 160² its face is a 64-px box, 32 px of the scan, under the detector's reach:
// found only by the scan at twice the resolution after the turns found nothing (finer_scan); at
// 80² a 34-px box, 17 px of the scan, under that scan's reach too: found by the scan at four times
// around that scan's near misses (Session 16).
void BM_PhotoDetectSmallFace1MP(benchmark::State& state) {
  const PhotoFixture& f = photo_fixture();
  const int n = static_cast<int>(state.range(0));
  static std::map<int, RgbImage> renders;
  if (!renders.count(n)) renders[n] = [&f, n] {
    Eigen::VectorXd w = Eigen::VectorXd::Zero(f.kit.num_expressions());
    w[f.kit.expression_index("mouthSmile_L")] = w[f.kit.expression_index("mouthSmile_R")] = 0.8;
    const RgbImage face = render_face(f.kit.pose(f.kit.neutral().V, w), kit_render_triangles(f.kit),
                                      kit_albedo(f.kit, read_layout(default_layout_dir() + "/portrait.csv")), n, n).image;
    RgbImage im(1024, 1024);
    std::fill_n(im.at(0, 0), 3 * 1024 * 1024, static_cast<std::uint8_t>(128));
    for (int y = 0; y < face.height; ++y)
      for (int x = 0; x < face.width; ++x) std::copy_n(face.at(x, y), 3, im.at(512 - n / 2 + x, 512 - n / 2 + y));
    return im;
  }();
  const RgbImage& framed = renders[n];
  double lm = 0, box = 0;
  ScanSplit split;
  for (auto _ : state) {
    const auto found = f.detector.detect(framed);
    if (!found) state.SkipWithError("no face in the framed render");
    else box = found->box.sizes().maxCoeff();
    lm += f.detector.last_timings().landmarks_ms;
    split.add(f.detector.last_timings());
  }
  split.report(state);
  state.counters["landmarks_ms"] = lm / static_cast<double>(state.iterations());
  state.counters["box_px"] = box;
}

// The whole route, as mien photo runs it.
void BM_PhotoDetectAndFit1MP(benchmark::State& state) {
  const PhotoFixture& f = photo_fixture();
  for (auto _ : state) {
    const FaceLandmarks found = f.detector.detect(f.image).value();
    benchmark::DoNotOptimize(fit_readings(f.fitter, f.image, found.points, found.smaller_box_points, {}));
  }
}

}  // namespace

BENCHMARK(BM_PhotoDetect1MP)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PhotoDetectNoFace1MP)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PhotoDetectNoFaceSmall)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PhotoDetectSmallFace1MP)->Arg(256)->Arg(160)->Arg(80)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PhotoEyes1MP)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PhotoFit)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PhotoDetectAndFit1MP)->Unit(benchmark::kMillisecond);
