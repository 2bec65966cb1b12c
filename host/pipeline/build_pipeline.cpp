#include "pipeline/build_pipeline.h"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <map>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/mesh_subdivision.h"

namespace polytile {

PolycellTables polycubeTables(const Polycube& polycube, const Mesh& mesh) {
  PolytileAsset geometry;
  geometry.grid = polycube.grid;
  geometry.occupancy = polycube.occupancy;
  geometry.surface = polycube.surface;
  geometry.faces.assign(geometry.surface.faces.size(), AssetFace{});
  return buildPolycellTables(geometry, &mesh);
}

double subdivisionEdgeFor(const BuildOptions& options) {
  if (options.optimization == Optimization::None) return 0.0;
  if (options.subdivision_edge >= 0.0) return options.subdivision_edge;
  return options.optimization == Optimization::Full ? kFullSubdivisionEdge : kRelaxSubdivisionEdge;
}

BuildReport runBuildPipeline(const Mesh& mesh, const Image& texture, const BuildOptions& options,
                             gpu::Context* context,
                             const std::function<void(size_t done, size_t total)>& progress) {
  // Check the texture against the tile geometry before the polycube's work.
  checkTextureFitsTiles(texture.width, texture.height, options.tiles.tile_size,
                        options.tiles.gutter);
  BuildReport report;
  report.polycube = runPolycubePipeline(mesh, options.polycube, context);
  report.tiles = buildTileSet(report.polycube.polycube.surface, texture, options.tiles,
                              &report.tile_timings, progress);
  runCoordinateStage(mesh, options, report);
  return report;
}

void runCoordinateStage(const Mesh& mesh, const BuildOptions& options, BuildReport& report) {
  report.subdivision_edge = subdivisionEdgeFor(options);
  report.subdivision_ms = 0.0;
  report.coarse_vertices = 0;
  const double cube_size = report.polycube.polycube.grid.cube_size;
  SubdividedMesh fine;
  if (report.subdivision_edge > 0.0) {
    const auto start = std::chrono::steady_clock::now();
    SubdivisionOptions subdivision;
    subdivision.max_edge = report.subdivision_edge * cube_size;
    fine.mesh = subdivideMesh(mesh, subdivision, nullptr, &fine.origins);
    report.subdivision_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  } else {
    fine.mesh = mesh;
  }
  report.polycube_positions.clear();
  report.coordinates = {};
  if (options.optimization != Optimization::None) {
    const PolycellTables tables = polycubeTables(report.polycube.polycube, fine.mesh);
    const auto start = std::chrono::steady_clock::now();
    PolycubeCoordinatesOptions coordinates =
        coordinatesOptionsFor(options.optimization, options.coordinates);
    // Full on two levels where it maps a subdivision: first the relaxation alone on the mesh
    // subdivided to edges kFullCoarseEdgeFactor times as long, whose coordinates, interpolated
    // at the finer mesh's vertices, are where that one's relaxation starts.
    std::vector<glm::vec3> coarse_start;
    if (options.optimization == Optimization::Full && report.subdivision_edge > 0.0) {
      SubdividedMesh coarse;
      SubdivisionOptions subdivision;
      subdivision.max_edge = kFullCoarseEdgeFactor * report.subdivision_edge * cube_size;
      coarse.mesh = subdivideMesh(mesh, subdivision, nullptr, &coarse.origins);
      PolycubeCoordinatesOptions relaxation = coordinates;
      relaxation.iterations = kFullCoarseIterations;
      relaxation.refinement_sweeps = 0;
      relaxation.repair_passes = 0;
      // No blend towards the raw positions: the finer level blends.
      relaxation.fine_edge = std::numeric_limits<double>::max() / 4;
      relaxation.coarse_edge = std::numeric_limits<double>::max() / 2;
      const std::vector<glm::vec3> coarse_positions =
          optimizePolycubeCoordinates(coarse.mesh, tables, relaxation);
      coarse_start = valuesAtSubdivision(mesh, coarse, coarse_positions, fine);
      coordinates.iterations = kFullIterations;
      report.coarse_vertices = coarse.mesh.positions.size();
    }
    report.polycube_positions = optimizePolycubeCoordinates(fine.mesh, tables, coordinates,
                                                            &report.coordinates, coarse_start);
    // With the coarser level's subdivision, relaxation and interpolation.
    report.coordinates.milliseconds =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  report.mapped_mesh = std::move(fine.mesh);
}

PolytileAsset makeAsset(const Mesh& mesh, const BuildReport& report, const BuildOptions& options) {
  const Polycube& polycube = report.polycube.polycube;
  const TileSet& tiles = report.tiles;
  PolytileAsset asset;
  AssetBuildParameters& p = asset.parameters;
  p.resolution = options.polycube.grid.cube_size > 0 ? 0 : options.polycube.grid.resolution;
  p.cube_size = polycube.grid.cube_size;
  p.correction = std::string(correctionName(options.polycube.polycube.correction));
  p.tile_size = tiles.tile_size;
  p.gutter = tiles.gutter;
  p.samples = options.tiles.colouring.pool_size;
  p.samples_per_axis = options.tiles.colouring.samples_per_axis;
  p.up_axis = options.tiles.colouring.up_axis;
  p.synthesis = std::string(synthesisName(options.tiles.synthesis.method));
  p.gradient_normalized = options.tiles.synthesis.gradient_normalized;
  p.seed = options.tiles.colouring.seed;
  asset.mesh = fingerprintMesh(mesh);
  asset.polycube_positions = report.polycube_positions;
  asset.optimization = std::string(optimizationName(options.optimization));
  asset.subdivision_edge = report.subdivision_edge;
  if (report.subdivision_edge > 0.0) asset.subdivided = fingerprintMesh(report.mapped_mesh);
  asset.grid = polycube.grid;
  asset.occupancy = polycube.occupancy;
  asset.surface = polycube.surface;
  return withTileSet(asset, tiles);
}

TileSetOptions tileSetOptionsOf(const PolytileAsset& asset, int threads) {
  const AssetBuildParameters& p = asset.parameters;
  TileSetOptions options;
  options.tile_size = asset.tile_size;
  options.gutter = asset.gutter;
  options.colouring.pool_size = p.samples;
  options.colouring.samples_per_axis = p.samples_per_axis;
  options.colouring.up_axis = p.up_axis;
  options.colouring.seed = p.seed;
  options.synthesis.method = parseSynthesis(p.synthesis);
  options.synthesis.gradient_normalized = p.gradient_normalized;
  options.synthesis.threads = threads;
  return options;
}

BuildOptions buildOptionsOf(const PolytileAsset& asset) {
  const AssetBuildParameters& p = asset.parameters;
  BuildOptions options;
  options.polycube.grid.resolution = p.resolution > 0 ? p.resolution : 32;
  options.polycube.grid.cube_size = p.resolution > 0 ? 0.0 : p.cube_size;
  if (!p.correction.empty()) options.polycube.polycube.correction = parseCorrection(p.correction);
  options.tiles = tileSetOptionsOf(asset);
  options.optimization =
      parseOptimization(asset.optimization.empty() ? "none" : asset.optimization);
  options.subdivision_edge = asset.subdivision_edge;
  return options;
}

Polycube polycubeOf(const PolytileAsset& asset) {
  Polycube polycube;
  polycube.grid = asset.grid;
  polycube.occupancy = asset.occupancy;
  polycube.surface = asset.surface;
  return polycube;
}

PolytileAsset withTileSet(const PolytileAsset& source, const TileSet& tiles) {
  PolytileAsset asset = source;
  asset.faces.clear();
  asset.faces.reserve(tiles.faces.size());
  for (const FaceTile& face : tiles.faces) asset.faces.push_back({face.tile, face.rotation});
  asset.tile_size = tiles.tile_size;
  asset.gutter = tiles.gutter;
  asset.mip_levels = tiles.mipLevels();
  asset.tile_count = uint32_t(tiles.tiles.size());
  asset.mip_texels.assign(size_t(asset.mip_levels), {});
  for (int level = 0; level < asset.mip_levels; ++level)
    for (const TileImage& tile : tiles.tiles) {
      const std::vector<uint8_t>& texels = tile.mips[size_t(level)];
      asset.mip_texels[size_t(level)].insert(asset.mip_texels[size_t(level)].end(), texels.begin(),
                                             texels.end());
    }
  return asset;
}

std::string buildStatsJson(const BuildReport& report, const BuildOptions& options) {
  nlohmann::ordered_json json =
      nlohmann::ordered_json::parse(polycubeStatsJson(report.polycube, options.polycube));
  const TileSet& tiles = report.tiles;
  json["distinct_tiles"] = tiles.tiles.size();
  json["tile_size"] = tiles.tile_size;
  json["gutter"] = tiles.gutter;
  json["mip_levels"] = tiles.mipLevels();
  json["tile_arrays"] = tiles.arrayCount();
  json["samples"] = options.tiles.colouring.pool_size;
  json["samples_per_axis"] = options.tiles.colouring.samples_per_axis;
  json["synthesis"] = std::string(synthesisName(options.tiles.synthesis.method));
  json["gradient_normalized"] = options.tiles.synthesis.gradient_normalized;
  json["naive"] = options.tiles.colouring.naive;
  json["seed"] = options.tiles.colouring.seed;
  json["up_axis"] = std::string(1, "xyz"[options.tiles.colouring.up_axis]);
  json["mean_seam_cost"] = tiles.mean_seam_cost;
  json["distinct_tiles_per_face"] =
      tiles.faces.empty() ? 0.0 : double(tiles.tiles.size()) / double(tiles.faces.size());
  json["optimization"] = std::string(optimizationName(options.optimization));
  json["optimization_iterations"] = report.coordinates.iterations;
  json["optimization_refinement_sweeps"] = report.coordinates.refinement_sweeps;
  json["optimization_repaired_vertices"] = report.coordinates.repaired_vertices;
  json["optimization_coarse_vertices"] = report.coarse_vertices;
  json["subdivision_edge"] = report.subdivision_edge;
  json["mapped_vertices"] = report.mapped_mesh.positions.size();
  json["mapped_triangles"] = report.mapped_mesh.triangles.size();
  nlohmann::ordered_json& timings = json["timings_ms"];
  const double total = timings["total"].get<double>();
  timings.erase("total");
  timings["samples"] = report.tile_timings.samples_ms;
  timings["edge_colouring"] = report.tile_timings.colouring_ms;
  // The subdivision is part of the optimization's time (and shown on its own).
  timings["subdivision"] = report.subdivision_ms;
  timings["optimization"] = report.subdivision_ms + report.coordinates.milliseconds;
  timings["tile_synthesis"] = report.tile_timings.synthesis_ms;
  timings["total"] = total + report.tile_timings.samples_ms + report.tile_timings.colouring_ms +
                     report.tile_timings.synthesis_ms + report.subdivision_ms +
                     report.coordinates.milliseconds;
  return json.dump(2) + "\n";
}

namespace {

// PNG rows run top-down; tiles and faces bottom-up.
Image tileImage(const TileImage& tile) {
  Image image;
  image.width = image.height = tile.size;
  image.rgba.resize(size_t(tile.size) * size_t(tile.size) * 4);
  for (int y = 0; y < tile.size; ++y)
    std::copy_n(&tile.mips[0][size_t(y) * size_t(tile.size) * 4], size_t(tile.size) * 4,
                &image.rgba[size_t(tile.size - 1 - y) * size_t(tile.size) * 4]);
  return image;
}

}  // namespace

void dumpTiles(const TileSet& tiles, const std::string& directory) {
  std::filesystem::create_directories(directory);
  for (size_t t = 0; t < tiles.tiles.size(); ++t) {
    char name[32];
    std::snprintf(name, sizeof name, "tile_%04zu.png", t);
    writePng(std::filesystem::path(directory) / name, tileImage(tiles.tiles[t]));
  }
}

void dumpNet(const TileSet& tiles, const PolycubeSurface& surface, const std::string& png_path,
             int max_cubes) {
  // Faces by cube, then the cubes with the most surface faces first.
  std::map<std::tuple<int, int, int>, std::array<int, 6>> cubes;
  for (size_t f = 0; f < surface.faces.size(); ++f) {
    const glm::ivec3 c = surface.faces[f].cube;
    auto [it, inserted] = cubes.try_emplace({c.z, c.y, c.x});
    if (inserted) it->second.fill(-1);
    it->second[size_t(surface.faces[f].direction)] = int(f);
  }
  std::vector<std::array<int, 6>> chosen;
  for (const auto& [cube, faces] : cubes) chosen.push_back(faces);
  std::stable_sort(chosen.begin(), chosen.end(), [](const auto& a, const auto& b) {
    return std::count(a.begin(), a.end(), -1) < std::count(b.begin(), b.end(), -1);
  });
  if (chosen.size() > size_t(max_cubes)) chosen.resize(size_t(max_cubes));

  const int t = tiles.tile_size, columns = 4;
  const int cross_w = 4 * t + t / 2, cross_h = 3 * t + t / 2;
  const int rows = int((chosen.size() + columns - 1) / columns);
  Image image;
  image.width = columns * cross_w;
  image.height = std::max(1, rows) * cross_h;
  image.rgba.assign(size_t(image.width) * size_t(image.height) * 4, 24);
  // Net cells: (direction, column, row from the top, right axis, up axis) for a y-up cross.
  struct Cell {
    Direction direction;
    int column, row;
    glm::ivec3 right, up;
  };
  const Cell cells[6] = {{Direction::NegX, 0, 1, {0, 0, 1}, {0, 1, 0}},
                         {Direction::PosZ, 1, 1, {1, 0, 0}, {0, 1, 0}},
                         {Direction::PosX, 2, 1, {0, 0, -1}, {0, 1, 0}},
                         {Direction::NegZ, 3, 1, {-1, 0, 0}, {0, 1, 0}},
                         {Direction::PosY, 1, 0, {1, 0, 0}, {0, 0, -1}},
                         {Direction::NegY, 1, 2, {1, 0, 0}, {0, 0, 1}}};
  auto dot = [](glm::ivec3 a, glm::ivec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; };
  for (size_t c = 0; c < chosen.size(); ++c) {
    const int origin_x = int(c % columns) * cross_w + t / 4, origin_y = int(c / columns) * cross_h + t / 4;
    for (const Cell& cell : cells) {
      const int face = chosen[c][size_t(cell.direction)];
      if (face < 0) continue;
      const FaceFrame& frame = tiles.colouring.face_frames[size_t(face)];
      for (int py = 0; py < t; ++py)
        for (int px = 0; px < t; ++px) {
          // Net position (px, py) from the cell's bottom-left, along right and up.
          const int along_u = dot(cell.right, frame.u) * (2 * px + 1) + dot(cell.up, frame.u) * (2 * py + 1);
          const int along_v = dot(cell.right, frame.v) * (2 * px + 1) + dot(cell.up, frame.v) * (2 * py + 1);
          const int i = along_u > 0 ? (along_u - 1) / 2 : t - 1 - (-along_u - 1) / 2;
          const int j = along_v > 0 ? (along_v - 1) / 2 : t - 1 - (-along_v - 1) / 2;
          const glm::u8vec4 texel = faceTexel(tiles, uint32_t(face), 0, i, j);
          const int x = origin_x + cell.column * t + px;
          const int y = origin_y + cell.row * t + (t - 1 - py);
          uint8_t* out = &image.rgba[(size_t(y) * size_t(image.width) + size_t(x)) * 4];
          out[0] = texel.r, out[1] = texel.g, out[2] = texel.b, out[3] = 255;
        }
    }
  }
  for (size_t i = 3; i < image.rgba.size(); i += 4) image.rgba[i] = 255;
  writePng(png_path, image);
}

}  // namespace polytile
