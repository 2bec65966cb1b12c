// Polycube coordinates (`polytile build --optimize relax`, the default) against the tile
// synthesis of the same build, side by side in one run: each iteration runs both on the same
// polycube and times each, and the counters are their medians and the ratio of the medians
// (goal: optimization <= synthesis on the teapot and on spot), and --optimize full beside them.
// Both optimizations on the mesh subdivided as the build subdivides it, the subdivision timed
// with them (as a build times it). All use every core, as a build does.
#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "io/image_io.h"
#include "io/mesh_io.h"
#include "mapping/polycube_coordinates.h"
#include "pipeline/build_pipeline.h"

namespace {

using namespace polytile;

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  return values.empty() ? 0.0 : values[values.size() / 2];
}

double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

void coordinatesAgainstSynthesis(benchmark::State& state, const std::string& name, int resolution) {
  const std::string assets = POLYTILE_SHARED_ASSETS;
  const Mesh mesh = loadMesh(assets + "/meshes/" + name + ".obj");
  const Image texture = loadImage(assets + "/textures/gimp-walnut.png");
  BuildOptions options;
  options.polycube.grid.resolution = resolution;
  options.polycube.voxelizer = Voxelizer::Cpu;
  BuildReport report;
  report.polycube = runPolycubePipeline(mesh, options.polycube, nullptr);
  BuildOptions relax = options, full = options;
  relax.optimization = Optimization::Relax;
  full.optimization = Optimization::Full;
  // The optimization's time as a build reports it: the subdivision and the coordinates.
  auto optimize = [&](const BuildOptions& level) {
    runCoordinateStage(mesh, level, report);
    return report.subdivision_ms + report.coordinates.milliseconds;
  };
  size_t relaxed_vertices = 0, subdivided_vertices = 0;
  int sweeps = 0;
  std::vector<double> optimization_ms, synthesis_ms, full_ms;
  for (auto _ : state) {
    const auto start = std::chrono::steady_clock::now();
    const TileSet tiles = buildTileSet(report.polycube.polycube.surface, texture, options.tiles);
    synthesis_ms.push_back(millisecondsSince(start));
    benchmark::DoNotOptimize(tiles.tiles.data());
    optimization_ms.push_back(optimize(relax));
    relaxed_vertices = report.mapped_mesh.positions.size();
    sweeps = report.coordinates.iterations + report.coordinates.refinement_sweeps;
    full_ms.push_back(optimize(full));
    subdivided_vertices = report.mapped_mesh.positions.size();
  }
  const double optimization = median(optimization_ms), synthesis = median(synthesis_ms);
  state.counters["optimization_ms"] = optimization;
  state.counters["synthesis_ms"] = synthesis;
  state.counters["optimization/synthesis"] = optimization / synthesis;
  state.counters["full_ms"] = median(full_ms);
  state.counters["full/synthesis"] = median(full_ms) / synthesis;
  state.counters["vertices"] = double(relaxed_vertices);
  state.counters["full_vertices"] = double(subdivided_vertices);
  state.counters["sweeps"] = double(sweeps);  // relax's relaxation and refinement sweeps
}

}  // namespace

int main(int argc, char** argv) {
  const std::pair<const char*, int> cases[] = {
      {"teapot", 32}, {"spot", 32}, {"spot", 64}, {"bunny", 32}};
  for (const auto& [name, resolution] : cases) {
    const std::string label =
        std::string("CoordinatesVsSynthesis/") + name + "/" + std::to_string(resolution);
    benchmark::RegisterBenchmark(label.c_str(), coordinatesAgainstSynthesis, std::string(name),
                                 resolution)
        ->Unit(benchmark::kMillisecond)
        ->Iterations(11)
        ->UseRealTime();
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
