// polytile command line: parses arguments, calls the library, maps failures to exit codes
// (0 success, 1 a polytile::Error the user can act on, 2 bad usage, 3 an internal error).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/interrupt.h"
#include "core/memory_budget.h"
#include "eval/evaluate.h"
#include "export/gltf_export.h"
#include "io/mesh_io.h"
#include <unistd.h>

#include "io/image_io.h"
#include "mapping/polycube_coordinates.h"
#include "pipeline/build_pipeline.h"
#include "pipeline/polycube_pipeline.h"
#include "pipeline/render_pipeline.h"
#include "vk/context.h"
#if POLYTILE_HAS_VIEWER
#include "viewer/viewer.h"
#endif

namespace fs = std::filesystem;
using namespace polytile;

namespace {

struct CommonOptions {
  std::string device;
  std::string stats_path;
  std::string max_memory;
};

struct PolycubeCommand {
  std::string mesh_path;
  std::string output_path;
  int resolution = 32;
  double cube_size = 0;
  std::string correction = "centre-inside";
  bool verify = false;
  bool cpu = false;
};

struct BuildCommand {
  std::string texture_path;
  int tile_size = 64;
  int gutter = 8;
  int samples = 4;
  int samples_per_axis = 2;
  std::string synthesis = "graphcut";
  bool gradient_normalized = false;
  uint64_t seed = 1;
  std::string up = "y";
  bool naive = false;
  std::string optimize = "relax";
  std::string subdivide = "auto";
  int threads = 0;
  std::string dump_tiles;
  std::string dump_net;
};

void addCommonOptions(CLI::App& command, CommonOptions& common, bool stats = true) {
  command.add_option("--device", common.device,
                     "Vulkan device: a case-insensitive part of its name (default: a GPU if "
                     "present, else lavapipe)");
  if (stats) command.add_option("--stats", common.stats_path, "write statistics as JSON to FILE");
  command.add_option("--max-memory", common.max_memory,
                     "refuse work that needs more memory than this (e.g. 8G; default: half the RAM)");
}

void addPolycubeOptions(CLI::App& command, PolycubeCommand& options) {
  auto* resolution = command.add_option("--resolution", options.resolution,
                                        "cubes along the longest axis of the bounding box")
                         ->check(CLI::Range(1, kMaxResolution));
  auto* cube_size = command.add_option("--cube-size", options.cube_size,
                                       "cube edge length in model units (instead of --resolution)")
                        ->check(CLI::PositiveNumber);
  resolution->excludes(cube_size);
  command.add_option("--correction", options.correction,
                     "polycube correction: none, thesis or centre-inside")
      ->check(CLI::IsMember({"none", "thesis", "centre-inside"}));
  command.add_flag("--cpu", options.cpu, "voxelize with the CPU reference instead of the GPU");
  command.add_flag("--verify", options.verify,
                   "also voxelize with the other implementation and report gpu_cpu_mismatches");
}

void addBuildOptions(CLI::App& command, BuildCommand& options, bool texture_required = true) {
  auto* texture = command.add_option("--texture", options.texture_path, "sample image (PNG, JPEG, TGA, BMP)");
  if (texture_required) texture->required();
  command.add_option("--tile-size", options.tile_size, "tile size T in texels (a multiple of the gutter)");
  command.add_option("--gutter", options.gutter, "gutter G in texels (a power of two, T >= 4G)");
  command.add_option("--samples", options.samples, "diamond samples in the pool");
  command.add_option("--samples-per-axis", options.samples_per_axis,
                     "samples drawn from the pool for each edge axis group");
  command.add_option("--synthesis", options.synthesis, "seam synthesis: graphcut or quilt")
      ->check(CLI::IsMember({"graphcut", "quilt"}));
  command.add_flag("--gradient-normalized", options.gradient_normalized,
                   "graph cut: normalize seam costs by the colour gradients");
  command.add_option("--seed", options.seed, "random seed (same seed, same asset)");
  command.add_option("--up", options.up, "the up axis side faces keep texture upright to: x, y or z")
      ->check(CLI::IsMember({"x", "y", "z"}));
  command.add_flag("--naive", options.naive,
                   "ablation: independent random slots per face (tiles do not match; shows seams)");
  command
      .add_option("--optimize", options.optimize,
                  "polycube coordinates per mesh vertex: relax (low distortion), full (lower "
                  "still, on the mesh subdivided finer: some 8x the time) or none (map the raw "
                  "positions)")
      ->check(CLI::IsMember({"none", "relax", "full"}));
  command.add_option("--subdivide", options.subdivide,
                     "map the mesh subdivided to edges of at most CUBES cubes (the coordinates, "
                     "the render and the export use it): auto (0.3 with full, 0.55 with relax), "
                     "off, or CUBES");
  command.add_option("--threads", options.threads, "worker threads (default: all cores)");
  command.add_option("--dump-tiles", options.dump_tiles, "write every tile as a PNG into DIR");
  command.add_option("--dump-net", options.dump_net, "write an unfolded picture of tiled cubes (PNG)");
}

PolycubePipelineOptions pipelineOptions(const PolycubeCommand& command, const CommonOptions& common) {
  PolycubePipelineOptions options;
  options.grid.resolution = command.resolution;
  options.grid.cube_size = command.cube_size;
  options.polycube.correction = parseCorrection(command.correction);
  options.voxelizer = command.cpu ? Voxelizer::Cpu : Voxelizer::Gpu;
  options.verify = command.verify;
  options.max_memory = common.max_memory.empty() ? 0 : parseByteSize(common.max_memory);
  return options;
}

// --subdivide: auto -> -1 (the optimization's default), off -> 0, else a length in cubes.
double parseSubdivision(const std::string& text) {
  if (text == "auto") return -1.0;
  if (text == "off") return 0.0;
  size_t end = 0;
  double cubes = 0.0;
  try {
    cubes = std::stod(text, &end);
  } catch (const std::exception&) {
    end = 0;
  }
  if (end != text.size() || !(cubes >= 0.05 && cubes <= 64.0))
    throw Error("--subdivide must be auto, off or a length in cubes in [0.05, 64], not '" + text +
                "'");
  return cubes;
}

BuildOptions buildOptions(const PolycubeCommand& polycube, const BuildCommand& command,
                          const CommonOptions& common) {
  BuildOptions options;
  options.polycube = pipelineOptions(polycube, common);
  options.polycube.polycube.threads = command.threads;
  options.tiles.tile_size = command.tile_size;
  options.tiles.gutter = command.gutter;
  options.tiles.colouring.pool_size = command.samples;
  options.tiles.colouring.samples_per_axis = command.samples_per_axis;
  options.tiles.colouring.up_axis = int(command.up[0] - 'x');
  options.tiles.colouring.seed = command.seed;
  options.tiles.colouring.naive = command.naive;
  options.tiles.synthesis.method = parseSynthesis(command.synthesis);
  options.tiles.synthesis.gradient_normalized = command.gradient_normalized;
  options.tiles.synthesis.threads = command.threads;
  options.optimization = parseOptimization(command.optimize);
  options.coordinates.threads = command.threads;
  options.subdivision_edge = parseSubdivision(command.subdivide);
  return options;
}

// "\rsynthesizing tiles 120/640" on a terminal; nothing otherwise.
std::function<void(size_t, size_t)> progressBar(const char* what) {
  if (!::isatty(STDERR_FILENO)) return {};
  return [what](size_t done, size_t total) {
    const int width = 30;
    const int filled = total ? int(double(done) / double(total) * width) : width;
    std::cerr << "\r" << what << " [" << std::string(size_t(filled), '#')
              << std::string(size_t(width - filled), ' ') << "] " << done << "/" << total
              << (done == total ? "\n" : "") << std::flush;
  };
}

std::unique_ptr<gpu::Context> makeContext(const CommonOptions& common, bool needed) {
  if (!needed) return nullptr;
  gpu::ContextOptions options;
  options.device = common.device;
  return std::make_unique<gpu::Context>(options);
}

void writeStats(const std::string& path, const std::string& json) {
  if (!path.empty()) writeFileAtomically(path, json);
}

void checkOutputDirectory(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  if (!parent.empty() && !fs::is_directory(parent))
    throw Error("cannot write " + path + ": folder " + parent.string() + " does not exist");
}

void summarize(const PolycubeReport& report) {
  const PolycubeStats& stats = report.polycube.stats;
  const glm::ivec3 dims = report.polycube.grid.dims;
  std::cout << "polycube: " << stats.cubes << " cubes, " << report.polycube.surface.faces.size()
            << " faces, euler " << report.polycube.surface.eulerCharacteristic() << ", grid "
            << dims.x << "x" << dims.y << "x" << dims.z << " on " << report.device << "\n"
            << "  model area in trivial cells " << 100.0 * stats.model_area_in_trivial_cells
            << " %, unmapped surface vertices " << stats.unmapped_surface_vertices
            << ", non-manifold vertices " << stats.nonmanifold_vertices << "\n";
  double total = 0;
  for (const auto& [step, ms] : report.timings_ms) total += ms;
  std::cout << "  " << total << " ms\n";
}

int runPolycube(const PolycubeCommand& command, const CommonOptions& common) {
  const PolycubePipelineOptions options = pipelineOptions(command, common);
  checkOutputDirectory(command.output_path);
  if (!common.stats_path.empty()) checkOutputDirectory(common.stats_path);
  const Mesh mesh = loadMesh(command.mesh_path);
  auto context = makeContext(common, options.voxelizer == Voxelizer::Gpu || options.verify);
  const PolycubeReport report = runPolycubePipeline(mesh, options, context.get());
  if (report.gpu_cpu_mismatches && *report.gpu_cpu_mismatches != 0)
    throw Error("GPU and CPU voxelizations differ in " +
                std::to_string(*report.gpu_cpu_mismatches) + " words");
  writePolycubeObj(report.polycube, command.output_path);
  writeStats(common.stats_path, polycubeStatsJson(report, options));
  summarize(report);
  return 0;
}

int runBuild(const PolycubeCommand& polycube, const BuildCommand& command,
             const CommonOptions& common) {
  const BuildOptions options = buildOptions(polycube, command, common);
  checkOutputDirectory(polycube.output_path);
  if (!common.stats_path.empty()) checkOutputDirectory(common.stats_path);
  if (!command.dump_net.empty()) checkOutputDirectory(command.dump_net);
  const Mesh mesh = loadMesh(polycube.mesh_path);
  const Image texture = loadImage(command.texture_path);
  auto context = makeContext(common, options.polycube.voxelizer == Voxelizer::Gpu || options.polycube.verify);
  const BuildReport report =
      runBuildPipeline(mesh, texture, options, context.get(), progressBar("synthesizing tiles"));
  saveAsset(makeAsset(mesh, report, options), polycube.output_path);
  writeStats(common.stats_path, buildStatsJson(report, options));
  if (!command.dump_tiles.empty()) dumpTiles(report.tiles, command.dump_tiles);
  if (!command.dump_net.empty()) dumpNet(report.tiles, report.polycube.polycube.surface, command.dump_net);
  summarize(report.polycube);
  std::cout << "tiles: " << report.tiles.tiles.size() << " distinct for "
            << report.tiles.faces.size() << " faces (" << report.tiles.tile_size << "+2x"
            << report.tiles.gutter << " texels, " << synthesisName(options.tiles.synthesis.method)
            << "), synthesis " << report.tile_timings.synthesis_ms << " ms\n";
  if (options.optimization != Optimization::None) {
    std::cout << "coordinates: " << optimizationName(options.optimization) << " on "
              << report.mapped_mesh.positions.size() << " vertices";
    if (report.subdivision_edge > 0)
      std::cout << " (the mesh subdivided to edges of at most " << report.subdivision_edge
                << " cubes)";
    if (report.coarse_vertices > 0)
      std::cout << ", relaxed first on " << report.coarse_vertices << " (edges of at most "
                << kFullCoarseEdgeFactor * report.subdivision_edge << " cubes)";
    std::cout << ", " << report.subdivision_ms + report.coordinates.milliseconds << " ms\n";
  }
  return 0;
}

// ---- export ----
struct ExportCommand {
  std::string mesh_path;
  std::string asset_path;
  std::string output_path;
  std::string stats_path;
};

CLI::App* addExportCommand(CLI::App& app, ExportCommand& options) {
  CLI::App* command = app.add_subcommand(
      "export", "write the mesh with its asset as one glTF binary (EXT_polytile)");
  command->add_option("--mesh", options.mesh_path, "the mesh the asset was built from")
      ->required();
  command->add_option("--asset", options.asset_path, "asset file (polytile build)")->required();
  command->add_option("-o,--output", options.output_path, "glTF binary to write (.glb)")
      ->required();
  command->add_option("--stats", options.stats_path, "write the export sizes as JSON to FILE");
  return command;
}

// docs/gltf-extension.md: the .glb layout and what an engine binds.
int runExport(const ExportCommand& command) {
  checkOutputDirectory(command.output_path);
  if (!command.stats_path.empty()) checkOutputDirectory(command.stats_path);
  const PolytileAsset asset = loadAsset(command.asset_path);
  // The mesh the asset maps (its subdivision, when it was built with one), once.
  const Mesh mesh = assetMesh(asset, loadMesh(command.mesh_path),
                              command.asset_path + " with " + command.mesh_path);
  GltfExportStats stats;
  writeGltfBinary(command.output_path, mesh, asset, &stats);
  writeStats(command.stats_path, gltfExportStatsJson(stats));
  std::cout << "export: " << command.output_path << ", " << stats.file_bytes << " bytes ("
            << stats.vertices << " vertices, " << stats.triangles << " triangles, "
            << asset.tile_count << " tiles, " << stats.table_words << " table words), "
            << stats.milliseconds << " ms\n";
  return 0;
}

// ---- eval ----
struct EvalCommand {
  std::string mesh_path;
  std::string asset_path;
  std::string texture_path;
  std::string shader = "polytile";
  std::string positions = "auto";
  size_t samples = 1000000;
  uint64_t seed = 1;
  int threads = 0;
  std::string stats_path;
};

CLI::App* addEvalCommand(CLI::App& app, EvalCommand& options) {
  CLI::App* command = app.add_subcommand(
      "eval", "measure coverage, seams, distortion and repetition of an asset on its mesh");
  command->add_option("--mesh", options.mesh_path, "the mesh the asset was built from")
      ->required();
  command->add_option("--asset", options.asset_path, "asset file (polytile build)")->required();
  command->add_option("--texture", options.texture_path,
                      "the sample image the asset was built from (triplanar and naive need it)");
  command->add_option("--shader", options.shader, "polytile, triplanar or naive")
      ->check(CLI::IsMember({"polytile", "triplanar", "naive"}));
  command->add_option("--positions", options.positions,
                      "attribute mapped: auto (the asset's polycube coordinates when it has them; "
                      "then raw positions are measured too), raw or optimized")
      ->check(CLI::IsMember({"auto", "raw", "optimized"}));
  command->add_option("--samples", options.samples, "surface samples")
      ->check(CLI::Range(size_t(1), kMaxEvaluationSamples));
  command->add_option("--seed", options.seed, "random seed of the samples and walks");
  command->add_option("--threads", options.threads, "worker threads (default: all cores)")
      ->check(CLI::NonNegativeNumber);
  command->add_option("--stats", options.stats_path, "write the measures as JSON to FILE");
  return command;
}

// The measures of DESIGN §5 for one shader (docs/stats.md, "polytile eval").
int runEval(const EvalCommand& command) {
  EvaluationOptions options;
  options.shader = parseEvaluationShader(command.shader);
  options.positions = parseEvaluationPositions(command.positions);
  options.samples = command.samples;
  options.seed = command.seed;
  options.threads = command.threads;
  if (options.shader != EvaluationShader::Polytile && command.texture_path.empty())
    throw Error("--shader " + command.shader +
                " needs --texture (the image the asset was built from)");
  if (!command.stats_path.empty()) checkOutputDirectory(command.stats_path);
  const PolytileAsset asset = loadAsset(command.asset_path);
  const Mesh mesh = assetMesh(asset, loadMesh(command.mesh_path),
                              command.asset_path + " with " + command.mesh_path);
  std::optional<Image> texture;
  if (!command.texture_path.empty()) texture = loadImage(command.texture_path);
  const Evaluation result = evaluate(mesh, asset, texture ? &*texture : nullptr, options);
  writeStats(command.stats_path, evaluationJson(result));

  auto show = [](const std::optional<double>& value) {
    return value ? std::to_string(*value) : std::string("n/a");
  };
  std::cout << "eval " << evaluationShaderName(result.shader) << ": " << result.samples
            << " samples, positions " << (result.optimized ? "optimized" : "raw") << "\n";
  // One line per attribute mapped: the positions used, then raw ones on the same samples.
  auto line = [&](const char* name, const EvaluationMeasures& m) {
    std::cout << "  " << name << ": coverage " << m.coverage;
    if (m.fallback_area_fraction) std::cout << ", fallback area " << *m.fallback_area_fraction;
    std::cout << "; seam ratio tile edges " << show(m.seam_ratio_tile_edges) << " (off corners "
              << show(m.seam_ratio_tile_edges_off_corners) << "), cell faces "
              << show(m.seam_ratio_cell_faces) << "; against the seamless prediction: tile edges "
              << show(m.seam_ratio_tile_edges_continuation) << ", cell faces "
              << show(m.seam_ratio_cell_faces_continuation) << "; " << m.pairs.measured
              << " pairs, mean difference " << m.pairs.mean_difference;
    if (const auto& d = m.distortion)
      std::cout << "; anisotropy mean " << d->anisotropy_mean << " (capped at " << kAnisotropyCap
                << ": " << d->anisotropy_capped_mean << "), p95 " << show(d->anisotropy_p95)
                << ", p99 " << show(d->anisotropy_p99) << "; area scale p05 " << d->area_scale_p05
                << ", p95 " << d->area_scale_p95 << ", compressed " << d->compressed_area_fraction;
    if (m.thin_part_triangle_area_fraction) {
      // Where the distortion is: about parts thinner than a cube, or elsewhere.
      auto part = [&](const char* label, const std::optional<DistortionStats>& d) {
        std::cout << label;
        if (d)
          std::cout << " anisotropy mean " << d->anisotropy_mean << " (capped "
                    << d->anisotropy_capped_mean << "), p95 " << show(d->anisotropy_p95)
                    << ", compressed " << d->compressed_area_fraction;
        else
          std::cout << " n/a";
      };
      std::cout << "\n    triangles drawn with the thin-part blend ("
                << *m.thin_part_triangle_area_fraction << " of the area):";
      part("", m.distortion_thin_part_triangles);
      part("; other triangles:", m.distortion_other_triangles);
    }
    std::cout << "\n";
  };
  line(result.optimized ? "optimized" : "raw", result);
  if (result.raw) line("raw", *result.raw);
  if (result.distinct_tiles_per_face)
    std::cout << "  " << result.tiles << " tiles for " << result.faces << " faces ("
              << *result.distinct_tiles_per_face << " per face)\n";
  std::cout << "  " << result.timings_ms.at("total") << " ms\n";
  return 0;
}

// ---- render and view: what is drawn, and from where ----
struct SceneCommand {
  std::string mesh_path;
  std::string asset_path;
  std::string shader = "polytile";
  int width = 1280, height = 720;
  double yaw = 30, pitch = 20, distance = 0;
  int msaa = 1;
  bool unlit = false;
};

// The options `render` and `view` share; `what` names the image ("image", "window").
void addSceneOptions(CLI::App& command, SceneCommand& scene, const char* shaders, const std::string& what,
                     const char* unlit_help) {
  command.add_option("--mesh", scene.mesh_path, "input mesh (.obj, .gltf, .glb)")->required();
  command.add_option("--asset", scene.asset_path, "asset from polytile build (else built from --texture)");
  command.add_option("--shader", scene.shader, shaders);
  command.add_option("--width", scene.width, what + " width in pixels")->check(CLI::Range(1, 16384));
  command.add_option("--height", scene.height, what + " height in pixels")->check(CLI::Range(1, 16384));
  command.add_option("--yaw", scene.yaw, "camera yaw in degrees about +y");
  command.add_option("--pitch", scene.pitch, "camera pitch in degrees, -89..89");
  command.add_option("--distance", scene.distance, "camera distance to the model's centre (0: frame it)");
  command.add_option("--msaa", scene.msaa, "samples per pixel: 1, 2, 4 or 8");
  command.add_flag("--unlit", scene.unlit, unlit_help);
}

Camera cameraOf(const SceneCommand& scene) {
  Camera camera;
  camera.yaw_degrees = scene.yaw;
  camera.pitch_degrees = scene.pitch;
  camera.distance = scene.distance;
  return camera;
}

// ---- render ----
struct RenderCommand {
  SceneCommand scene;
  std::string output_path;
  int turntable = 1;
  bool deferred = false;
  bool raw = false;
};

CLI::App* addRenderCommand(CLI::App& app, RenderCommand& render, PolycubeCommand& polycube, BuildCommand& build,
                           CommonOptions& common) {
  CLI::App* command = app.add_subcommand("render", "render a mesh with polytile's shaders or a baseline to PNG");
  addSceneOptions(*command, render.scene, "polytile, triplanar, naive, polycube, cells, distortion, borders or plain",
                  "image", "no lighting: the texture's own colours");
  command->add_option("--turntable", render.turntable, "views around the model, side by side")
      ->check(CLI::Range(1, 64));
  command->add_flag("--deferred", render.deferred,
                    "G-buffer pass + compute mapping instead of the forward shader (same image)");
  command->add_flag("--raw", render.raw,
                    "map the raw positions even when the asset has polycube coordinates");
  command->add_option("-o,--output", render.output_path, "PNG to write")->required();
  addPolycubeOptions(*command, polycube);
  addBuildOptions(*command, build, false);
  addCommonOptions(*command, common);
  return command;
}

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

int runRender(const RenderCommand& command, const PolycubeCommand& polycube, const BuildCommand& build,
              const CommonOptions& common) {
  const auto start = std::chrono::steady_clock::now();
  RenderViewOptions options;
  const SceneCommand& scene = command.scene;
  options.shader = parseRenderShader(scene.shader);
  options.render.width = scene.width;
  options.render.height = scene.height;
  options.render.camera = cameraOf(scene);
  options.render.msaa = scene.msaa;
  options.render.lit = !scene.unlit;
  options.turntable = command.turntable;
  options.threads = build.threads;
  options.deferred = command.deferred;
  options.raw_positions = command.raw;
  if (scene.asset_path.empty() && build.texture_path.empty())
    throw Error("render needs --asset, or --texture to build one");
  checkOutputDirectory(command.output_path);
  if (!common.stats_path.empty()) checkOutputDirectory(common.stats_path);
  const Mesh mesh = loadMesh(scene.mesh_path);
  std::optional<Image> texture;
  if (!build.texture_path.empty()) texture = loadImage(build.texture_path);
  auto context = makeContext(common, true);
  PolytileAsset asset;
  double build_ms = 0.0;
  if (!scene.asset_path.empty()) {
    asset = loadAsset(scene.asset_path);
  } else {
    const BuildOptions build_options = buildOptions(polycube, build, common);
    const BuildReport report =
        runBuildPipeline(mesh, *texture, build_options, context.get(), progressBar("synthesizing tiles"));
    asset = makeAsset(mesh, report, build_options);
    build_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  const RenderViewResult result = renderView(*context, mesh, asset, texture ? &*texture : nullptr, options);
  writePng(command.output_path, result.image);
  const double total_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  nlohmann::ordered_json json;
  json["shader"] = renderShaderName(options.shader);
  json["width"] = scene.width;
  json["height"] = scene.height;
  json["views"] = command.turntable;
  json["msaa"] = scene.msaa;
  json["path"] = command.deferred ? "deferred" : "forward";
  json["optimization"] = result.optimized_coordinates ? asset.optimization : std::string("none");
  json["device"] = std::string(context->deviceName());
  json["gpu_frame_ms_median"] = median(result.gpu_frame_ms);
  json["polycell_device_bytes"] = result.polycell_bytes;
  json["timings_ms"] = {{"build", build_ms}, {"total", total_ms}};
  writeStats(common.stats_path, json.dump(2) + "\n");
  std::cout << "render " << renderShaderName(options.shader) << ": " << result.image.width << "x"
            << result.image.height << " on " << context->deviceName() << ", " << total_ms << " ms -> "
            << command.output_path << "\n";
  return 0;
}

// ---- view ----
struct ViewCommand {
  SceneCommand scene;
  bool no_panel = false;
  bool no_vsync = false;
  int frames = 0;
  std::string screenshot_path;
  std::string script;
};

CLI::App* addViewCommand(CLI::App& app, ViewCommand& view, PolycubeCommand& polycube, BuildCommand& build,
                         CommonOptions& common) {
  CLI::App* command = app.add_subcommand("view", "real-time preview in a window (orbit, shader modes, rebuilds)");
  addSceneOptions(*command, view.scene,
                  "first shader: polytile, triplanar, naive, polycube, cells, distortion or borders", "window",
                  "start without lighting (L toggles)");
  command->add_flag("--no-panel", view.no_panel, "start with the stats panel hidden (H toggles)");
  command->add_flag("--no-vsync", view.no_vsync, "present without waiting for vertical blank where possible");
  command->add_option("--frames", view.frames, "present this many frames, then exit (for scripts)")
      ->check(CLI::Range(1, 1000000));
  command->add_option("--screenshot", view.screenshot_path,
                      "PNG of the last frame with --frames; else where the P key writes");
  command->add_option("--script", view.script,
                      "scripted input, one token a frame: keys (R,],3,...) or resize:WxH, comma-separated");
  addPolycubeOptions(*command, polycube);
  addBuildOptions(*command, build, false);
  addCommonOptions(*command, common);
  command->footer(std::string("Controls:\n") +
#if POLYTILE_HAS_VIEWER
                  viewerControls()
#else
                  "(not built: this polytile has no viewer)"
#endif
  );
  return command;
}

int runView(const ViewCommand& command, const PolycubeCommand& polycube, const BuildCommand& build,
            const CommonOptions& common) {
#if POLYTILE_HAS_VIEWER
  const SceneCommand& scene = command.scene;
  if (scene.asset_path.empty() && build.texture_path.empty())
    throw Error("view needs --asset, or --texture to build one");
  if (!command.screenshot_path.empty()) checkOutputDirectory(command.screenshot_path);
  if (!common.stats_path.empty()) {
    if (command.frames == 0) throw Error("view: --stats needs --frames (it reports their times)");
    checkOutputDirectory(common.stats_path);
  }
  ViewerOptions options;
  options.width = scene.width;
  options.height = scene.height;
  options.shader = parseRenderShader(scene.shader);
  if (options.shader == RenderShader::Plain) throw Error("view: the plain shader is for benchmarks; use render");
  options.camera = cameraOf(scene);
  options.msaa = scene.msaa;
  options.lit = !scene.unlit;
  options.panel = !command.no_panel;
  options.vsync = !command.no_vsync;
  options.frames = command.frames;
  options.screenshot_path = command.screenshot_path;
  options.stats_path = common.stats_path;
  options.device = common.device;
  options.title = fs::path(scene.mesh_path).filename().string();
  for (size_t start = 0; start < command.script.size();) {
    const size_t comma = std::min(command.script.find(',', start), command.script.size());
    if (comma > start) options.script.push_back(command.script.substr(start, comma - start));
    start = comma + 1;
  }
  checkViewerScript(options.script);
  ViewerInput input;
  input.mesh = loadMesh(scene.mesh_path);
  if (!build.texture_path.empty()) {
    input.texture = loadImage(build.texture_path);
    input.texture_path = build.texture_path;
  }
  if (!scene.asset_path.empty()) input.asset = loadAsset(scene.asset_path);
  input.build = buildOptions(polycube, build, common);
  runViewer(std::move(input), options);
  return 0;
#else
  (void)command, (void)polycube, (void)build, (void)common;
  throw Error("this polytile was built without the viewer (cmake -DPOLYTILE_BUILD_VIEWER=ON, libglfw3-dev)");
#endif
}

// Bundled assets: $POLYTILE_ASSETS, ./assets, next to the executable, or the source tree.
fs::path findBundledAssets() {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("POLYTILE_ASSETS")) candidates.emplace_back(env);
  candidates.emplace_back("assets");
  std::error_code error;
  const fs::path exe = fs::read_symlink("/proc/self/exe", error);
  if (!error) {
    candidates.push_back(exe.parent_path() / "../assets");
    candidates.push_back(exe.parent_path() / "../share/polytile/assets");
  }
  candidates.emplace_back(fs::path(POLYTILE_SOURCE_DIR) / "assets");
  for (const fs::path& candidate : candidates)
    if (fs::exists(candidate / "bangle.obj")) return candidate;
  throw Error("cannot find the bundled assets (assets/bangle.obj); set POLYTILE_ASSETS");
}

// The bundled mesh and texture through the whole pipeline: the polycube (OBJ), the tiled
// asset, a picture of tiled cubes unfolded, the measures, a contact sheet of a 4-view
// turntable (ours, the triplanar baseline and the tiled polycube, one row each) and one close
// view compared four ways (raw positions, --optimize relax and full, triplanar).
int runDemo(const std::string& output_dir, const CommonOptions& common) {
  const fs::path assets = findBundledAssets();
  fs::create_directories(output_dir);
  const Mesh mesh = loadMesh(assets / "bangle.obj");
  const Image texture = loadImage(assets / "cobblestone.png");
  PolycubeCommand polycube;
  // 16 cubes along the ring: each 64-texel tile then covers about what one repeat of the
  // triplanar baseline does, so the two read at the same scale side by side.
  polycube.resolution = 16;
  const BuildOptions options = buildOptions(polycube, BuildCommand{}, common);
  auto context = makeContext(common, true);
  const BuildReport report =
      runBuildPipeline(mesh, texture, options, context.get(), progressBar("synthesizing tiles"));
  const fs::path dir(output_dir);
  writePolycubeObj(report.polycube.polycube, (dir / "demo_polycube.obj").string());
  const PolytileAsset asset = makeAsset(mesh, report, options);
  saveAsset(asset, dir / "demo.ptl");
  dumpNet(report.tiles, report.polycube.polycube.surface, (dir / "demo_net.png").string());

  EvaluationOptions eval_options;
  eval_options.samples = 200000;
  const Evaluation evaluation = evaluate(mesh, asset, &texture, eval_options);

  constexpr int kViews = 4, kWidth = 320, kHeight = 240;
  const RenderShader rows[] = {RenderShader::Polytile, RenderShader::Triplanar, RenderShader::Polycube};
  Image sheet{kViews * kWidth, int(std::size(rows)) * kHeight, {}};
  sheet.rgba.resize(size_t(sheet.width) * size_t(sheet.height) * 4);
  for (size_t row = 0; row < std::size(rows); ++row) {
    RenderViewOptions view;
    view.shader = rows[row];
    view.render.width = kWidth;
    view.render.height = kHeight;
    view.render.msaa = 4;
    view.turntable = kViews;
    const Image strip = renderView(*context, mesh, asset, &texture, view).image;
    std::copy(strip.rgba.begin(), strip.rgba.end(), sheet.rgba.begin() + std::ptrdiff_t(row * strip.rgba.size()));
  }
  writePng(dir / "demo_sheet.png", sheet);

  // One close view four ways: raw positions (the thesis's mapping), the polycube coordinates
  // of the default build (relax) and of --optimize full (the same tiles: the same seed),
  // triplanar.
  BuildOptions full_options = options;
  full_options.optimization = Optimization::Full;
  BuildReport full_report = report;
  runCoordinateStage(mesh, full_options, full_report);
  const PolytileAsset full_asset = makeAsset(mesh, full_report, full_options);
  constexpr int kPanels = 4, kCompareWidth = 480, kCompareHeight = 360;
  Image compare{kPanels * kCompareWidth, kCompareHeight, {}};
  compare.rgba.resize(size_t(compare.width) * size_t(compare.height) * 4);
  const Bounds bounds = meshBounds(mesh);
  const double radius = 0.5 * glm::length(bounds.extent());
  for (int panel = 0; panel < kPanels; ++panel) {
    RenderViewOptions view;
    view.shader = panel == 3 ? RenderShader::Triplanar : RenderShader::Polytile;
    view.raw_positions = panel == 0;
    view.render.width = kCompareWidth;
    view.render.height = kCompareHeight;
    view.render.msaa = 4;
    view.render.camera.pitch_degrees = 35;
    view.render.camera.distance = 0.55 * radius / std::sin(glm::radians(0.5 * view.render.camera.fov_degrees));
    const Image image =
        renderView(*context, mesh, panel == 2 ? full_asset : asset, &texture, view).image;
    for (int y = 0; y < kCompareHeight; ++y)
      std::copy_n(image.rgba.begin() + std::ptrdiff_t(size_t(y) * kCompareWidth * 4), kCompareWidth * 4,
                  compare.rgba.begin() + std::ptrdiff_t((size_t(y) * size_t(compare.width) + size_t(panel) * kCompareWidth) * 4));
  }
  writePng(dir / "demo_compare.png", compare);

  nlohmann::ordered_json stats = nlohmann::ordered_json::parse(buildStatsJson(report, options));
  stats["eval"] = nlohmann::ordered_json::parse(evaluationJson(evaluation));
  writeFileAtomically(dir / "demo_stats.json", stats.dump(2) + "\n");
  writeStats(common.stats_path, stats.dump(2) + "\n");
  summarize(report.polycube);
  std::cout << "tiles: " << report.tiles.tiles.size() << " distinct for "
            << report.tiles.faces.size() << " faces, synthesis " << report.tile_timings.synthesis_ms
            << " ms\neval: coverage " << evaluation.coverage
            << ", seam ratio (tile edges, against the seamless prediction) "
            << evaluation.seam_ratio_tile_edges_continuation.value_or(0)
            << "\nwrote demo_polycube.obj, demo.ptl, "
            << "demo_net.png, demo_sheet.png (rows: polytile, triplanar, polycube), "
               "demo_compare.png (raw, relax, "
            << "full, triplanar) and demo_stats.json in " << output_dir << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // First, before any thread starts: Ctrl-C / SIGTERM then leave no partial outputs behind.
  installInterruptHandling("polytile");
  CLI::App app{"polytile: seamless UV-free texturing of triangle meshes with polycubes and Wang tiles"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "polytile 0.1.0");

  CommonOptions common;
  PolycubeCommand polycube;
  std::string demo_output = "out/demo";

  CLI::App* demo = app.add_subcommand("demo", "the bundled mesh and texture through the whole pipeline");
  demo->add_option("-o,--output", demo_output, "output folder (default out/demo)");
  addCommonOptions(*demo, common);

  CLI::App* polycube_command =
      app.add_subcommand("polycube", "build the corrected, manifold polycube of a mesh");
  polycube_command->add_option("--mesh", polycube.mesh_path, "input mesh (.obj, .gltf, .glb)")
      ->required();
  polycube_command->add_option("-o,--output", polycube.output_path, "polycube surface (.obj)")
      ->required();
  addPolycubeOptions(*polycube_command, polycube);
  addCommonOptions(*polycube_command, common);

  PolycubeCommand build_polycube;
  BuildCommand build;
  CLI::App* build_command =
      app.add_subcommand("build", "build the polycube and its Wang tiles into an asset file");
  build_command->add_option("--mesh", build_polycube.mesh_path, "input mesh (.obj, .gltf, .glb)")
      ->required();
  build_command->add_option("-o,--output", build_polycube.output_path, "asset file to write")
      ->required();
  addPolycubeOptions(*build_command, build_polycube);
  addBuildOptions(*build_command, build);
  addCommonOptions(*build_command, common);

  EvalCommand eval;
  CLI::App* eval_command = addEvalCommand(app, eval);

  ExportCommand export_options;
  CLI::App* export_command = addExportCommand(app, export_options);

  RenderCommand render;
  PolycubeCommand render_polycube;
  BuildCommand render_build;
  CLI::App* render_command = addRenderCommand(app, render, render_polycube, render_build, common);

  ViewCommand view;
  PolycubeCommand view_polycube;
  BuildCommand view_build;
  CLI::App* view_command = addViewCommand(app, view, view_polycube, view_build, common);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error) == 0 ? 0 : 2;
  }
  try {
    if (*demo) return runDemo(demo_output, common);
    if (*polycube_command) return runPolycube(polycube, common);
    if (*build_command) return runBuild(build_polycube, build, common);
    if (*eval_command) return runEval(eval);
    if (*export_command) return runExport(export_options);
    if (*render_command) return runRender(render, render_polycube, render_build, common);
    if (*view_command) return runView(view, view_polycube, view_build, common);
  } catch (const Error& error) {
    std::cerr << "polytile: error: " << error.what() << "\n";
    return 1;
  } catch (const std::exception& error) {
    std::cerr << "polytile: internal error: " << error.what() << "\n";
    return 3;
  }
  return 2;
}
