// Frame time of polytile's shader against the baselines (DESIGN §6): spot at 1280x720, MSAA
// off, unlit, gimp-brick; GPU timestamps around the render pass, median of 50 frames after 10
// warm-up frames, the forward modes' frames taken in turn and their ratios frame by frame. Plain
// (one fetch, the cost floor), triplanar (three fetches + blend, the engine baseline) and polytile
// (the polycell include, forward; asset at resolution 32, T 64) side by side, with trilinear
// filtering and with level 0 only, and the deferred path (G-buffer pass + compute mapping and
// shading of every covered pixel: the pass's GPU time plus the compute submission's host time,
// since lavapipe's timestamps do not cover compute work; the timestamps' own figure is reported
// beside it), against forward plain and triplanar frames taken beside it and, like for like,
// against the baselines' own deferred path (the same G-buffer pass, each shade right after one
// of its own, + a compute shade with their lookup, Renderer::shadeGBuffer); all ratios frame by
// frame. The summary lines give the ratios.
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "core/error.h"
#include "io/image_io.h"
#include "io/mesh_io.h"
#include "mapping/polycell_gpu.h"
#include "mapping/polycell_map.h"
#include "pipeline/build_pipeline.h"
#include "render/render.h"
#include "vk/context.h"

namespace {

using namespace polytile;

constexpr int kWarmupFrames = 10;
constexpr int kMeasuredFrames = 50;
// Plain and triplanar are measured alternately, this many times each, and the medians of the
// rounds are reported: other processes on a CPU device shift whole runs by tens of percent.
constexpr int kRounds = 5;

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

RenderOptions forwardOptions(ShadingMode mode, bool mipmaps, int frames) {
  RenderOptions options;
  options.width = 1280;
  options.height = 720;
  options.msaa = 1;
  options.mode = mode;
  options.lit = false;
  options.mipmaps = mipmaps;
  options.frames = frames;
  return options;
}

// GPU times of kMeasuredFrames frames of each mode, taken in turn (plain, triplanar, polytile,
// plain, ...) after kWarmupFrames of each (the first draws with a pipeline include lavapipe's
// lazy shader compilation): other processes on a CPU device shift whole seconds by tens of
// percent, and frames next to each other see the same machine, so their ratios hold steady.
std::vector<std::vector<double>> interleavedFrameMs(Renderer& renderer,
                                                    const std::vector<ShadingMode>& modes,
                                                    bool mipmaps) {
  for (ShadingMode mode : modes) renderer.render(forwardOptions(mode, mipmaps, kWarmupFrames));
  std::vector<std::vector<double>> frame_ms(modes.size());
  for (int frame = 0; frame < kMeasuredFrames; ++frame)
    for (size_t m = 0; m < modes.size(); ++m) {
      const RenderResult result = renderer.render(forwardOptions(modes[m], mipmaps, 1));
      if (result.gpu_frame_ms.size() != 1)
        throw Error("the device's queue has no timestamps; GPU frame times cannot be measured");
      frame_ms[m].push_back(result.gpu_frame_ms.front());
    }
  return frame_ms;
}

// Median over frames of a / b, frame by frame.
double medianRatio(const std::vector<double>& a, const std::vector<double>& b) {
  std::vector<double> ratios(a.size());
  for (size_t i = 0; i < a.size(); ++i) ratios[i] = a[i] / b[i];
  return median(ratios);
}

// The deferred paths' times per frame: each path (the baselines' compute shade,
// Renderer::shadeGBuffer: plain, triplanar; polytile's, GpuPolycellMapper::shade) right after
// a G-buffer pass of its own, as a deferred frame runs: on a CPU device the pass (and its read
// back) evicts the caches, and a shade run later in the frame, after another's, finds more of
// its tables and textures there (measured on spot: polytile's shade 3.05 ms right after the
// pass, 2.39 ms after two other shades; triplanar's 2.80 and 2.13). A path's frame is its pass's
// GPU time plus its shade's submission host time (submit to fence: lavapipe's timestamps do
// not cover compute work). The paths, with a forward plain and a forward triplanar frame beside
// them (the renderer keeps both passes' targets), take turns in an order rotated frame by
// frame, and the deferred frame's ratios to each are taken frame by frame (neighbouring moments
// of the machine), as the forward frames' are. kDeferredFrames frames after one warm-up.
constexpr int kDeferredFrames = 10;
struct DeferredFrames {
  std::vector<double> plain, triplanar, polytile;        // deferred frame times, milliseconds
  std::vector<double> forward_plain, forward_triplanar;  // the forward frames beside them
  std::vector<double> gbuffer, shade, shade_timestamp;  // polytile's parts
};
DeferredFrames interleavedDeferredMs(Renderer& renderer, GpuPolycellMapper& mapper, bool mipmaps) {
  RenderOptions options = forwardOptions(ShadingMode::Plain, mipmaps, 1);
  DeferredFrames frames;
  constexpr int kPaths = 5;
  for (int frame = 0; frame <= kDeferredFrames; ++frame) {
    double plain = 0, triplanar = 0, polytile = 0, forward_plain = 0, forward_triplanar = 0;
    for (int turn = 0; turn < kPaths; ++turn) {
      // Deferred 0 plain, 1 triplanar, 2 polytile; forward 3 plain, 4 triplanar.
      const int path = (frame + turn) % kPaths;
      if (path >= 3) {
        const RenderResult result = renderer.render(
            forwardOptions(path == 3 ? ShadingMode::Plain : ShadingMode::Triplanar, mipmaps, 1));
        if (result.gpu_frame_ms.size() != 1)
          throw Error("the device's queue has no timestamps; GPU frame times cannot be measured");
        (path == 3 ? forward_plain : forward_triplanar) = result.gpu_frame_ms.front();
        continue;
      }
      options.mode = ShadingMode::Plain;
      const GBuffer gbuffer = renderer.renderGBuffer(options);
      if (gbuffer.gpu_ms <= 0)
        throw Error("the device's queue has no timestamps; GPU frame times cannot be measured");
      if (path < 2) {
        options.mode = path == 0 ? ShadingMode::Plain : ShadingMode::Triplanar;
        renderer.shadeGBuffer(gbuffer, options);
        (path == 0 ? plain : triplanar) = gbuffer.gpu_ms + renderer.lastShadeSubmitMs();
        continue;
      }
      GpuPolycellMapper::ShadeInput input = GpuPolycellMapper::shadeInputOf(gbuffer);
      input.lit = false;
      input.mip0 = !mipmaps;
      mapper.shade(input);
      if (mapper.lastShadeGpuMs() <= 0)
        throw Error("the device's queue has no timestamps; GPU frame times cannot be measured");
      polytile = gbuffer.gpu_ms + mapper.lastShadeSubmitMs();
      if (frame > 0) {
        frames.gbuffer.push_back(gbuffer.gpu_ms);
        frames.shade.push_back(mapper.lastShadeSubmitMs());
        frames.shade_timestamp.push_back(mapper.lastShadeGpuMs());
      }
    }
    if (frame == 0) continue;
    frames.plain.push_back(plain);
    frames.triplanar.push_back(triplanar);
    frames.polytile.push_back(polytile);
    frames.forward_plain.push_back(forward_plain);
    frames.forward_triplanar.push_back(forward_triplanar);
  }
  return frames;
}

struct Comparison {
  double plain_ms = 0, triplanar_ms = 0, polytile_ms = 0, deferred_ms = 0;  // medians over rounds
  double ratio = 0, polytile_plain = 0, polytile_triplanar = 0, deferred_plain = 0,
         deferred_triplanar = 0;
  double gbuffer_ms = 0, shade_ms = 0;  // the deferred path's two passes
  // The baselines deferred, and the polytile deferred path against them (like for like).
  double deferred_plain_ms = 0, deferred_triplanar_ms = 0;
  double deferred_vs_deferred_plain = 0, deferred_vs_deferred_triplanar = 0;
};

// One iteration = one round; the counters are the medians over all rounds.
void compareModes(benchmark::State& state, Renderer& renderer, GpuPolycellMapper& mapper,
                  bool mipmaps, Comparison& out) {
  std::vector<double> plain, triplanar, polytile, deferred, ratio, polytile_plain,
      polytile_triplanar, deferred_plain, deferred_triplanar, shade_timestamps, gbuffer_parts,
      shade_parts, baseline_plain, baseline_triplanar, like_plain, like_triplanar;
  for (auto _ : state) {
    const std::vector<std::vector<double>> forward = interleavedFrameMs(
        renderer, {ShadingMode::Plain, ShadingMode::Triplanar, ShadingMode::Polytile}, mipmaps);
    plain.push_back(median(forward[0]));
    triplanar.push_back(median(forward[1]));
    polytile.push_back(median(forward[2]));
    const DeferredFrames frames = interleavedDeferredMs(renderer, mapper, mipmaps);
    deferred.push_back(median(frames.polytile));
    shade_timestamps.push_back(median(frames.shade_timestamp));
    gbuffer_parts.push_back(median(frames.gbuffer));
    shade_parts.push_back(median(frames.shade));
    ratio.push_back(medianRatio(forward[1], forward[0]));
    polytile_plain.push_back(medianRatio(forward[2], forward[0]));
    polytile_triplanar.push_back(medianRatio(forward[2], forward[1]));
    deferred_plain.push_back(medianRatio(frames.polytile, frames.forward_plain));
    deferred_triplanar.push_back(medianRatio(frames.polytile, frames.forward_triplanar));
    baseline_plain.push_back(median(frames.plain));
    baseline_triplanar.push_back(median(frames.triplanar));
    like_plain.push_back(medianRatio(frames.polytile, frames.plain));
    like_triplanar.push_back(medianRatio(frames.polytile, frames.triplanar));
  }
  out = {median(plain),
         median(triplanar),
         median(polytile),
         median(deferred),
         median(ratio),
         median(polytile_plain),
         median(polytile_triplanar),
         median(deferred_plain),
         median(deferred_triplanar),
         median(gbuffer_parts),
         median(shade_parts),
         median(baseline_plain),
         median(baseline_triplanar),
         median(like_plain),
         median(like_triplanar)};
  state.counters["plain_gpu_ms"] = out.plain_ms;
  state.counters["triplanar_gpu_ms"] = out.triplanar_ms;
  state.counters["polytile_gpu_ms"] = out.polytile_ms;
  state.counters["triplanar/plain"] = out.ratio;
  state.counters["polytile/plain"] = out.polytile_plain;
  state.counters["polytile/triplanar"] = out.polytile_triplanar;
  state.counters["deferred_ms"] = out.deferred_ms;
  state.counters["deferred_shade_timestamp_ms"] = median(shade_timestamps);
  // The two passes apart: the G-buffer pass is what any deferred renderer pays; the shade is
  // the include's own cost there.
  state.counters["deferred_gbuffer_ms"] = out.gbuffer_ms;
  state.counters["deferred_shade_ms"] = out.shade_ms;
  state.counters["deferred/plain"] = out.deferred_plain;
  state.counters["deferred/triplanar"] = out.deferred_triplanar;
  state.counters["deferred_plain_ms"] = out.deferred_plain_ms;
  state.counters["deferred_triplanar_ms"] = out.deferred_triplanar_ms;
  state.counters["deferred/deferred_plain"] = out.deferred_vs_deferred_plain;
  state.counters["deferred/deferred_triplanar"] = out.deferred_vs_deferred_triplanar;
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  try {
    gpu::Context context;
    const std::string device(context.deviceName());
    benchmark::AddCustomContext("vulkan_device", device);
    const std::string assets = POLYTILE_SHARED_ASSETS;
    const Mesh mesh = loadMesh(assets + "/meshes/spot.obj");
    const Image texture = loadImage(assets + "/textures/gimp-brick.png");
    BuildOptions build;
    build.polycube.grid.resolution = 32;
    const BuildReport report = runBuildPipeline(mesh, texture, build, &context);
    const PolytileAsset asset = makeAsset(mesh, report, build);
    const PolycellTables tables = buildPolycellTables(asset, &mesh);
    const PolycellResources resources(context, tables, asset);
    Renderer renderer(context, mesh, texture);
    renderer.setPolycell(&resources);
    const std::vector<TriangleCase> cases = triangleCases(tables, mesh);
    renderer.setTriangleCases(cases);
    std::string case_counts;
    for (TriangleCase c : {TriangleCase::FlatCells, TriangleCase::DirectCells,
                           TriangleCase::AnyCells, TriangleCase::ThinPart})
      case_counts += (case_counts.empty() ? "" : " / ") +
                     std::to_string(std::count(cases.begin(), cases.end(), c));
    // Flat cells / direct cells / any cells / thin parts.
    benchmark::AddCustomContext("triangle_cases",
                                case_counts + " of " + std::to_string(cases.size()));
    GpuPolycellMapper mapper(context, resources);
    // Trilinear is what the baselines ship with; level 0 only isolates the fetch count from
    // mip selection (on lavapipe a magnified fetch reads one level, a minified one two).
    Comparison trilinear, level0;
    benchmark::RegisterBenchmark(
        "render_spot_1280x720/trilinear",
        [&](benchmark::State& state) { compareModes(state, renderer, mapper, true, trilinear); })
        ->Iterations(kRounds)
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(
        "render_spot_1280x720/mip0",
        [&](benchmark::State& state) { compareModes(state, renderer, mapper, false, level0); })
        ->Iterations(kRounds)
        ->Unit(benchmark::kMillisecond);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    for (const auto& [name, result] :
         {std::pair{"trilinear", trilinear}, std::pair{"mip 0", level0}})
      if (result.plain_ms > 0)
        std::printf(
            "spot 1280x720 %s on %s: plain %.2f ms, triplanar %.2f ms, polytile %.2f ms forward, "
            "%.2f ms deferred (G-buffer GPU %.2f + shade submission %.2f, medians); triplanar / "
            "plain "
            "%.2f, polytile / plain %.2f "
            "forward, "
            "%.2f deferred, polytile / triplanar %.2f forward, %.2f deferred\n",
            name, device.c_str(), result.plain_ms, result.triplanar_ms, result.polytile_ms,
            result.deferred_ms, result.gbuffer_ms, result.shade_ms, result.ratio,
            result.polytile_plain, result.deferred_plain, result.polytile_triplanar,
            result.deferred_triplanar);
    for (const auto& [name, result] :
         {std::pair{"trilinear", trilinear}, std::pair{"mip 0", level0}})
      if (result.plain_ms > 0)
        std::printf(
            "spot 1280x720 %s, deferred like for like: plain %.2f ms, triplanar %.2f ms, polytile "
            "%.2f ms; polytile / plain %.2f, polytile / triplanar %.2f\n",
            name, result.deferred_plain_ms, result.deferred_triplanar_ms, result.deferred_ms,
            result.deferred_vs_deferred_plain, result.deferred_vs_deferred_triplanar);
  } catch (const std::exception& error) {
    std::fprintf(stderr, "bench_render: %s\n", error.what());
    return 1;
  }
  return 0;
}
