// Determinism: the same inputs and options give byte-identical outputs, build after build (in
// one process and in separate processes of the CLI) and whatever the thread count (the
// winding-number queries and tile synthesis both use PolycubeOptions::threads /
// TileSynthesisOptions::threads, set together by `--threads`).
//
// Outputs compared: the serialized asset (serializeAsset, the bytes saveAsset writes) and a
// fixed-camera render of it with the polytile shader (RGBA8 bytes, forward path, lavapipe),
// the naive ablation (its tiles rebuilt with the same threads) and the deferred path.
#include <algorithm>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "asset/asset.h"
#include "io/image_io.h"
#include "io/mesh_io.h"
#include "pipeline/build_pipeline.h"
#include "pipeline/render_pipeline.h"
#include "support/test_support.h"

namespace polytile {
namespace {

namespace fs = std::filesystem;

const fs::path kBundled = fs::path(POLYTILE_SOURCE_DIR) / "assets";

// Small enough to keep the file fast on lavapipe, large enough that every stage has work for
// several threads (hundreds of winding-number queries and tens of distinct tiles).
constexpr int kResolution = 24;
constexpr int kTileSize = 32;
constexpr int kGutter = 8;

// Everything a build produces that must not depend on the run or the thread count.
struct Outputs {
  std::vector<uint8_t> asset;     // serializeAsset(makeAsset(...))
  std::vector<uint8_t> render;    // polytile shader, 160 x 120, lit
  std::vector<uint8_t> naive;     // naive tiles rebuilt with `threads`
  std::vector<uint8_t> deferred;  // the deferred path
};

BuildOptions buildOptions(int threads, uint64_t seed = 1) {
  BuildOptions options;
  options.tiles.colouring.seed = seed;
  options.polycube.grid.resolution = kResolution;
  options.polycube.voxelizer = Voxelizer::Gpu;
  options.polycube.polycube.threads = threads;
  options.tiles.tile_size = kTileSize;
  options.tiles.gutter = kGutter;
  options.tiles.synthesis.threads = threads;
  options.coordinates.threads = threads;
  return options;
}

Outputs buildOutputs(const Mesh& mesh, const Image& texture, int threads, uint64_t seed = 1) {
  const BuildOptions options = buildOptions(threads, seed);
  const BuildReport report = runBuildPipeline(mesh, texture, options, &test::sharedContext());
  Outputs outputs;
  const PolytileAsset asset = makeAsset(mesh, report, options);
  outputs.asset = serializeAsset(asset);
  RenderViewOptions view;
  view.render.width = 160;
  view.render.height = 120;
  view.threads = threads;
  outputs.render = renderView(test::sharedContext(), mesh, asset, &texture, view).image.rgba;
  view.shader = RenderShader::Naive;
  outputs.naive = renderView(test::sharedContext(), mesh, asset, &texture, view).image.rgba;
  view.shader = RenderShader::Polytile;
  view.deferred = true;
  outputs.deferred = renderView(test::sharedContext(), mesh, asset, &texture, view).image.rgba;
  return outputs;
}

// Where two byte strings first differ (the shorter one's size when one is a prefix of the
// other); nullopt when they are equal. gtest would print megabytes for EXPECT_EQ on them.
std::optional<size_t> firstDifference(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  const size_t common = std::min(a.size(), b.size());
  for (size_t i = 0; i < common; ++i)
    if (a[i] != b[i]) return i;
  if (a.size() != b.size()) return common;
  return std::nullopt;
}

void expectSameBytes(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b,
                     const std::string& what) {
  EXPECT_FALSE(a.empty()) << what;
  const std::optional<size_t> at = firstDifference(a, b);
  EXPECT_FALSE(at.has_value()) << what << ": " << a.size() << " vs " << b.size()
                               << " bytes, first difference at byte " << at.value_or(0);
}

void expectIdentical(const Outputs& a, const Outputs& b, const std::string& what) {
  expectSameBytes(a.asset, b.asset, what + ", asset");
  expectSameBytes(a.render, b.render, what + ", render");
  expectSameBytes(a.naive, b.naive, what + ", naive render");
  expectSameBytes(a.deferred, b.deferred, what + ", deferred render");
}

// The asset is identical when built twice with one thread and with two threads; returns the
// first build's outputs.
Outputs expectDeterministic(const Mesh& mesh, const Image& texture) {
  const Outputs first = buildOutputs(mesh, texture, 1);
  const Outputs again = buildOutputs(mesh, texture, 1);
  const Outputs two_threads = buildOutputs(mesh, texture, 2);
  expectIdentical(first, again, "1 thread, built twice");
  expectIdentical(first, two_threads, "1 thread vs 2 threads");
  // The build did real work: a polycube with tiles, so equality is not that of two empty assets.
  const PolytileAsset asset = parseAsset(first.asset, "determinism");
  EXPECT_GT(asset.faces.size(), 100u);
  EXPECT_GT(asset.tile_count, 4u);
  return first;
}

TEST(Determinism, SharedMeshAssetIsIdenticalRunToRunAndForOneOrTwoThreads) {
  const Mesh mesh = test::loadSharedMesh("spot");
  const Image texture = loadImage(test::sharedAsset("textures/gimp-stone33.png"));
  const Outputs seed_1 = expectDeterministic(mesh, texture);
  // The comparison can fail: another seed gives another asset.
  EXPECT_TRUE(firstDifference(seed_1.asset, buildOutputs(mesh, texture, 1, 2).asset).has_value());
}

TEST(Determinism, BundledAssetIsIdenticalRunToRunAndForOneOrTwoThreads) {
  expectDeterministic(loadMesh(kBundled / "bangle.obj"), loadImage(kBundled / "cobblestone.png"));
}

// ---- the CLI, in separate processes: nothing may depend on addresses (ASLR), the clock or
// the environment ----

using test::runCli;

std::vector<uint8_t> readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in) << "cannot read " << path;
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Determinism, CliBuildWritesIdenticalFilesAcrossProcessesAndThreadCounts) {
  const fs::path dir = test::scratchDir("determinism_cli");
  const std::string inputs = "--mesh '" + (kBundled / "bangle.obj").string() + "' --texture '" +
                             (kBundled / "cobblestone.png").string() + "' --resolution " +
                             std::to_string(kResolution) + " --tile-size " +
                             std::to_string(kTileSize) + " --gutter " + std::to_string(kGutter);
  std::vector<std::vector<uint8_t>> files;
  for (const auto& [name, threads] : {std::pair{"a", 1}, std::pair{"b", 1}, std::pair{"c", 2}}) {
    const fs::path output = dir / (std::string(name) + ".ptl");
    const test::CliResult result = runCli("build " + inputs + " --threads " + std::to_string(threads) +
                                    " -o '" + output.string() + "'");
    ASSERT_EQ(result.exit_code, 0) << result.output;
    files.push_back(readBytes(output));
  }
  expectSameBytes(files[0], files[1], "two processes, 1 thread");
  expectSameBytes(files[0], files[2], "1 thread vs 2 threads");
  // The CLI writes what the library builds with the same options (the flags above, the rest
  // at the CLI's defaults, which are BuildOptions' defaults).
  const Mesh mesh = loadMesh(kBundled / "bangle.obj");
  expectSameBytes(files[0],
                  buildOutputs(mesh, loadImage(kBundled / "cobblestone.png"), 1).asset,
                  "CLI vs library (do the CLI's defaults still match BuildOptions'?)");
}

}  // namespace
}  // namespace polytile
