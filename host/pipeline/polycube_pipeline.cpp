#include "pipeline/polycube_pipeline.h"

#include <chrono>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/memory_budget.h"
#include "vk/context.h"
#include "voxelize/voxelize_gpu.h"

namespace polytile {

namespace {

class StepTimer {
 public:
  explicit StepTimer(std::vector<std::pair<std::string, double>>& timings) : timings_(timings) {}
  void finish(const std::string& step) {
    const auto now = std::chrono::steady_clock::now();
    timings_.emplace_back(step, std::chrono::duration<double, std::milli>(now - start_).count());
    start_ = now;
  }

 private:
  std::vector<std::pair<std::string, double>>& timings_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

uint64_t mismatchingWords(const VoxelBits& a, const VoxelBits& b) {
  if (a.dims != b.dims || a.words.size() != b.words.size()) return a.words.size() + b.words.size();
  uint64_t mismatches = 0;
  for (size_t i = 0; i < a.words.size(); ++i) mismatches += a.words[i] != b.words[i];
  return mismatches;
}

}  // namespace

PolycubeReport runPolycubePipeline(const Mesh& mesh, const PolycubePipelineOptions& options,
                                   gpu::Context* context) {
  PolycubeReport report;
  report.triangles = mesh.triangles.size();
  StepTimer timer(report.timings_ms);

  const Grid grid = makeGrid(meshBounds(mesh), options.grid);
  checkMemoryBudget(polycubeMemoryEstimate(grid), options.max_memory,
                    "a grid of " + std::to_string(grid.dims.x) + "x" + std::to_string(grid.dims.y) +
                        "x" + std::to_string(grid.dims.z) + " cubes");
  const SnappedMesh snapped = snapToLattice(mesh, grid);
  timer.finish("grid");

  const bool need_gpu = options.voxelizer == Voxelizer::Gpu || options.verify;
  if (need_gpu && !context) throw std::logic_error("runPolycubePipeline: GPU voxelizer without a context");
  Voxels voxels;
  if (options.voxelizer == Voxelizer::Gpu) {
    voxels = voxelizeGpu(*context, snapped, grid);
    report.device = context->deviceName();
  } else {
    voxels = voxelizeReference(snapped, grid);
    report.device = "cpu";
  }
  timer.finish("voxelize");
  if (options.verify) {
    const Voxels other = options.voxelizer == Voxelizer::Gpu ? voxelizeReference(snapped, grid)
                                                             : voxelizeGpu(*context, snapped, grid);
    report.gpu_cpu_mismatches = mismatchingWords(voxels.cubes, other.cubes) +
                                mismatchingWords(voxels.cells, other.cells);
    timer.finish("verify");
  }

  report.polycube = buildPolycube(mesh, grid, voxels, options.polycube);
  timer.finish("polycube");
  return report;
}

std::string polycubeStatsJson(const PolycubeReport& report, const PolycubePipelineOptions& options) {
  const Polycube& polycube = report.polycube;
  const PolycubeStats& stats = polycube.stats;
  nlohmann::ordered_json json;
  json["triangles"] = report.triangles;
  json["dims"] = {polycube.grid.dims.x, polycube.grid.dims.y, polycube.grid.dims.z};
  json["cube_size"] = polycube.grid.cube_size;
  json["origin"] = {polycube.grid.origin.x, polycube.grid.origin.y, polycube.grid.origin.z};
  json["device"] = report.device;
  json["correction"] = std::string(correctionName(options.polycube.correction));
  json["model_cubes"] = stats.model_cubes;
  json["filled_cubes"] = stats.filled_cubes;
  json["removed_by_correction"] = stats.removed_by_correction;
  json["handles_cut"] = stats.handles_cut;
  json["added_by_repair"] = stats.added_by_repair;
  json["trivial_cell_fixes"] = stats.trivial_cell_fixes;
  json["guarded_correction"] = stats.guarded_correction;
  json["cubes"] = stats.cubes;
  json["surface_faces"] = polycube.surface.faces.size();
  json["surface_edges"] = polycube.surface.edges.size();
  json["surface_vertices"] = polycube.surface.vertices.size();
  json["euler_characteristic"] = polycube.surface.eulerCharacteristic();
  json["nonmanifold_vertices_before_repair"] = stats.nonmanifold_before_repair;
  json["nonmanifold_vertices"] = stats.nonmanifold_vertices;
  nlohmann::ordered_json histogram;
  for (CellClass c : {CellClass::Corner3, CellClass::Edge4a, CellClass::Flat4b, CellClass::L5,
                      CellClass::Tripod6a, CellClass::Stair6b})
    histogram[std::string(cellClassName(c))] = stats.config_histogram[size_t(c)];
  json["config_histogram"] = histogram;
  json["model_cells"] = stats.model_cells;
  json["model_cells_trivial"] = stats.model_cells_trivial;
  json["model_area_in_trivial_cells"] = stats.model_area_in_trivial_cells;
  json["unmapped_surface_vertices"] = stats.unmapped_surface_vertices;
  if (report.gpu_cpu_mismatches) json["gpu_cpu_mismatches"] = *report.gpu_cpu_mismatches;
  nlohmann::ordered_json timings;
  double total = 0;
  for (const auto& [step, ms] : report.timings_ms) {
    timings[step] = ms;
    total += ms;
  }
  if (stats.winding_ms > 0) timings["winding_number"] = stats.winding_ms;  // part of "polycube"
  timings["total"] = total;
  json["timings_ms"] = timings;
  return json.dump(2) + "\n";
}

}  // namespace polytile
