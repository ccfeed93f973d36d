// Pose from a photo on a 1-megapixel image (the astronaut scaled ×2: 1024×1024, 1.05 MP):
// the detection split (grey, HOG on the downscaled copy, 68 landmarks at full size), the eyes'
// closure read from the image, and the fit, after the model is loaded. Run: build/mien_bench --benchmark_filter=Photo (docs/PHOTO.md).
#include <benchmark/benchmark.h>

#include <filesystem>

#include "mien/core/paths.h"
#include "mien/landmarks/landmarks.h"
#include "mien/photo/eye_state.h"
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

void BM_PhotoEyes1MP(benchmark::State& state) {
  const PhotoFixture& f = photo_fixture();
  for (auto _ : state) benchmark::DoNotOptimize(measure_eyes(f.image, f.landmarks));
}

// The whole route, as mien photo runs it.
void BM_PhotoDetectAndFit1MP(benchmark::State& state) {
  const PhotoFixture& f = photo_fixture();
  for (auto _ : state) {
    const Eigen::MatrixXd points = f.detector.detect(f.image).value().points;
    benchmark::DoNotOptimize(f.fitter.fit(points, with_image_measures({}, f.image, points)));
  }
}

}  // namespace

BENCHMARK(BM_PhotoDetect1MP)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PhotoEyes1MP)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PhotoFit)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PhotoDetectAndFit1MP)->Unit(benchmark::kMillisecond);
