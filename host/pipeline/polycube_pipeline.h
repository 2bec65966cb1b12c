#pragma once
// The polycube stages chained as `polytile polycube` and `polytile demo` run them: grid,
// voxelization (GPU or CPU reference), polycube, with timings and a stats report.
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/grid.h"
#include "core/mesh.h"
#include "polycube/polycube.h"

namespace polytile {

namespace gpu {
class Context;
}

enum class Voxelizer { Gpu, Cpu };

struct PolycubePipelineOptions {
  GridOptions grid;
  PolycubeOptions polycube;
  Voxelizer voxelizer = Voxelizer::Gpu;
  bool verify = false;      // also run the other voxelizer and count mismatching words
  uint64_t max_memory = 0;  // bytes; 0 = half of the machine's RAM
};

struct PolycubeReport {
  Polycube polycube;
  uint64_t triangles = 0;
  std::string device;  // Vulkan device that voxelized, or "cpu"
  std::vector<std::pair<std::string, double>> timings_ms;  // in pipeline order
  std::optional<uint64_t> gpu_cpu_mismatches;              // set with verify
};

// Runs the stages on a validated mesh. `context` may be null when options.voxelizer is Cpu
// and verify is off. Throws polytile::Error for grids over the memory budget.
PolycubeReport runPolycubePipeline(const Mesh& mesh, const PolycubePipelineOptions& options,
                                   gpu::Context* context);

// The report as the JSON document `--stats` writes (keys documented in docs/stats.md).
std::string polycubeStatsJson(const PolycubeReport& report, const PolycubePipelineOptions& options);

}  // namespace polytile
