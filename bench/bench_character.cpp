// Posing a character costs no more than posing a built-in identity: both are a FaceRig on one
// path (ExpressionDeltas::add_to, or the marker operator). The character here is the identity
// with its vertices shuffled (another topology order, the same size), and the kit's own
// add_expression is the reference the poser used before faces were generalised.
// Run: build/mien_bench --benchmark_filter=Pose (docs/CHARACTERS.md).
#include <benchmark/benchmark.h>

#include <numeric>
#include <random>

#include "mien/character/character.h"
#include "mien/core/paths.h"
#include "mien/database/database.h"
#include "mien/facekit/facekit.h"
#include "mien/io/livelink.h"
#include "mien/mocap/frames.h"
#include "mien/poser/poser.h"

using namespace mien;

namespace {

struct PoseFixture {
  FaceKit kit;
  Database db;
  std::unique_ptr<Poser> poser;
  Match match;
  PoseFixture() : kit(FaceKit::load(default_data_dir() + "/ICT-FaceKit/FaceXModel", 2)) {
    const Layout m = read_layout(default_layout_dir() + "/markers.csv"), p = read_layout(default_layout_dir() + "/portrait.csv");
    db = build_database(kit, m, p, frames_from_take(kit, m, p, read_livelink(default_data_dir() + "/LiveLinkFace-takes/alex_rom_3.csv.gz")));
    poser = std::make_unique<Poser>(db, kit);
    poser->add_face("builtin", random_identity(kit.num_identities(), 3));
    const FaceRig& base = *poser->faces()[0].rig;
    std::vector<int> perm(kit.num_vertices()), inv(kit.num_vertices());
    std::iota(perm.begin(), perm.end(), 0);
    std::shuffle(perm.begin(), perm.end(), std::mt19937(1));
    for (size_t i = 0; i < perm.size(); ++i) inv[perm[i]] = static_cast<int>(i);
    auto rig = std::make_shared<FaceRig>(base);
    rig->name = "character";
    for (size_t i = 0; i < perm.size(); ++i) rig->mesh.V.row(i) = base.mesh.V.row(perm[i]);
    for (int& v : rig->mesh.corner_v) v = inv[v];
    rig->expressions = std::make_shared<ExpressionDeltas>(base.expressions->remapped(perm));
    for (auto* pts : {&rig->markers, &rig->portrait})
      for (auto& q : *pts) q = MeshPoint::at_vertex(inv[q.v[0]]);
    for (int& a : rig->anchors) a = inv[a];
    poser->add_rig(rig);
    match = match_portrait(db, db.frames.portraits.row(db.size() / 2));
  }
};

PoseFixture& fixture() {
  static PoseFixture f;
  return f;
}

void BM_PoseFace(benchmark::State& state) {
  PoseFixture& f = fixture();
  const int face = static_cast<int>(state.range(0));
  const DeformerKind kind = state.range(1) ? DeformerKind::Markers : DeformerKind::Blendshapes;
  Eigen::MatrixXd V;
  for (auto _ : state) benchmark::DoNotOptimize(V = f.poser->posed(face, f.match, kind));
  state.SetLabel(std::string(face ? "character" : "built-in") + (state.range(1) ? " markers" : " blendshapes"));
}
// The shapes' sum alone (ExpressionDeltas::sum_into), the kit's deltas, a real frame's weights.
void BM_SumExpressions(benchmark::State& state) {
  PoseFixture& f = fixture();
  const ExpressionDeltas& x = *f.poser->faces()[0].rig->expressions;
  const Eigen::VectorXd w = f.match.expression.transpose();
  Eigen::VectorXf d;
  for (auto _ : state) {
    x.sum_into(w, d);
    benchmark::DoNotOptimize(d.data());
  }
  state.counters["shapes_in_use"] = static_cast<double>((w.array() != 0).count());
}
BENCHMARK(BM_SumExpressions)->Unit(benchmark::kMicrosecond);

// face 0 = built-in identity, 1 = character; deformer 0 = blendshapes, 1 = markers.
BENCHMARK(BM_PoseFace)->Args({0, 0})->Args({1, 0})->Args({0, 1})->Args({1, 1})->Unit(benchmark::kMicrosecond);

void BM_PoseKitAddExpression(benchmark::State& state) {  // the pre-generalisation blendshape path
  PoseFixture& f = fixture();
  const Eigen::VectorXd w = f.match.expression.transpose();
  Eigen::MatrixXd V;
  for (auto _ : state) {
    V = f.poser->faces()[0].rest;
    f.kit.add_expression(V, w);
    benchmark::DoNotOptimize(V.data());
  }
}
BENCHMARK(BM_PoseKitAddExpression)->Unit(benchmark::kMicrosecond);

}  // namespace
