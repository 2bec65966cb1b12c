// The GPU voxelizer (on whatever device the Context picks; lavapipe here) against the CPU
// reference, in the same run, on bunny, spot and teapot at resolutions 64 and 256. Both
// lattices per iteration; counters: triangles/s and touched voxels (cubes + cells)/s.
//   voxelize_cpu/...       voxelizeReference, single-threaded.
//   cells_exact/...        voxelizeReference of the dual cells alone, and beside it
//   cells_margin/...       voxelizeWithMargin (1 unit), as the lookup tables build them.
//   voxelize_gpu/...       voxelizeGpu on one Context kept across iterations (the pipeline is
//                          built once), fresh buffers and results every call.
//   voxelize_gpu_warm/...  one GpuVoxelizer and one result kept across iterations: buffers
//                          and result storage are reused, as a program that voxelizes
//                          repeatedly (the viewer) does.
//   voxelize_gpu_cold/...  a CLI-like single call: a new Context (device, pipeline: lavapipe
//                          compiles the shader with LLVM) and one voxelizeGpu per iteration.
// Wall-clock time is what counts (UseRealTime); the GPU rows' CPU column is the whole
// process's CPU time, lavapipe's worker threads included, which shows the work done even on a
// busy machine. Run with --benchmark_repetitions=5 --benchmark_report_aggregates_only=true.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "core/grid.h"
#include "io/mesh_io.h"
#include "vk/context.h"
#include "voxelize/voxelize.h"
#include "voxelize/voxelize_gpu.h"

namespace {

using namespace polytile;

struct Input {
  SnappedMesh mesh;
  Grid grid;
};

Input prepare(const std::string& name, int resolution) {
  const Mesh mesh = loadMesh(std::string(POLYTILE_SHARED_ASSETS) + "/meshes/" + name + ".obj");
  const Grid grid = makeGrid(meshBounds(mesh), {.resolution = resolution});
  return {snapToLattice(mesh, grid), grid};
}

void setCounters(benchmark::State& state, const Input& input, const Voxels& voxels) {
  const double iterations = double(state.iterations());
  state.counters["triangles/s"] = benchmark::Counter(
      double(input.mesh.triangles.size()) * iterations, benchmark::Counter::kIsRate);
  state.counters["cubes/s"] =
      benchmark::Counter(double(voxels.cubes.count() + voxels.cells.count()) * iterations,
                         benchmark::Counter::kIsRate);
}

void voxelizeCpu(benchmark::State& state, const Input& input) {
  Voxels voxels;
  for (auto _ : state) {
    voxels = voxelizeReference(input.mesh, input.grid);
    benchmark::DoNotOptimize(voxels.cubes.words.data());
  }
  setCounters(state, input, voxels);
}

void voxelizeCells(benchmark::State& state, const Input& input, int64_t margin) {
  VoxelBits cells;
  for (auto _ : state) {
    cells = voxelizeWithMargin(input.mesh, input.grid, Lattice::Cells, margin);
    benchmark::DoNotOptimize(cells.words.data());
  }
  state.counters["cells"] = double(cells.count());
}

void voxelizeOnGpu(benchmark::State& state, gpu::Context& context, const Input& input) {
  Voxels voxels = voxelizeGpu(context, input.mesh, input.grid);  // builds the pipeline once
  for (auto _ : state) {
    voxels = voxelizeGpu(context, input.mesh, input.grid);
    benchmark::DoNotOptimize(voxels.cubes.words.data());
  }
  setCounters(state, input, voxels);
}

void voxelizeGpuWarm(benchmark::State& state, gpu::Context& context, const Input& input) {
  GpuVoxelizer voxelizer(context);
  Voxels voxels;
  voxelizer.voxelize(input.mesh, input.grid, {}, voxels);  // buffers, pipeline
  for (auto _ : state) {
    voxelizer.voxelize(input.mesh, input.grid, {}, voxels);
    benchmark::DoNotOptimize(voxels.cubes.words.data());
  }
  setCounters(state, input, voxels);
}

void voxelizeGpuCold(benchmark::State& state, const Input& input) {
  Voxels voxels;
  for (auto _ : state) {
    gpu::Context context;
    voxels = voxelizeGpu(context, input.mesh, input.grid);
    benchmark::DoNotOptimize(voxels.cubes.words.data());
  }
  setCounters(state, input, voxels);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  try {
    gpu::Context context;
    benchmark::AddCustomContext("vulkan_device", std::string(context.deviceName()));
    std::vector<std::unique_ptr<Input>> inputs;
    for (const char* name : {"bunny", "spot", "teapot"})
      for (int resolution : {64, 256}) {
        inputs.push_back(std::make_unique<Input>(prepare(name, resolution)));
        const Input& input = *inputs.back();
        const std::string suffix = std::string(name) + "/" + std::to_string(resolution);
        benchmark::RegisterBenchmark(
            ("voxelize_cpu/" + suffix).c_str(),
            [&input](benchmark::State& state) { voxelizeCpu(state, input); })
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
        for (int64_t margin : {0, 1})
          benchmark::RegisterBenchmark(
              ((margin ? "cells_margin/" : "cells_exact/") + suffix).c_str(),
              [&input, margin](benchmark::State& state) { voxelizeCells(state, input, margin); })
              ->Unit(benchmark::kMillisecond)
              ->UseRealTime();
        benchmark::RegisterBenchmark(
            ("voxelize_gpu/" + suffix).c_str(),
            [&input, &context](benchmark::State& state) { voxelizeOnGpu(state, context, input); })
            ->Unit(benchmark::kMillisecond)
            ->MeasureProcessCPUTime()
            ->UseRealTime();
        benchmark::RegisterBenchmark(
            ("voxelize_gpu_warm/" + suffix).c_str(),
            [&input, &context](benchmark::State& state) { voxelizeGpuWarm(state, context, input); })
            ->Unit(benchmark::kMillisecond)
            ->MeasureProcessCPUTime()
            ->UseRealTime();  // the calling thread mostly waits on the GPU's fence
        if (resolution == 256)
          benchmark::RegisterBenchmark(
              ("voxelize_gpu_cold/" + suffix).c_str(),
              [&input](benchmark::State& state) { voxelizeGpuCold(state, input); })
              ->Unit(benchmark::kMillisecond)
              ->MeasureProcessCPUTime()
              ->UseRealTime();
      }
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
  } catch (const std::exception& error) {
    std::fprintf(stderr, "bench_voxelize: %s\n", error.what());
    return 1;
  }
  return 0;
}
