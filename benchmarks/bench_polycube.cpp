// Polycube construction (fill, correction, repair, surface) after a CPU voxelization, per
// mesh, resolution and correction rule, side by side in one run.
#include <map>
#include <string>

#include <benchmark/benchmark.h>

#include "core/grid.h"
#include "io/mesh_io.h"
#include "polycube/polycube.h"
#include "voxelize/voxelize.h"

namespace {

using namespace polytile;

const Mesh& cachedMesh(const std::string& name) {
  static std::map<std::string, Mesh> meshes;
  auto it = meshes.find(name);
  if (it == meshes.end())
    it = meshes.emplace(name, loadMesh(std::string(POLYTILE_SHARED_ASSETS) + "/meshes/" + name + ".obj")).first;
  return it->second;
}

void polycubeStage(benchmark::State& state, const std::string& name, int resolution,
                   Correction correction) {
  const Mesh& mesh = cachedMesh(name);
  const Grid grid = makeGrid(meshBounds(mesh), {.resolution = resolution});
  const Voxels voxels = voxelizeReference(snapToLattice(mesh, grid), grid);
  Polycube polycube;
  for (auto _ : state) {
    polycube = buildPolycube(mesh, grid, voxels, {.correction = correction});
    benchmark::DoNotOptimize(polycube.surface.faces.data());
  }
  state.counters["cubes"] = double(polycube.stats.cubes);
  state.counters["faces"] = double(polycube.surface.faces.size());
  state.counters["trivial_area_pct"] = 100.0 * polycube.stats.model_area_in_trivial_cells;
}

void registerAll() {
  const std::pair<const char*, int> cases[] = {{"teapot", 24}, {"teapot", 42}, {"bunny", 64},
                                               {"spot", 64},   {"spot", 128}};
  for (const auto& [name, resolution] : cases)
    for (Correction correction : {Correction::Thesis, Correction::CentreInside}) {
      const std::string label = std::string("Polycube/") + name + "/" + std::to_string(resolution) +
                                "/" + std::string(correctionName(correction));
      benchmark::RegisterBenchmark(label.c_str(), [=](benchmark::State& state) {
        polycubeStage(state, name, resolution, correction);
      })->Unit(benchmark::kMillisecond);
    }
}

}  // namespace

int main(int argc, char** argv) {
  registerAll();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
