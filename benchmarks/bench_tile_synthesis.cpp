// Wang tile synthesis, per tile, single thread: quilting and graph cut at T = 32, 64, 128
// (gutter 8), on a structured texture (brick) and a non-tileable photo (water JPEG); the band
// width sweep behind the default; and a teapot-sized batch (650 distinct 64^2 tiles) on all
// cores. Counter "seam" is the mean seam cost (mean |A - B| across the seam, 0..1).
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "io/image_io.h"
#include "wang/tile_synthesis.h"

namespace {

using namespace polytile;

struct Input {
  std::vector<DiamondSample> samples;
  std::vector<TileKey> keys;
};

Input prepare(const std::string& texture, int tile_size, size_t key_count) {
  const Image image = loadImage(std::string(POLYTILE_SHARED_ASSETS) + "/textures/" + texture);
  Input input;
  input.samples = pickSamples(image, {.tile_size = tile_size, .gutter = 8, .pool_size = 4});
  std::mt19937 rng(1);
  input.keys.resize(key_count);
  for (TileKey& key : input.keys)
    for (TileSlot& slot : key.sides) slot = {uint8_t(rng() % 4), uint8_t(rng() % 4)};
  return input;
}

void perTile(benchmark::State& state, const std::string& texture, int tile_size, Synthesis method,
             bool normalized, int band) {
  const Input input = prepare(texture, tile_size, 64);
  const TileSynthesisOptions options{.method = method,
                                     .gradient_normalized = normalized,
                                     .tile_size = tile_size,
                                     .gutter = 8,
                                     .band = band,
                                     .threads = 1};
  // Warm the per-thread layout and graphs once, as a build does for its first tile.
  benchmark::DoNotOptimize(synthesizeTile(input.samples, input.keys[0], options).seam_cost);
  size_t k = 0;
  double seam = 0;
  for (auto _ : state) {
    const TileImage tile =
        synthesizeTile(input.samples, input.keys[k++ % input.keys.size()], options);
    seam += tile.seam_cost;
    benchmark::DoNotOptimize(tile.mips.data());
  }
  state.counters["seam"] = seam / double(state.iterations());
  state.counters["tiles/s"] =
      benchmark::Counter(double(state.iterations()), benchmark::Counter::kIsRate);
}

void batch(benchmark::State& state, Synthesis method) {
  const Input input = prepare("unsplash-water.jpg", 64, 650);
  const TileSynthesisOptions options{.method = method, .tile_size = 64, .gutter = 8};
  for (auto _ : state) {
    const std::vector<TileImage> tiles = synthesizeTiles(input.samples, input.keys, options);
    benchmark::DoNotOptimize(tiles.data());
  }
  state.counters["tiles/s"] = benchmark::Counter(double(state.iterations() * input.keys.size()),
                                                 benchmark::Counter::kIsRate);
}

}  // namespace

int main(int argc, char** argv) {
  struct Case {
    std::string texture;
    int tile_size;
  };
  const std::vector<Case> cases = {{"gimp-brick.png", 32},
                                   {"gimp-brick.png", 64},
                                   {"unsplash-water.jpg", 64},
                                   {"unsplash-water.jpg", 128}};
  for (const Case& c : cases) {
    const std::string suffix = "/" + c.texture + "/T" + std::to_string(c.tile_size);
    benchmark::RegisterBenchmark(("quilt" + suffix).c_str(), perTile, c.texture, c.tile_size,
                                 Synthesis::Quilt, false, 0)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("graphcut" + suffix).c_str(), perTile, c.texture, c.tile_size,
                                 Synthesis::GraphCut, false, 0)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("graphcut_normalized" + suffix).c_str(), perTile, c.texture,
                                 c.tile_size, Synthesis::GraphCut, true, 0)
        ->Unit(benchmark::kMicrosecond);
  }
  for (const int band : {2, 4, 6, 8, 12, 16}) {
    const std::string suffix = "/unsplash-water.jpg/T64/band" + std::to_string(band);
    benchmark::RegisterBenchmark(("quilt" + suffix).c_str(), perTile, "unsplash-water.jpg", 64,
                                 Synthesis::Quilt, false, band)
        ->Unit(benchmark::kMicrosecond);
    benchmark::RegisterBenchmark(("graphcut" + suffix).c_str(), perTile, "unsplash-water.jpg", 64,
                                 Synthesis::GraphCut, false, band)
        ->Unit(benchmark::kMicrosecond);
  }
  benchmark::RegisterBenchmark("batch650/quilt/T64/all_threads", batch, Synthesis::Quilt)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  benchmark::RegisterBenchmark("batch650/graphcut/T64/all_threads", batch, Synthesis::GraphCut)
      ->Unit(benchmark::kMillisecond)
      ->UseRealTime();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
