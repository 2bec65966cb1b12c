#include "viewer/rebuild.h"

#include <chrono>

#include "core/error.h"
#include "mapping/polycube_coordinates.h"
#include "polycube/polycube.h"
#include "wang/tile_synthesis.h"

namespace polytile {

namespace {
double millisecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}
}  // namespace

Rebuilder::Rebuilder(const Mesh& mesh, const PolytileAsset& asset, Mesh mapped_mesh)
    : mesh_(mesh),
      polycube_(polycubeOf(asset)),
      polycube_positions_(asset.polycube_positions),
      polycube_optimization_(
          parseOptimization(asset.optimization.empty() ? "none" : asset.optimization)),
      mapped_mesh_(std::move(mapped_mesh)),
      subdivision_edge_(asset.subdivision_edge) {}

Rebuilder::~Rebuilder() {
  if (worker_.joinable()) worker_.join();
}

bool Rebuilder::start(RebuildRequest request) {
  {
    std::lock_guard lock(mutex_);
    if (progress_.running || result_) return false;
    progress_ = {true, "starting", 0, 0};
  }
  if (worker_.joinable()) worker_.join();  // finished: its result was taken
  worker_ =
      std::thread([this, request = std::move(request)]() mutable { run(std::move(request)); });
  return true;
}

bool Rebuilder::busy() const {
  std::lock_guard lock(mutex_);
  return progress_.running;
}

bool Rebuilder::hasResult() const {
  std::lock_guard lock(mutex_);
  return result_.has_value();
}

RebuildProgress Rebuilder::progress() const {
  std::lock_guard lock(mutex_);
  return progress_;
}

std::optional<RebuildResult> Rebuilder::take() {
  std::lock_guard lock(mutex_);
  std::optional<RebuildResult> taken = std::move(result_);
  result_.reset();
  return taken;
}

void Rebuilder::run(RebuildRequest request) {
  const auto start = std::chrono::steady_clock::now();
  RebuildResult result;
  const auto stage = [&](const char* name) {
    std::lock_guard lock(mutex_);
    progress_.stage = name;
    progress_.done = progress_.total = 0;
  };
  const auto tile_progress = [&](size_t done, size_t total) {
    std::lock_guard lock(mutex_);
    progress_.stage = "tiles";
    progress_.done = done;
    progress_.total = total;
  };
  try {
    BuildOptions options = request.options;
    options.polycube.voxelizer = Voxelizer::Cpu;
    options.polycube.verify = false;
    if (request.kind == RebuildKind::Naive) options.tiles.colouring.naive = true;
    BuildReport report;
    if (request.kind == RebuildKind::Everything) {
      stage("polycube");
      report = runBuildPipeline(mesh_, request.texture, options, nullptr, tile_progress);
      result.timings_ms = report.polycube.timings_ms;
      polycube_ = report.polycube.polycube;
      polycube_positions_ = report.polycube_positions;
      polycube_optimization_ = options.optimization;
      mapped_mesh_ = report.mapped_mesh;
      subdivision_edge_ = report.subdivision_edge;
      result.timings_ms.emplace_back("coordinates",
                                     report.subdivision_ms + report.coordinates.milliseconds);
    } else {
      stage("tiles");
      report.polycube.polycube = polycube_;
      report.polycube_positions = polycube_positions_;
      report.mapped_mesh = mapped_mesh_;
      report.subdivision_edge = subdivision_edge_;
      // The reused coordinates decide the asset's optimization, whatever the request says.
      options.optimization =
          polycube_positions_.empty() ? Optimization::None : polycube_optimization_;
      report.tiles = buildTileSet(polycube_.surface, request.texture, options.tiles,
                                  &report.tile_timings, tile_progress);
    }
    result.timings_ms.emplace_back("tile_samples", report.tile_timings.samples_ms);
    result.timings_ms.emplace_back("tile_colouring", report.tile_timings.colouring_ms);
    result.timings_ms.emplace_back("tile_synthesis", report.tile_timings.synthesis_ms);
    stage("asset");
    result.asset = makeAsset(mesh_, report, options);
    stage("tables");
    result.tables = buildPolycellTables(result.asset, &report.mapped_mesh);
    result.mapped_mesh = std::move(report.mapped_mesh);
    request.options = options;
  } catch (const std::exception& error) {
    result.error = error.what();
  }
  result.total_ms = millisecondsSince(start);
  result.request = std::move(request);
  std::lock_guard lock(mutex_);
  result_ = std::move(result);
  progress_.running = false;
}

}  // namespace polytile
