// The command line on good and bad input: clear one-line errors, non-zero exits, and no
// output file when anything fails.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "io/image_io.h"

#include "support/test_support.h"

namespace polytile {
namespace {

namespace fs = std::filesystem;

using RunResult = test::CliResult;
using test::runCli;

fs::path writeFile(const fs::path& dir, const std::string& name, const std::string& contents) {
  const fs::path path = dir / name;
  std::ofstream(path, std::ios::binary) << contents;
  return path;
}

// Runs `polytile polycube` on `mesh` and expects a clean failure mentioning `reason`.
void expectCleanFailure(const fs::path& dir, const fs::path& mesh, const std::string& reason,
                        const std::string& extra = "") {
  const fs::path output = dir / "out.obj", stats = dir / "out.json";
  const RunResult result = runCli("polycube --mesh '" + mesh.string() + "' -o '" + output.string() +
                                  "' --stats '" + stats.string() + "' " + extra);
  EXPECT_EQ(result.exit_code, 1) << result.output;
  EXPECT_NE(result.output.find("polytile: error: "), std::string::npos) << result.output;
  EXPECT_NE(result.output.find(reason), std::string::npos) << result.output;
  EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n'), 1) << result.output;
  EXPECT_FALSE(fs::exists(output)) << mesh;
  EXPECT_FALSE(fs::exists(stats)) << mesh;
  for (const auto& entry : fs::directory_iterator(dir))
    EXPECT_EQ(entry.path().string().find(".tmp-"), std::string::npos) << entry.path();
}

TEST(Cli, PolycubeWritesObjAndStats) {
  const fs::path dir = test::scratchDir("cli_polycube");
  const fs::path output = dir / "teapot.obj", stats = dir / "teapot.json";
  const RunResult result =
      runCli("polycube --mesh '" + test::sharedAsset("meshes/teapot.obj").string() +
             "' --resolution 16 -o '" + output.string() + "' --stats '" + stats.string() +
             "' --verify");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  ASSERT_TRUE(fs::exists(output));
  std::ifstream json(stats);
  const std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  for (const char* key :
       {"\"triangles\"", "\"dims\"", "\"cube_size\"", "\"cubes\"", "\"surface_faces\"",
        "\"surface_edges\"", "\"surface_vertices\"", "\"euler_characteristic\"",
        "\"nonmanifold_vertices\": 0", "\"config_histogram\"", "\"model_cells\"",
        "\"model_cells_trivial\"", "\"model_area_in_trivial_cells\"",
        "\"unmapped_surface_vertices\"", "\"correction\": \"centre-inside\"", "\"timings_ms\"",
        "\"gpu_cpu_mismatches\": 0"})
    EXPECT_NE(text.find(key), std::string::npos) << key;
  // The OBJ is a closed quad mesh: every line after the header is a vertex or a quad.
  std::ifstream obj(output);
  std::string line;
  size_t quads = 0;
  while (std::getline(obj, line))
    if (line.rfind("f ", 0) == 0) ++quads;
  EXPECT_GT(quads, 100u);
}

TEST(Cli, BadMeshesFailCleanly) {
  const fs::path dir = test::scratchDir("cli_bad_meshes");
  expectCleanFailure(dir, writeFile(dir, "empty.obj", ""), "no triangles");
  expectCleanFailure(dir, writeFile(dir, "vertices_only.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
                     "no triangles");
  expectCleanFailure(dir, writeFile(dir, "nan.obj", "v nan 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
                     "not finite");
  expectCleanFailure(dir, writeFile(dir, "inf.obj", "v inf 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"),
                     "not finite");
  expectCleanFailure(dir, writeFile(dir, "index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n"),
                     "99");
  expectCleanFailure(
      dir, writeFile(dir, "degenerate.obj", "v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\nf 1 1 2\n"),
      "zero area");
  std::ifstream glb(test::sharedAsset("gltf/box01.glb"), std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(glb)), std::istreambuf_iterator<char>());
  expectCleanFailure(dir, writeFile(dir, "truncated.glb", bytes.substr(0, bytes.size() / 2)),
                     "truncated.glb");
  expectCleanFailure(dir, dir / "missing.obj", "missing.obj");
  expectCleanFailure(dir, writeFile(dir, "mesh.stl", "solid x\nendsolid x\n"), "mesh.stl");
}

TEST(Cli, LimitsFailUpFrontWithNumbers) {
  const fs::path dir = test::scratchDir("cli_limits");
  const fs::path mesh = test::sharedAsset("meshes/sphere.obj");
  expectCleanFailure(dir, mesh, "--max-memory", "--resolution 1024 --max-memory 64M");
  expectCleanFailure(dir, mesh, "cube size", "--cube-size 0.0001");
  const RunResult usage = runCli("polycube --mesh '" + mesh.string() + "' -o '" +
                                 (dir / "x.obj").string() + "' --resolution 0");
  EXPECT_EQ(usage.exit_code, 2) << usage.output;
  EXPECT_FALSE(fs::exists(dir / "x.obj"));
  const RunResult no_folder = runCli("polycube --mesh '" + mesh.string() +
                                     "' -o /nonexistent/folder/x.obj --resolution 8");
  EXPECT_EQ(no_folder.exit_code, 1) << no_folder.output;
  EXPECT_NE(no_folder.output.find("does not exist"), std::string::npos) << no_folder.output;
}

TEST(Cli, ExtremeButFiniteCoordinatesWork) {
  const fs::path dir = test::scratchDir("cli_extreme");
  std::string obj;
  const double scale = 1e30;
  for (int i = 0; i < 8; ++i)
    obj += "v " + std::to_string((i & 1) * scale) + " " + std::to_string((i >> 1 & 1) * scale) +
           " " + std::to_string((i >> 2 & 1) * scale) + "\n";
  obj += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
  const fs::path mesh = writeFile(dir, "huge.obj", obj);
  const RunResult result = runCli("polycube --mesh '" + mesh.string() + "' --resolution 8 -o '" +
                                  (dir / "huge_polycube.obj").string() + "' --verify");
  EXPECT_EQ(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find("512 cubes"), std::string::npos) << result.output;
}

TEST(Cli, DemoRunsFromTheBundledAssets) {
  const fs::path dir = test::scratchDir("cli_demo");
  const RunResult result = runCli("demo -o '" + dir.string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  for (const char* file : {"demo_polycube.obj", "demo.ptl", "demo_net.png", "demo_sheet.png", "demo_compare.png", "demo_stats.json"})
    EXPECT_TRUE(fs::exists(dir / file)) << file;
  const Image sheet = loadImage(dir / "demo_sheet.png");
  EXPECT_EQ(sheet.width, 4 * 320);
  EXPECT_EQ(sheet.height, 3 * 240);
}

// `polytile render`: an image and stats from an asset; bad requests fail cleanly without
// writing anything.
TEST(Cli, RenderDrawsAnAssetAndRefusesBadRequests) {
  const fs::path dir = test::scratchDir("cli_render");
  const std::string mesh = test::sharedAsset("meshes/sphere.obj").string();
  const std::string texture = test::sharedAsset("textures/gimp-walnut.png").string();
  const fs::path asset = dir / "sphere.ptl";
  ASSERT_EQ(runCli("build --mesh '" + mesh + "' --texture '" + texture + "' --resolution 12 --tile-size 32 -o '" +
                   asset.string() + "'")
                .exit_code,
            0);
  const fs::path image = dir / "sphere.png", stats = dir / "sphere.json";
  const RunResult result = runCli("render --mesh '" + mesh + "' --asset '" + asset.string() +
                                  "' --width 160 --height 120 --turntable 2 -o '" + image.string() + "' --stats '" +
                                  stats.string() + "'");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  const Image rendered = loadImage(image);
  EXPECT_EQ(rendered.width, 320);
  EXPECT_EQ(rendered.height, 120);
  EXPECT_TRUE(fs::exists(stats));

  const fs::path refused = dir / "refused.png";
  const auto expectRefused = [&](const std::string& arguments, const std::string& reason) {
    const RunResult run = runCli("render -o '" + refused.string() + "' " + arguments);
    EXPECT_NE(run.exit_code, 0) << run.output;
    EXPECT_NE(run.output.find(reason), std::string::npos) << run.output;
    EXPECT_FALSE(fs::exists(refused)) << arguments;
  };
  const std::string with_asset = "--mesh '" + mesh + "' --asset '" + asset.string() + "'";
  expectRefused("--mesh '" + test::sharedAsset("meshes/torus.obj").string() + "' --asset '" + asset.string() + "'",
                "built from another mesh");
  expectRefused(with_asset + " --width 0", "--width");
  expectRefused(with_asset + " --msaa 64", "msaa 64");
  expectRefused(with_asset + " --shader triplanar", "needs the texture");
  expectRefused(with_asset + " --shader fancy", "unknown shader");
  expectRefused("--mesh '" + mesh + "'", "needs --asset");
  // An asset of another format version.
  std::vector<char> bytes;
  {
    std::ifstream in(asset, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  bytes[8] = char(99);  // the version field follows the 8-byte magic
  const fs::path other = writeFile(dir, "other.ptl", std::string(bytes.begin(), bytes.end()));
  expectRefused("--mesh '" + mesh + "' --asset '" + other.string() + "'", "version");
}

// `polytile build` on bad textures and tile sizes: one line naming the numbers, no asset.
void expectBuildFailure(const fs::path& dir, const fs::path& texture, const std::string& reason,
                        const std::string& extra = "") {
  const fs::path output = dir / "out.ptl";
  const RunResult result =
      runCli("build --mesh '" + test::sharedAsset("meshes/sphere.obj").string() + "' --texture '" +
             texture.string() + "' --resolution 8 -o '" + output.string() + "' " + extra);
  EXPECT_EQ(result.exit_code, result.output.find("polytile: error") != std::string::npos ? 1 : 2)
      << result.output;
  EXPECT_NE(result.exit_code, 0) << result.output;
  EXPECT_NE(result.output.find(reason), std::string::npos) << result.output;
  EXPECT_FALSE(fs::exists(output)) << result.output;
}

TEST(Cli, BuildWritesAnAssetAndStats) {
  const fs::path dir = test::scratchDir("cli_build");
  const fs::path asset = dir / "teapot.ptl", stats = dir / "teapot.json", net = dir / "net.png";
  const RunResult result =
      runCli("build --mesh '" + test::sharedAsset("meshes/teapot.obj").string() + "' --texture '" +
             test::sharedAsset("textures/unsplash-water.jpg").string() + "' --resolution 16 -o '" +
             asset.string() + "' --stats '" + stats.string() + "' --dump-net '" + net.string() +
             "' --dump-tiles '" + (dir / "tiles").string() + "' --tile-size 48 --synthesis quilt");
  ASSERT_EQ(result.exit_code, 0) << result.output;
  EXPECT_TRUE(fs::exists(asset));
  EXPECT_TRUE(fs::exists(net));
  EXPECT_TRUE(fs::exists(dir / "tiles" / "tile_0000.png"));
  std::ifstream json(stats);
  const std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  for (const char* key :
       {"\"surface_faces\"", "\"distinct_tiles\"", "\"tile_size\": 48", "\"gutter\": 8",
        "\"samples_per_axis\": 2", "\"synthesis\": \"quilt\"", "\"seed\": 1", "\"mean_seam_cost\"",
        "\"tile_synthesis\"", "\"optimization\": \"relax\"",
        "\"optimization_refinement_sweeps\": 1", "\"optimization_coarse_vertices\": 0"})
    EXPECT_NE(text.find(key), std::string::npos) << key;
}

TEST(Cli, BuildIsDeterministicWhateverTheThreadCount) {
  const fs::path dir = test::scratchDir("cli_build_determinism");
  auto build = [&](const std::string& name, const std::string& extra) {
    const fs::path asset = dir / name;
    const RunResult result =
        runCli("build --mesh '" + test::sharedAsset("meshes/bunny.obj").string() + "' --texture '" +
               test::sharedAsset("textures/gimp-brick.png").string() + "' --resolution 20 -o '" +
               asset.string() + "' " + extra);
    EXPECT_EQ(result.exit_code, 0) << result.output;
    std::ifstream file(asset, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  };
  const std::string one = build("one.ptl", "--threads 1"), two = build("two.ptl", "--threads 2");
  const std::string again = build("again.ptl", "--threads 2");
  const std::string other_seed = build("seed.ptl", "--seed 2");
  EXPECT_FALSE(one.empty());
  EXPECT_EQ(one, two);
  EXPECT_EQ(two, again);
  EXPECT_NE(one, other_seed);
  // The refinement of --optimize full too.
  const std::string full_one = build("full_one.ptl", "--optimize full --threads 1");
  EXPECT_EQ(full_one, build("full_two.ptl", "--optimize full --threads 2"));
  EXPECT_NE(full_one, one);
}

// --optimize full maps the mesh subdivided; render, eval and export redo the subdivision from
// the mesh and use it. --subdivide sets it or turns it off; a bad value fails cleanly.
TEST(Cli, AFullBuildMapsItsSubdivisionEverywhere) {
  const fs::path dir = test::scratchDir("cli_subdivision");
  const std::string mesh = test::sharedAsset("meshes/sphere.obj").string();
  const std::string texture = test::sharedAsset("textures/gimp-walnut.png").string();
  const fs::path asset = dir / "full.ptl", stats = dir / "build.json";
  const RunResult built =
      runCli("build --mesh '" + mesh + "' --texture '" + texture + "' --resolution 12 --cpu " +
             "--tile-size 32 --optimize full -o '" + asset.string() + "' --stats '" +
             stats.string() + "'");
  ASSERT_EQ(built.exit_code, 0) << built.output;
  EXPECT_NE(built.output.find("(the mesh subdivided to edges of at most 0.3 cubes)"),
            std::string::npos)
      << built.output;
  std::ifstream stats_file(stats);
  const std::string text((std::istreambuf_iterator<char>(stats_file)),
                         std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"subdivision_edge\": 0.3"), std::string::npos) << text;
  EXPECT_EQ(text.find("\"mapped_vertices\": 642,"), std::string::npos) << "subdivided: " << text;
  // Relaxed first on the mesh subdivided to edges of 0.6 cubes (kFullCoarseEdgeFactor).
  EXPECT_NE(built.output.find("relaxed first on "), std::string::npos) << built.output;
  EXPECT_NE(built.output.find("(edges of at most 0.6 cubes)"), std::string::npos) << built.output;
  EXPECT_EQ(text.find("\"optimization_coarse_vertices\": 0,"), std::string::npos) << text;

  const fs::path picture = dir / "full.png", render_stats = dir / "render.json";
  const RunResult rendered = runCli("render --mesh '" + mesh + "' --asset '" + asset.string() +
                                    "' --width 96 --height 64 -o '" + picture.string() +
                                    "' --stats '" + render_stats.string() + "'");
  EXPECT_EQ(rendered.exit_code, 0) << rendered.output;
  EXPECT_TRUE(fs::exists(picture));
  std::ifstream render_file(render_stats);
  const std::string render_text((std::istreambuf_iterator<char>(render_file)),
                                std::istreambuf_iterator<char>());
  EXPECT_NE(render_text.find("\"optimization\": \"full\""), std::string::npos) << render_text;
  const RunResult evaluated =
      runCli("eval --mesh '" + mesh + "' --asset '" + asset.string() +
             "' --samples 2000 --stats '" + (dir / "eval.json").string() + "'");
  EXPECT_EQ(evaluated.exit_code, 0) << evaluated.output;
  const RunResult exported = runCli("export --mesh '" + mesh + "' --asset '" + asset.string() +
                                    "' -o '" + (dir / "full.glb").string() + "'");
  EXPECT_EQ(exported.exit_code, 0) << exported.output;
  EXPECT_EQ(exported.output.find("642 vertices"), std::string::npos) << exported.output;
  // The export holds the subdivision; given as the mesh, it is taken as it is.
  const RunResult from_export = runCli("eval --mesh '" + (dir / "full.glb").string() +
                                       "' --asset '" + asset.string() + "' --samples 2000");
  EXPECT_EQ(from_export.exit_code, 0) << from_export.output;

  const fs::path off = dir / "off.ptl";
  const RunResult unsubdivided =
      runCli("build --mesh '" + mesh + "' --texture '" + texture + "' --resolution 12 --cpu " +
             "--tile-size 32 --optimize full --subdivide off -o '" + off.string() + "'");
  EXPECT_EQ(unsubdivided.exit_code, 0) << unsubdivided.output;
  EXPECT_NE(unsubdivided.output.find("coordinates: full on 642 vertices, "), std::string::npos)
      << unsubdivided.output;
  for (const std::string bad : {"0", "-1", "fine", "0.3x", "100"}) {
    const fs::path refused = dir / "refused.ptl";
    const RunResult result =
        runCli("build --mesh '" + mesh + "' --texture '" + texture + "' --resolution 12 --cpu " +
               "--optimize full --subdivide '" + bad + "' -o '" + refused.string() + "'");
    EXPECT_EQ(result.exit_code, 1) << bad << ": " << result.output;
    EXPECT_NE(result.output.find("--subdivide must be auto, off or a length in cubes"),
              std::string::npos)
        << result.output;
    EXPECT_EQ(std::count(result.output.begin(), result.output.end(), '\n'), 1) << result.output;
    EXPECT_FALSE(fs::exists(refused));
  }
}

TEST(Cli, BadTexturesAndTileSizesFailCleanly) {
  const fs::path dir = test::scratchDir("cli_bad_textures");
  const fs::path brick = test::sharedAsset("textures/gimp-brick.png");  // 96x96
  expectBuildFailure(dir, dir / "missing.png", "missing.png");
  expectBuildFailure(dir, writeFile(dir, "empty.png", ""), "empty.png");
  expectBuildFailure(dir, writeFile(dir, "text.png", "this is not an image at all"), "text.png");
  std::ifstream png(brick, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(png)), std::istreambuf_iterator<char>());
  expectBuildFailure(dir, writeFile(dir, "truncated.png", bytes.substr(0, bytes.size() / 3)),
                     "truncated.png");
  expectBuildFailure(dir, brick, "96x96", "--tile-size 128");
  // The message names the largest tile that fits: the gutter kept, else a smaller one.
  expectBuildFailure(dir, brick, "needs samples of 144x144; --tile-size 80 fits it",
                     "--tile-size 128");
  expectBuildFailure(dir, brick, "--tile-size 64 --gutter 16 fits it",
                     "--tile-size 128 --gutter 32");
  expectBuildFailure(dir, brick, "multiple", "--tile-size 36");
  expectBuildFailure(dir, brick, "0", "--tile-size 0");
  expectBuildFailure(dir, brick, "-8", "--tile-size -8");
  expectBuildFailure(dir, brick, "2048", "--tile-size 2048");
  expectBuildFailure(dir, brick, "power of two", "--gutter 6 --tile-size 48");
  expectBuildFailure(dir, brick, "4", "--tile-size 16 --gutter 8");
  expectBuildFailure(dir, test::sharedAsset("meshes/cube.obj"), "cube.obj");
}

TEST(Cli, EverySubcommandHasHelp) {
  for (const char* command : {"demo", "polycube", "build"}) {
    const RunResult result = runCli(std::string(command) + " --help");
    EXPECT_EQ(result.exit_code, 0) << command;
    EXPECT_NE(result.output.find("--"), std::string::npos) << command;
  }
}

}  // namespace
}  // namespace polytile
