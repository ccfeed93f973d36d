// Portrait drawing cost on the kit's neutral face: feature strokes, silhouettes, detail, SVG.
// Run: build/mien_bench --benchmark_filter=Draw (single-threaded; see docs/DRAWING.md).
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "mien/draw/draw.h"
#include "mien/core/paths.h"
#include "mien/facekit/facekit.h"

using namespace mien;

namespace {

struct DrawFixture {
  FaceKit kit;
  Layout layout;
  Eigen::RowVectorXd portrait;
  Eigen::MatrixXi F;
  DrawFixture()
      : kit(FaceKit::load(default_data_dir() + "/ICT-FaceKit/FaceXModel", 0)),
        layout(read_layout(default_layout_dir() + "/portrait.csv")) {
    portrait.resize(2 * layout.size());
    for (int i = 0; i < layout.size(); ++i) {
      portrait(2 * i) = kit.neutral().V(layout.points[i].vertex, 0);
      portrait(2 * i + 1) = kit.neutral().V(layout.points[i].vertex, 1);
    }
    F = skin_triangles(kit.neutral());
  }
};

const DrawFixture& draw_fixture() {
  static const DrawFixture f;
  return f;
}

void BM_DrawFeatureStrokes(benchmark::State& state) {
  const DrawFixture& f = draw_fixture();
  for (auto _ : state) benchmark::DoNotOptimize(feature_strokes(f.portrait, f.layout));
}
BENCHMARK(BM_DrawFeatureStrokes)->Unit(benchmark::kMicrosecond);

void BM_DrawPortrait(benchmark::State& state) {
  const DrawFixture& f = draw_fixture();
  DrawOptions opt;
  opt.detail = state.range(0) / 100.0;
  size_t detail = 0;
  for (auto _ : state) {
    const Drawing d = draw_portrait(f.portrait, f.layout, f.kit.neutral().V, f.F, opt);
    detail = 0;
    for (const Stroke& s : d.strokes) detail += s.kind == "detail";
  }
  state.counters["detail_strokes"] = static_cast<double>(detail);
}
// detail level ×100: 0 = features + silhouettes + jaw + nose sides only.
BENCHMARK(BM_DrawPortrait)->Arg(0)->Arg(10)->Arg(25)->Arg(50)->Arg(75)->Arg(100)->Unit(benchmark::kMillisecond);

void BM_DrawSvg(benchmark::State& state) {
  const DrawFixture& f = draw_fixture();
  DrawOptions opt;
  opt.detail = 0.5;
  const Drawing d = draw_portrait(f.portrait, f.layout, f.kit.neutral().V, f.F, opt);
  size_t bytes = 0;
  for (auto _ : state) bytes = svg_of(d).size();
  state.counters["bytes"] = static_cast<double>(bytes);
}
BENCHMARK(BM_DrawSvg)->Unit(benchmark::kMillisecond);

}  // namespace
