// The character fit end to end (what `mien rig` does on a mesh with no ARKit shapes): frame
// detection, dlib's landmarks on a frontal render, similarity, identity ICP, NICP, transfer.
// One iteration each (a fit takes seconds); CPU time is the figure to read on a shared machine.
// Run: build/mien_bench --benchmark_filter=Fit (docs/CHARACTERS.md).
#include <benchmark/benchmark.h>

#include "mien/character/rig.h"
#include "mien/core/paths.h"
#include "mien/facekit/facekit.h"
#include "mien/fit/fit.h"
#include "mien/import/import.h"
#include "mien/io/layout.h"
#include "mien/landmarks/mesh_landmarks.h"

using namespace mien;

namespace {

void fit_file(benchmark::State& state, const std::string& relative) {
  const std::string kit_dir = default_data_dir() + "/ICT-FaceKit/FaceXModel";
  const FaceKit kit = FaceKit::load(kit_dir);
  const Layout markers = read_layout(default_layout_dir() + "/markers.csv");
  const Layout portrait = read_layout(default_layout_dir() + "/portrait.csv");
  const LandmarkDetector dlib;
  int vertices = 0;
  for (auto _ : state) {
    const SourceMesh src = read_mesh(default_data_dir() + "/" + relative);
    const PreparedMesh prep = prepare_mesh(src, FrameOptions{});
    const FitLandmarks L = detect_landmarks(prep.fit_V, prep.fit_F, mesh_landmark_callback(dlib));
    const FitResult fit = fit_character(kit, kit_dir, markers, portrait, prep.fit_V, prep.fit_F, &L);
    const Character c = character_from_fit(src, prep, fit);
    vertices = static_cast<int>(prep.fit_V.rows());
    benchmark::DoNotOptimize(c.rig.num_vertices());
  }
  state.counters["fitted_vertices"] = vertices;
}

void BM_FitMediaPipe(benchmark::State& s) { fit_file(s, "mediapipe-face-geometry/canonical_face_model.obj"); }
void BM_FitMakeHumanBody(benchmark::State& s) { fit_file(s, "makehuman/makehuman_base_body.obj.gz"); }
void BM_FitIctIdentity(benchmark::State& s) { fit_file(s, "ICT-FaceKit/FaceXModel/identity003.obj.gz"); }

}  // namespace

BENCHMARK(BM_FitMediaPipe)->Iterations(1)->Unit(benchmark::kSecond)->MeasureProcessCPUTime();
BENCHMARK(BM_FitMakeHumanBody)->Iterations(1)->Unit(benchmark::kSecond)->MeasureProcessCPUTime();
BENCHMARK(BM_FitIctIdentity)->Iterations(1)->Unit(benchmark::kSecond)->MeasureProcessCPUTime();
