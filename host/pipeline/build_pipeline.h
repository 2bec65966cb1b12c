#pragma once
// `polytile build`: polycube, Wang tiles, and the asset that holds both.
#include <functional>
#include <string>

#include "asset/asset.h"
#include "io/image_io.h"
#include "mapping/polycube_coordinates.h"
#include "pipeline/polycube_pipeline.h"
#include "wang/tile_set.h"

namespace polytile {

struct BuildOptions {
  PolycubePipelineOptions polycube;
  TileSetOptions tiles;
  // Per-vertex polycube coordinates stored in the asset (_POLYTILE_POS); None keeps raw
  // positions.
  Optimization optimization = Optimization::Relax;
  PolycubeCoordinatesOptions coordinates;
  // The coordinates belong to the mesh subdivided to edges of at most this many cubes
  // (subdivideMesh); 0 = the mesh itself, < 0 = the optimization's default
  // (subdivisionEdgeFor). Ignored with Optimization::None.
  double subdivision_edge = -1.0;
};

// Optimization::Full maps the mesh subdivided to edges of at most this many cubes: a linear
// attribute across a triangle can follow the polycube surface only within about a cube.
inline constexpr double kFullSubdivisionEdge = 0.3;
// Optimization::Full relaxes first on the mesh subdivided to edges this many times as long
// (kFullCoarseIterations there, then kFullIterations on the finer one: runCoordinateStage).
inline constexpr double kFullCoarseEdgeFactor = 2.0;
// Optimization::Relax maps the mesh subdivided to edges of at most 0.55 cubes: a triangle
// across a polycube edge then bends over it within the half cube or so its attribute can
// follow. Measured with relax over the shared meshes at 32 and 64 (medians of seeds 1-3):
// edges of half a cube against a cube's (with the 10 iterations and 2 sweeps that took then,
// no repair) met every distortion goal on 18 pairs against 7, mean p95 2.003 -> 1.614, mean
// compressed area 0.202% -> 0.150%, mean of the anisotropy means 1.457 -> 1.357 (sphere at
// 32: 1.33 / 1.94 -> 1.25 / 1.54). With the repair pass (kRelaxRepairPasses), edges of 0.5 /
// 0.55 / 0.6 cubes meet them on 20 pairs each, mean p95 1.616 / 1.635 / 1.665, mean compressed
// area 0.063% / 0.062% / 0.072%, and take the teapot at 32 1.09x / 0.97x / 0.82x its tile
// synthesis (23k / 20k / 17k vertices). Edges of 0.7 cubes lose the sphere and the fish
// (p95 1.91, 1.81 at 64).
inline constexpr double kRelaxSubdivisionEdge = 0.55;
// The subdivision edge (cubes, 0 = none) that `options` build with.
double subdivisionEdgeFor(const BuildOptions& options);

struct BuildReport {
  PolycubeReport polycube;
  TileSet tiles;
  TileSetTimings tile_timings;
  std::vector<glm::vec3> polycube_positions;  // empty with Optimization::None
  PolycubeCoordinatesStats coordinates;
  // The mesh the positions belong to: the input, or its subdivision (subdivision_edge > 0).
  Mesh mapped_mesh;
  double subdivision_edge = 0.0;  // cubes
  double subdivision_ms = 0.0;
  // Vertices of the coarser level Optimization::Full relaxes first (0: none).
  size_t coarse_vertices = 0;
};

// The polycell lookup tables of a polycube alone (no tiles: every face reads tile 0), with the
// fallback records of `mesh`, the mesh it was built from: what the polycube coordinates are
// optimized through.
PolycellTables polycubeTables(const Polycube& polycube, const Mesh& mesh);

// Runs the polycube pipeline, then the tile set on its surface, then the polycube coordinates
// (runCoordinateStage). progress(done, total) reports tile synthesis on the calling thread.
BuildReport runBuildPipeline(const Mesh& mesh, const Image& texture, const BuildOptions& options,
                             gpu::Context* context,
                             const std::function<void(size_t done, size_t total)>& progress = {});

// The polycube coordinates of report.polycube for `mesh` with options.optimization (and its
// subdivision, subdivisionEdgeFor): sets mapped_mesh, subdivision_edge, subdivision_ms,
// polycube_positions, coordinates (its time that of both levels, the lookup tables' not) and
// coarse_vertices. Optimization::Full on a subdivision runs on two levels (kFullCoarseEdgeFactor).
// Another optimization of a finished build runs this alone.
void runCoordinateStage(const Mesh& mesh, const BuildOptions& options, BuildReport& report);

// The asset of a finished build (copies the tiles' texels into per-level arrays).
PolytileAsset makeAsset(const Mesh& mesh, const BuildReport& report, const BuildOptions& options);

// The tile options an asset was built with (its AssetBuildParameters), for rebuilding tiles
// on its polycube: the naive ablation, another seed.
TileSetOptions tileSetOptionsOf(const PolytileAsset& asset, int threads = 0);

// The whole build's options an asset was made with (its AssetBuildParameters: grid,
// correction, tiles, optimization), for rebuilding it with some of them changed.
BuildOptions buildOptionsOf(const PolytileAsset& asset);
// The asset's polycube as the polycube stage makes it (grid, occupancy, surface).
Polycube polycubeOf(const PolytileAsset& asset);

// `asset` with its faces' tiles replaced by `tiles` (built on asset.surface).
PolytileAsset withTileSet(const PolytileAsset& asset, const TileSet& tiles);

// Stats JSON of a build: the polycube keys plus the tile keys (docs/stats.md).
std::string buildStatsJson(const BuildReport& report, const BuildOptions& options);

// Debug pictures: every stored tile (level 0 with its gutter) as DIR/tile_NNNN.png, and a
// picture of up to `max_cubes` cubes unfolded as crosses (+y above, -y below, the side faces
// -x +z +x -z in a row), each face showing its tile as the face reads it.
void dumpTiles(const TileSet& tiles, const std::string& directory);
void dumpNet(const TileSet& tiles, const PolycubeSurface& surface, const std::string& png_path,
             int max_cubes = 32);

}  // namespace polytile
