// Exporting an animation: 10 s at 60 fps (601 frames) of 8 keys, for 4 faces of the kit, as
// glTF (.glb bytes, all in memory: the write itself is one atomic file write) and as a Live
// Link Face CSV. Run: build/mien_bench --benchmark_filter=Export (see docs/EXPORT.md).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <random>
#include <unistd.h>

#include "mien/anim/anim.h"
#include "mien/anim/export.h"
#include "mien/core/paths.h"
#include "mien/io/file.h"
#include "mien/io/livelink.h"

using namespace mien;

namespace {

const FaceKit& export_kit() {
  static const FaceKit kit = FaceKit::load(default_data_dir() + "/ICT-FaceKit/FaceXModel", 20);
  return kit;
}

std::vector<Key> ten_seconds_of_keys() {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Key> keys;
  for (int k = 0; k < 8; ++k) {
    Key key;
    key.time = 10.0 * k / 7;
    key.weights = Eigen::VectorXd::Zero(52);
    for (int j = 0; j < 6; ++j) key.weights(static_cast<int>(u(rng) * 51)) = u(rng);
    keys.push_back(key);
  }
  return keys;
}

// Keys → samples → 4 faces with targets and animation → .glb bytes.
void BM_ExportGltf4Faces10s60fps(benchmark::State& state) {
  const FaceKit& kit = export_kit();
  const auto keys = ten_seconds_of_keys();
  std::vector<Eigen::VectorXd> ids = {Eigen::VectorXd()};
  for (int i = 1; i < 4; ++i) ids.push_back(random_identity(kit.num_identities(), 1 + i));
  size_t bytes = 0;
  for (auto _ : state) {
    const Eigen::MatrixXd W = sample(keys, 60);
    const Eigen::VectorXd t = sample_times(keys, 60);
    auto faces = kit_faces_gltf(kit, ids, {"face0", "face1", "face2", "face3"});
    bytes = 0;
    for (auto& f : faces) {
      set_arkit_weights(f, t, W);
      bytes += gltf_binary(f, kFaceGltfOptions).size();
    }
    benchmark::DoNotOptimize(bytes);
  }
  state.counters["frames"] = static_cast<double>(sample(keys, 60).rows());
  state.counters["MB_per_face"] = bytes / 4 / 1e6;
}
BENCHMARK(BM_ExportGltf4Faces10s60fps)->Unit(benchmark::kMillisecond);

// The same, and the four files written as mien animate and the studio write them (atomic:
// a temporary, fsync, rename), so the disk's share shows.
void BM_ExportGltf4Faces10s60fpsToDisk(benchmark::State& state) {
  const FaceKit& kit = export_kit();
  const auto keys = ten_seconds_of_keys();
  std::vector<Eigen::VectorXd> ids = {Eigen::VectorXd()};
  for (int i = 1; i < 4; ++i) ids.push_back(random_identity(kit.num_identities(), 1 + i));
  const std::string dir = "/tmp/mien_bench_export_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  for (auto _ : state) {
    const Eigen::MatrixXd W = sample(keys, 60);
    const Eigen::VectorXd t = sample_times(keys, 60);
    auto faces = kit_faces_gltf(kit, ids, {"face0", "face1", "face2", "face3"});
    for (size_t i = 0; i < faces.size(); ++i) {
      set_arkit_weights(faces[i], t, W);
      write_file_atomic(dir + "/face" + std::to_string(i) + ".glb", gltf_binary(faces[i], kFaceGltfOptions));
    }
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_ExportGltf4Faces10s60fpsToDisk)->Unit(benchmark::kMillisecond);

void BM_ExportLiveLink10s60fps(benchmark::State& state) {
  const auto keys = ten_seconds_of_keys();
  const std::string path = "/tmp/mien_bench_export.csv";
  for (auto _ : state) write_livelink(path, sample(keys, 60), 60);
  std::remove(path.c_str());
}
BENCHMARK(BM_ExportLiveLink10s60fps)->Unit(benchmark::kMillisecond);

}  // namespace
