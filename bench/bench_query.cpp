// Per-stage latency of one query on the default data: PCA projection, kNN, blend, deformation.
// Run: build/mien_bench --benchmark_filter=. (single-threaded; see docs/PERFORMANCE.md).
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <iostream>
#include <random>

#include "mien/core/paths.h"
#include "mien/database/database.h"
#include "mien/io/livelink.h"
#include "mien/poser/poser.h"
#include "mien/refine/refine.h"

using namespace mien;

namespace {

std::string data_dir() { return default_data_dir(); }

struct Fixture {
  FaceKit kit;
  Database db;
  Eigen::MatrixXd queries;  // held-out-like queries: real portraits with noise
  Fixture()
      : kit(FaceKit::load(data_dir() + "/ICT-FaceKit/FaceXModel")), db([&] {
          const Layout m = read_layout(default_layout_dir() + "/markers.csv");
          const Layout p = read_layout(default_layout_dir() + "/portrait.csv");
          MotionFrames all;
          for (const char* t : {"S07-001", "alex_rom_3", "alex_rom_4", "apfel"})
            all.append(frames_from_take(kit, m, p, read_livelink(data_dir() + "/LiveLinkFace-takes/" + t + ".csv.gz")));
          return build_database(kit, m, p, all);
        }()) {
    std::mt19937 rng(1);
    std::normal_distribution<double> g(0, 0.05);
    queries.resize(256, db.frames.portraits.cols());
    for (int i = 0; i < 256; ++i) {
      queries.row(i) = db.frames.portraits.row((i * 997) % db.size());
      for (Eigen::Index c = 0; c < queries.cols(); ++c) queries(i, c) += g(rng);
    }
  }
};

Fixture& fx() {
  static Fixture f;
  return f;
}

void BM_PcaProject(benchmark::State& s) {
  auto& f = fx();
  int i = 0;
  for (auto _ : s) benchmark::DoNotOptimize(f.db.pca.project(f.queries.row(i++ & 255)));
}
void BM_Knn3(benchmark::State& s) {
  auto& f = fx();
  const Eigen::MatrixXd C = f.db.pca.project(f.queries);
  int i = 0;
  for (auto _ : s) benchmark::DoNotOptimize(f.db.tree().query(C.row(i++ & 255), 3));
}
void BM_Blend(benchmark::State& s) {
  auto& f = fx();
  const Neighbors nb = f.db.tree().query(f.db.pca.project(f.queries.row(0)), 3);
  const auto w = idw_weights(nb.distance);
  for (auto _ : s) {
    benchmark::DoNotOptimize(blend_rows(f.db.frames.markers, nb.index, w));
    benchmark::DoNotOptimize(blend_rows(f.db.frames.weights, nb.index, w));
  }
}
void BM_MatchPortrait(benchmark::State& s) {
  auto& f = fx();
  int i = 0;
  for (auto _ : s) benchmark::DoNotOptimize(match_portrait(f.db, f.queries.row(i++ & 255)));
}
// The whole query plus deformation of N faces (arg 0: faces, arg 1: 0 markers / 1 blendshapes).
void BM_QueryAndDeform(benchmark::State& s) {
  auto& f = fx();
  Poser poser(f.db, f.kit);
  for (int k = 0; k < s.range(0); ++k) poser.add_face("f", k ? random_identity(f.kit.num_identities(), k) : Eigen::VectorXd());
  const DeformerKind kind = s.range(1) ? DeformerKind::Blendshapes : DeformerKind::Markers;
  int i = 0;
  for (auto _ : s) {
    poser.pose(match_portrait(f.db, f.queries.row(i++ & 255)), kind);
    benchmark::DoNotOptimize(poser.faces()[0].posed.data());
  }
  s.counters["vertices"] = static_cast<double>(f.kit.num_vertices());
}

// The refine solver (prior + bounded fit) alone, and with the deformation of one face.
void BM_Refine(benchmark::State& s) {
  auto& f = fx();
  const RefineSolver r(f.db, f.kit);
  int i = 0;
  for (auto _ : s) benchmark::DoNotOptimize(r.solve(f.queries.row(i++ & 255)));
}
void BM_RefineAndDeform(benchmark::State& s) {
  auto& f = fx();
  const RefineSolver r(f.db, f.kit);
  Poser poser(f.db, f.kit);
  for (int k = 0; k < s.range(0); ++k) poser.add_face("f", k ? random_identity(f.kit.num_identities(), k) : Eigen::VectorXd());
  int i = 0;
  for (auto _ : s) {
    poser.pose(r.solve(f.queries.row(i++ & 255)), DeformerKind::Blendshapes);
    benchmark::DoNotOptimize(poser.faces()[0].posed.data());
  }
}

}  // namespace

// A deliberate edit: placed points (a mouth corner and a brow's points, as the studio's pins
// send them) switch on the local prior, the studio's path during a drag.
void BM_RefinePlaced(benchmark::State& s) {
  auto& f = fx();
  const RefineSolver r(f.db, f.kit);
  std::vector<int> placed = {45, 53};
  for (int p = 0; p < 8; ++p) placed.push_back(p);
  int i = 0;
  for (auto _ : s) benchmark::DoNotOptimize(r.solve(f.queries.row(i++ & 255), placed));
}
// A drag in the studio: one mouth corner moved a little each step on an exact real portrait, the
// right brow pinned. Only the lips' local-prior subsets see a new query each step.
void BM_RefineDrag(benchmark::State& s) {
  auto& f = fx();
  const RefineSolver r(f.db, f.kit);
  std::vector<int> placed = {45};
  for (int p = 0; p < 8; ++p) placed.push_back(p);
  const Eigen::RowVectorXd base = f.db.frames.portraits.row(997);
  int i = 0;
  for (auto _ : s) {
    Eigen::RowVectorXd q = base;
    q(2 * 45) += 0.004 * (i & 63), q(2 * 45 + 1) += 0.003 * (i & 63);
    ++i;
    benchmark::DoNotOptimize(r.solve(q, placed));
  }
}
// One step of a drag's propagation: a brow point raised 3 mm from the neutral, in the given scope
// (arg 0: 0 region, 1 half, 2 face), by the hierarchy's PCA (arg 1 = 0) or the studio's "Similar"
// prediction from the kLocalFrames nearest captured faces (arg 1 = 1; a scan of every frame).
void BM_PropagateDrag(benchmark::State& s) {
  auto& f = fx();
  PropagationModel model = f.db.propagation;
  model.options.scope = static_cast<PropagationScope>(s.range(0));
  const Eigen::RowVectorXd from = f.db.neutral_portrait;
  Eigen::RowVectorXd to = from;
  const int brow = 2;
  to(2 * brow + 1) += 0.3;
  for (auto _ : s) {
    if (s.range(1))
      benchmark::DoNotOptimize(model.propagate_local(f.db.frames.portraits, kLocalFrames, kLocalNoiseCm, from, to, {brow}));
    else
      benchmark::DoNotOptimize(model.propagate(from, to, {brow}));
  }
}
BENCHMARK(BM_PropagateDrag)
    ->ArgNames({"scope", "similar"})
    ->ArgsProduct({{0, 1, 2}, {0, 1}})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Refine)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RefinePlaced)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RefineDrag)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RefineAndDeform)->ArgNames({"faces"})->Arg(1)->Arg(4)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PcaProject)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Knn3)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Blend)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_MatchPortrait)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_QueryAndDeform)
    ->ArgNames({"faces", "blendshapes"})
    ->Args({1, 0})->Args({4, 0})->Args({1, 1})->Args({4, 1})
    ->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
