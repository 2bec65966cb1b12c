#pragma once
// The viewer's rebuilds, off the render thread: one job at a time on a worker thread, with
// its progress readable while it runs. A job that changes only the texture, the seed or the
// tile options reuses the current polycube (and its polycube coordinates); a new cube size
// rebuilds everything. The worker voxelizes with the CPU reference (bit-identical to the GPU
// voxelizer, tested), so it never shares the render thread's Vulkan queue.
#include <cstddef>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "asset/asset.h"
#include "core/mesh.h"
#include "io/image_io.h"
#include "mapping/polycell_map.h"
#include "pipeline/build_pipeline.h"

namespace polytile {

enum class RebuildKind {
  Everything,  // polycube, coordinates and tiles (a new cube size)
  Tiles,       // new tiles on the current polycube (texture, seed, tile size, synthesis)
  Naive,       // the naive ablation's unmatched tiles on the current polycube
};

struct RebuildRequest {
  RebuildKind kind = RebuildKind::Tiles;
  BuildOptions options;  // the whole build's options; Tiles and Naive use options.tiles
  Image texture;
  std::string texture_name;  // shown in the panel
};

struct RebuildResult {
  RebuildRequest request;
  PolytileAsset asset;    // empty when error is set
  PolycellTables tables;  // its lookup tables, built on the worker too
  Mesh mapped_mesh;       // the mesh it maps (assetMesh), made on the worker too
  std::vector<std::pair<std::string, double>> timings_ms;  // stage timings, in order
  double total_ms = 0.0;
  std::string error;  // non-empty: the build failed, with this message
};

struct RebuildProgress {
  bool running = false;
  std::string stage;  // "polycube", "tiles", ...
  size_t done = 0, total = 0;
};

class Rebuilder {
 public:
  // `mesh` must outlive the Rebuilder. `asset` is the current build (of `mesh`) and
  // `mapped_mesh` the mesh it maps (assetMesh): Tiles and Naive jobs reuse its polycube, its
  // polycube coordinates and that mesh.
  Rebuilder(const Mesh& mesh, const PolytileAsset& asset, Mesh mapped_mesh);
  // Waits for a running job (tile synthesis cannot be cut short).
  ~Rebuilder();
  Rebuilder(const Rebuilder&) = delete;
  Rebuilder& operator=(const Rebuilder&) = delete;

  // Starts `request` on the worker; false (nothing started) while a job runs or its result
  // has not been taken.
  bool start(RebuildRequest request);
  bool busy() const;
  bool hasResult() const;  // a finished job's result waits to be taken
  RebuildProgress progress() const;
  // The finished job's result, once; nullopt while running or idle.
  std::optional<RebuildResult> take();

 private:
  void run(RebuildRequest request);

  const Mesh& mesh_;
  // Worker-owned while a job runs: the polycube that Tiles and Naive jobs reuse.
  Polycube polycube_;
  std::vector<glm::vec3> polycube_positions_;
  Optimization polycube_optimization_ = Optimization::None;  // what made polycube_positions_
  Mesh mapped_mesh_;               // the mesh they belong to (the mesh or its subdivision)
  double subdivision_edge_ = 0.0;  // and its subdivision edge, in cubes
  mutable std::mutex mutex_;
  RebuildProgress progress_;
  std::optional<RebuildResult> result_;
  std::thread worker_;
};

}  // namespace polytile
