// The polytile shading modes of the renderer: the forward path against the CPU reference (the
// G-buffer's positions through mapPoint and a bilinear level-0 fetch), every mode renders
// without unmapped pixels, and the tile borders are invisible in screen space.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <utility>

#include <gtest/gtest.h>

#include "core/error.h"
#include "eval/surface_sampling.h"
#include "io/image_io.h"
#include "mapping/polycell_gpu.h"
#include "mapping/polycell_map.h"
#include "pipeline/build_pipeline.h"
#include "pipeline/render_pipeline.h"
#include "render/render.h"
#include "support/test_support.h"
#include "vk/context.h"
#include "wang/tile_set.h"

namespace polytile {
namespace {

struct Fixture {
  Mesh mesh;
  Image texture;
  PolytileAsset asset;
};

const Fixture& spot() {
  static const Fixture fixture = [] {
    Fixture f;
    f.mesh = test::loadSharedMesh("spot");
    f.texture = loadImage(test::sharedAsset("textures/gimp-brick.png"));
    BuildOptions options;
    options.polycube.grid.resolution = 32;
    options.polycube.voxelizer = Voxelizer::Cpu;
    options.tiles.tile_size = 64;
    options.tiles.synthesis.method = Synthesis::Quilt;
    const BuildReport report = runBuildPipeline(f.mesh, f.texture, options, nullptr);
    f.asset = makeAsset(f.mesh, report, options);
    return f;
  }();
  return fixture;
}

// An asset on the device, a renderer drawing its mesh with it, and the compute mapper. The
// renderer draws each triangle with the pipeline of its case (triangleCases), as `polytile
// render` does, so every forward and deferred comparison below checks that split too.
struct PolycellScene {
  const Mesh& mesh;
  PolycellTables tables;
  PolycellResources resources;
  GpuPolycellMapper mapper;
  Renderer renderer;
  PolycellScene(const PolytileAsset& asset, const Mesh& mesh_in)
      : mesh(mesh_in),
        tables(buildPolycellTables(asset, &mesh_in)),
        resources(test::sharedContext(), tables, asset),
        mapper(test::sharedContext(), resources),
        renderer(test::sharedContext(), mesh_in, Image{}) {
    renderer.setPolycell(&resources);
    renderer.setTriangleCases(triangleCases(tables, mesh));
  }
  // Maps `positions` (one per vertex) instead of the mesh's own.
  void setPolytilePositions(std::span<const glm::vec3> positions) {
    renderer.setPolytilePositions(positions);
    renderer.setTriangleCases(triangleCases(tables, mesh, positions));
  }
};

// The deferred path's image against the forward one, lit and unlit: rounding of the sRGB
// encode (hardware vs encodeSrgb8) and of the G-buffer's float32 copies, a unit here and there.
void expectDeferredMatchesForward(PolycellScene& scene, const Mesh& mesh, RenderOptions options,
                                  const char* what) {
  for (bool lit : {false, true}) {
    options.lit = lit;
    const Image forward = scene.renderer.render(options).image;
    const Image deferred = renderDeferred(scene.renderer, scene.mapper, mesh, options);
    ASSERT_EQ(forward.rgba.size(), deferred.rgba.size());
    size_t over = 0;
    double total = 0.0;
    for (size_t i = 0; i < forward.rgba.size(); ++i) {
      const int difference = std::abs(int(forward.rgba[i]) - int(deferred.rgba[i]));
      total += difference;
      over += difference > 4;
    }
    EXPECT_LT(total / double(forward.rgba.size()), 0.1) << what << ", lit " << lit;
    EXPECT_LT(double(over), 1e-3 * double(forward.rgba.size())) << what << ", lit " << lit;
    std::printf("%s, deferred vs forward (lit %d): mean %.4f, %zu bytes over 4\n", what, int(lit),
                total / double(forward.rgba.size()), over);
  }
}

TEST(RenderPolytile, EveryShaderRenders) {
  const Fixture& f = spot();
  const auto dir = test::scratchDir("render_polytile");
  for (RenderShader shader : {RenderShader::Polytile, RenderShader::Triplanar, RenderShader::Naive,
                              RenderShader::Polycube, RenderShader::Cells, RenderShader::Distortion,
                              RenderShader::Borders}) {
    RenderViewOptions options;
    options.shader = shader;
    options.render.width = 320;
    options.render.height = 240;
    const RenderViewResult result =
        renderView(test::sharedContext(), f.mesh, f.asset, &f.texture, options);
    writePng(dir / (std::string(renderShaderName(shader)) + ".png"), result.image);
    // No magenta (unmapped) pixels.
    size_t magenta = 0;
    for (size_t i = 0; i < result.image.rgba.size(); i += 4)
      magenta += result.image.rgba[i] > 200 && result.image.rgba[i + 1] < 40 &&
                 result.image.rgba[i + 2] > 200;
    EXPECT_EQ(magenta, 0u) << renderShaderName(shader);
  }
}

double srgbToLinearByte(uint8_t value) {
  const double c = value / 255.0;
  return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
}
double linearToSrgb(double c) {
  c = std::clamp(c, 0.0, 1.0);
  return c <= 0.0031308 ? 12.92 * c : 1.055 * std::pow(c, 1.0 / 2.4) - 0.055;
}

// Bilinear level-0 fetch of stored tile `tile` at stored coordinates (gutters included), in
// linear light, clamped to the stored image like the sampler.
glm::dvec3 fetchLevel0(const PolytileAsset& asset, uint32_t tile, glm::dvec2 texcoord) {
  const int n = asset.storedSize(0);
  const uint8_t* texels = asset.mip_texels[0].data() + size_t(tile) * size_t(n) * size_t(n) * 4;
  const glm::dvec2 x = texcoord * double(n) - 0.5;
  const glm::ivec2 base(glm::floor(x));
  const glm::dvec2 f = x - glm::dvec2(base);
  glm::dvec3 sum(0.0);
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const int i = std::clamp(base.x + dx, 0, n - 1), j = std::clamp(base.y + dy, 0, n - 1);
      const uint8_t* t = texels + (size_t(j) * size_t(n) + size_t(i)) * 4;
      const double w = (dx ? f.x : 1.0 - f.x) * (dy ? f.y : 1.0 - f.y);
      sum += w * glm::dvec3(srgbToLinearByte(t[0]), srgbToLinearByte(t[1]), srgbToLinearByte(t[2]));
    }
  return sum;
}

// The views are specialization constants of one shader: each pipeline shows its own view.
// Cells: every pixel one of the six class colours (fallbacks darker) and several classes seen;
// borders: the tiles with yellow lines and nothing else changed; distortion: the heat ramp,
// mostly blue (anisotropy below 2^0.75) with some red where the map stretches.
TEST(RenderPolytile, EachViewShowsWhatItNames) {
  const Fixture& f = spot();
  PolycellScene scene(f.asset, f.mesh);
  RenderOptions options;
  options.width = 640;
  options.height = 480;
  options.lit = false;
  const GBuffer gbuffer = scene.renderer.renderGBuffer(options);
  const auto render = [&](ShadingMode mode) {
    options.mode = mode;
    return scene.renderer.render(options).image;
  };
  const Image tiles = render(ShadingMode::Polytile), cells = render(ShadingMode::Cells),
              borders = render(ShadingMode::TileBorders),
              distortion = render(ShadingMode::Distortion);
  const glm::dvec3 class_colours[6] = {{0.90, 0.30, 0.25}, {0.95, 0.70, 0.20}, {0.35, 0.70, 0.35},
                                       {0.25, 0.55, 0.90}, {0.60, 0.40, 0.85}, {0.30, 0.80, 0.80}};
  const auto byte = [](const Image& image, size_t i, int c) {
    return int(image.rgba[i * 4 + size_t(c)]);
  };
  size_t covered = 0, not_a_class = 0, yellow = 0, changed_by_borders = 0, bluish = 0, reddish = 0;
  std::array<size_t, 6> per_class{};
  for (size_t i = 0; i < gbuffer.coverage.size(); ++i) {
    if (!gbuffer.coverage[i]) continue;
    ++covered;
    int match = -1;
    for (int k = 0; k < 6 && match < 0; ++k)
      for (double scale : {1.0, 0.45}) {
        bool same = true;
        for (int c = 0; c < 3; ++c)
          same = same &&
                 std::abs(byte(cells, i, c) -
                          int(std::lround(linearToSrgb(class_colours[k][c] * scale) * 255.0))) <= 1;
        if (same) match = k;
      }
    if (match < 0)
      ++not_a_class;
    else
      ++per_class[size_t(match)];
    const bool is_yellow = byte(borders, i, 0) == 255 && std::abs(byte(borders, i, 1) - 243) <= 1 &&
                           std::abs(byte(borders, i, 2) - 89) <= 1;
    yellow += is_yellow;
    bool same_as_tiles = true;
    for (int c = 0; c < 3; ++c)
      same_as_tiles = same_as_tiles && byte(borders, i, c) == byte(tiles, i, c);
    changed_by_borders += !is_yellow && !same_as_tiles;
    bluish += byte(distortion, i, 2) > byte(distortion, i, 0);
    reddish += byte(distortion, i, 0) > byte(distortion, i, 2);
  }
  ASSERT_GT(covered, 5000u);
  EXPECT_EQ(not_a_class, 0u);
  EXPECT_GE(std::count_if(per_class.begin(), per_class.end(), [](size_t n) { return n > 0; }), 3);
  EXPECT_GT(yellow, covered / 50);
  EXPECT_LT(yellow, covered * 4 / 5);
  EXPECT_EQ(changed_by_borders, 0u);
  EXPECT_GT(bluish, covered / 2);
  EXPECT_GT(reddish, covered / 200);
  std::printf("views: %zu covered pixels, borders %zu, distortion blue %zu red %zu\n", covered,
              yellow, bluish, reddish);
}

// Lookups within gpu::kPolytileCornerRadius texels of a tile corner read the circle of that
// radius (the edge's end texel, which only one of the edge's two tiles shows, is never
// reached): the include on the GPU does what storedTexcoord does, and it changes what is read.
TEST(RenderPolytile, CornerLookupsArePinnedAsOnTheCpu) {
  const Fixture& f = spot();
  PolycellScene scene(f.asset, f.mesh);
  const gpu::PolytileUniforms& uniforms = scene.tables.uniforms;
  const double t = uniforms.tiles.x, g = uniforms.tiles.y, radius = gpu::kPolytileCornerRadius;
  std::vector<glm::vec3> points;
  std::vector<PolycellPoint> expected_points;
  for (const SurfaceSample& sample : sampleSurface(f.mesh, 400000, 17)) {
    const glm::vec3 p(sample.position);
    const PolycellPoint point = mapPoint(scene.tables, glm::dvec3(p));
    if (point.kind != PolycellKind::Direct) continue;
    const glm::dvec2 from_corner = (point.tile_uv - glm::floor(point.tile_uv + 0.5)) * t;
    const double d = glm::length(from_corner);
    // Away from the corner itself and from the face borders, where float and double may pick
    // other faces or directions.
    if (d < 0.05 || d > radius ||
        std::min(std::fabs(from_corner.x), std::fabs(from_corner.y)) < 0.01)
      continue;
    points.push_back(p);
    expected_points.push_back(point);
  }
  ASSERT_GT(points.size(), 200u);
  const std::vector<GpuPolycellPoint> gpu_points = scene.mapper.map(points);
  ASSERT_EQ(gpu_points.size(), points.size());
  size_t compared = 0, changed = 0, far = 0;
  double worst = 0.0;
  for (size_t i = 0; i < points.size(); ++i) {
    const PolycellPoint& cpu = expected_points[i];
    const GpuPolycellPoint& gpu_point = gpu_points[i];
    if (gpu_point.tile != cpu.tile) continue;
    ++compared;
    const glm::dvec3 pinned = fetchLevel0(f.asset, cpu.tile, storedTexcoord(uniforms, cpu.tile_uv));
    const glm::dvec3 unpinned =
        fetchLevel0(f.asset, cpu.tile, (glm::dvec2(g) + cpu.tile_uv * t) / (t + 2.0 * g));
    const double error = glm::length(glm::dvec3(glm::vec3(gpu_point.colour)) - pinned);
    worst = std::max(worst, error);
    far += error > 0.02;
    changed += glm::length(unpinned - pinned) > 0.05;
  }
  std::printf("corner lookups: %zu compared, %zu read other texels than unpinned, worst %.4f\n",
              compared, changed, worst);
  EXPECT_GT(compared, points.size() * 99 / 100);
  EXPECT_LT(double(far), 0.01 * double(compared)) << far << " of " << compared;
  EXPECT_GT(changed, compared / 10) << "the pin must change what a corner lookup reads";
}

// The forward path against the CPU reference: each pixel's G-buffer position through mapPoint
// and a bilinear level-0 fetch (the GPU samples level 0 only here: RenderOptions::mipmaps off).
// The forward image of `scene` (polytile, unlit, mip 0) against the CPU reference mapper on
// its G-buffer (position and normal). Tolerance: 8-bit rounding and float vs double texture
// coordinates (1e-4 of a tile moves a bilinear fetch by 0.006 texels); pixels on a tile border
// may pick the other tile. Returns how many covered pixels mapped through the cell across
// (PolycellPoint::other_side).
size_t expectForwardMatchesCpu(PolycellScene& scene, const PolytileAsset& asset,
                               RenderOptions options, const char* what) {
  options.mode = ShadingMode::Polytile;
  options.lit = false;
  options.mipmaps = false;
  const Image image = scene.renderer.render(options).image;
  const GBuffer gbuffer = scene.renderer.renderGBuffer(options);
  size_t covered = 0, far = 0, other_side = 0, blended = 0, blended_far = 0;
  double total = 0.0;
  for (size_t i = 0; i < gbuffer.coverage.size(); ++i) {
    if (!gbuffer.coverage[i]) continue;
    const ThinPartBlend blend =
        mapPointBlend(scene.tables, glm::dvec3(glm::vec3(gbuffer.position[i])),
                      glm::dvec3(glm::vec3(gbuffer.normal[i])));
    const PolycellPoint& point = blend.dominant();
    EXPECT_TRUE(point.mapped()) << what;
    if (!point.mapped()) return other_side;
    other_side += point.other_side;
    blended += blend.across_weight > 0.0 && blend.across_weight < 1.0;
    auto fetch = [&](const PolycellPoint& p) {
      return fetchLevel0(asset, p.tile, storedTexcoord(scene.tables.uniforms, p.tile_uv));
    };
    const double w = blend.across_weight;
    const glm::dvec3 expected = w >= 1.0  ? fetch(blend.across)
                                : w > 0.0 ? (1.0 - w) * fetch(blend.own) + w * fetch(blend.across)
                                          : fetch(blend.own);
    double difference = 0.0;
    for (int c = 0; c < 3; ++c)
      difference = std::max(difference, std::fabs(linearToSrgb(expected[c]) * 255.0 -
                                                  double(image.rgba[i * 4 + size_t(c)])));
    ++covered;
    total += difference;
    far += difference > 8.0;
    blended_far += w > 0.0 && w < 1.0 && difference > 8.0;
  }
  EXPECT_GT(covered, 5000u) << what;
  EXPECT_LT(total / double(covered), 1.0) << what;
  EXPECT_LT(double(far), 0.002 * double(covered))
      << what << ": " << far << " of " << covered << " pixels differ by more than 8/255";
  // The blends on their own, too few to move the figures above.
  EXPECT_LE(double(blended_far), 0.02 * double(blended))
      << what << ": " << blended_far << " of " << blended
      << " blended pixels differ by more than 8/255";
  std::printf(
      "%s, forward vs CPU: mean max-channel difference %.3f / 255, %zu of %zu pixels over "
      "8, %zu mapped through the cell across, %zu blended\n",
      what, total / double(covered), far, covered, other_side, blended);
  return other_side;
}

TEST(RenderPolytile, ForwardMatchesTheCpuReference) {
  const Fixture& f = spot();
  PolycellScene scene(f.asset, f.mesh);
  RenderOptions options;
  options.width = 320;
  options.height = 240;
  expectForwardMatchesCpu(scene, f.asset, options, "spot");
}

// expectForwardMatchesCpu on `mesh` built at `resolution` with gimp-brick tiles, 320x240, from
// each (yaw, name) view; returns how many pixels mapped through the cell across.
size_t expectForwardMatchesCpuFrom(const Mesh& mesh, int resolution,
                                   std::initializer_list<std::pair<double, const char*>> views,
                                   std::optional<double> pitch = std::nullopt) {
  const Image texture = loadImage(test::sharedAsset("textures/gimp-brick.png"));
  const PolytileAsset asset = test::buildTestAsset(mesh, texture, resolution);
  PolycellScene scene(asset, mesh);
  RenderOptions options;
  options.width = 320;
  options.height = 240;
  if (pitch) options.camera.pitch_degrees = *pitch;
  size_t other_side = 0;
  for (const auto& [yaw, what] : views) {
    options.camera.yaw_degrees = yaw;
    other_side += expectForwardMatchesCpu(scene, asset, options, what);
  }
  return other_side;
}

// The penguin at 32: its flippers are slabs one cube thick, whose rims fade from one side
// into the other across the cell face between them (kPolytileSlabBand).
TEST(RenderPolytile, SlabRimsMatchTheCpuReference) {
  expectForwardMatchesCpuFrom(test::loadSharedMesh("penguin"), 32,
                              {{30.0, "penguin, front"}, {120.0, "penguin, side"}});
}

// The bytes in which two images differ.
size_t differentBytes(const Image& a, const Image& b) {
  EXPECT_EQ(a.rgba.size(), b.rgba.size());
  size_t different = 0;
  for (size_t i = 0; i < std::min(a.rgba.size(), b.rgba.size()); ++i)
    different += a.rgba[i] != b.rgba[i];
  return different;
}

// Each triangle drawn with the pipeline of its case (triangleCases: flat cells, direct cells,
// any cells, thin parts) gives the image of drawing every triangle with the one that handles
// everything: the penguin at 32 (flippers one cube thick, thin wings) and spot (flat faces); so
// do their pixels in the deferred shade, which the G-buffer marks with their cases.
TEST(RenderPolytile, TriangleCaseSplitDrawsTheSameImage) {
  const Image texture = loadImage(test::sharedAsset("textures/gimp-brick.png"));
  for (const char* name : {"penguin", "spot"}) {
    const Mesh mesh = test::loadSharedMesh(name);
    const PolytileAsset asset = test::buildTestAsset(mesh, texture, 32);
    PolycellScene scene(asset, mesh);
    const std::vector<TriangleCase> cases = triangleCases(scene.tables, mesh);
    RenderOptions options;
    options.width = 320;
    options.height = 240;
    options.mode = ShadingMode::Polytile;
    for (double yaw : {30.0, 120.0, 250.0}) {
      options.camera.yaw_degrees = yaw;
      scene.renderer.setTriangleCases(cases);
      const Image split = scene.renderer.render(options).image;
      const Image split_deferred = renderDeferred(scene.renderer, scene.mapper, mesh, options);
      const GBuffer split_gbuffer = scene.renderer.renderGBuffer(options);
      scene.renderer.setTriangleCases({});
      const Image whole = scene.renderer.render(options).image;
      const Image whole_deferred = renderDeferred(scene.renderer, scene.mapper, mesh, options);
      const GBuffer whole_gbuffer = scene.renderer.renderGBuffer(options);
      EXPECT_EQ(differentBytes(split, whole), 0u) << name << ", yaw " << yaw;
      EXPECT_EQ(differentBytes(split_deferred, whole_deferred), 0u)
          << name << ", deferred, yaw " << yaw;
      // The G-buffer marks the cases: every one on some pixel (the mesh has them all in view),
      // ThinPart everywhere without the split and where uncovered; the normals read back alike.
      size_t pixels_of[kTriangleCaseCount] = {};
      for (size_t i = 0; i < split_gbuffer.cases.size(); ++i) {
        ASSERT_EQ(whole_gbuffer.cases[i], TriangleCase::ThinPart) << "pixel " << i;
        if (!split_gbuffer.coverage[i]) {
          ASSERT_EQ(split_gbuffer.cases[i], TriangleCase::ThinPart) << "pixel " << i;
          continue;
        }
        ++pixels_of[int(split_gbuffer.cases[i])];
        ASSERT_EQ(split_gbuffer.normal[i], whole_gbuffer.normal[i]) << "pixel " << i;
      }
      for (int c = 0; c < kTriangleCaseCount; ++c) {
        if (c == int(TriangleCase::AnyCells)) continue;  // fallbacks and Stair6b cells are rare
        EXPECT_GT(pixels_of[c], 0u) << name << ", yaw " << yaw << ", case " << c;
      }
      std::printf(
          "%s, yaw %.0f: covered pixels by case (flat, direct, any, thin part) %zu %zu %zu %zu\n",
          name, yaw, pixels_of[0], pixels_of[1], pixels_of[2], pixels_of[3]);
    }
    EXPECT_THROW(scene.renderer.setTriangleCases(std::vector<TriangleCase>(3)), Error);
    std::vector<TriangleCase> bad = cases;
    bad[0] = TriangleCase(7);
    EXPECT_THROW(scene.renderer.setTriangleCases(bad), Error);
  }
}

// A small grid's tables store every brick (kPolytileEveryBrick), and the renderer and the shade
// then skip the brick index: the same image, forward and deferred, as through the tables that
// store only the bricks holding a record.
TEST(RenderPolytile, EveryBrickTablesDrawTheSameImage) {
  const Fixture& f = spot();
  PolycellScene scene(f.asset, f.mesh);
  PolycellTablesOptions sparse_options;
  sparse_options.every_brick_limit = 0;
  const PolycellTables sparse = buildPolycellTables(f.asset, &f.mesh, sparse_options);
  ASSERT_NE(scene.tables.uniforms.offsets.x & gpu::kPolytileEveryBrick, 0u);
  ASSERT_EQ(sparse.uniforms.offsets.x & gpu::kPolytileEveryBrick, 0u);
  EXPECT_LT(sparse.stats.bricks, scene.tables.stats.bricks);
  const PolycellResources sparse_resources(test::sharedContext(), sparse, f.asset);
  GpuPolycellMapper sparse_mapper(test::sharedContext(), sparse_resources);
  ASSERT_TRUE(scene.resources.everyBrick());
  ASSERT_FALSE(sparse_resources.everyBrick());
  RenderOptions options;
  options.width = 320;
  options.height = 240;
  options.mode = ShadingMode::Polytile;
  for (double yaw : {30.0, 200.0}) {
    options.camera.yaw_degrees = yaw;
    scene.renderer.setPolycell(&scene.resources);
    const Image every = scene.renderer.render(options).image;
    const Image every_deferred = renderDeferred(scene.renderer, scene.mapper, f.mesh, options);
    scene.renderer.setPolycell(&sparse_resources);
    const Image only_used = scene.renderer.render(options).image;
    const Image only_used_deferred = renderDeferred(scene.renderer, sparse_mapper, f.mesh, options);
    EXPECT_EQ(differentBytes(every, only_used), 0u) << "yaw " << yaw;
    EXPECT_EQ(differentBytes(every_deferred, only_used_deferred), 0u) << "deferred, yaw " << yaw;
  }
  scene.renderer.setPolycell(&scene.resources);
  std::printf("spot 32: %llu bricks stored with every brick, %llu without (%llu and %llu bytes)\n",
              (unsigned long long)scene.tables.stats.bricks,
              (unsigned long long)sparse.stats.bricks, (unsigned long long)scene.tables.stats.bytes,
              (unsigned long long)sparse.stats.bytes);
}

// A slab thinner than a cube: both sides share cells, so one side maps through the cells
// across (polytileTextureBlend); the include must do what the CPU does there.
TEST(RenderPolytile, ThinPartsMatchTheCpuReferenceFromBothSides) {
  // Cubes of 0.25 (8 along x); the grid starts 2 cubes below the lowest point, z = -0.43 (a
  // small block in a corner), so lattice planes run at z = -0.18 and 0.07 and both faces of
  // the 0.05-thick slab lie in the dual cells around z = 0.07.
  Mesh slab = test::axisAlignedBox({-1.0f, -1.0f, -0.025f}, {1.0f, 1.0f, 0.025f});
  const Mesh block = test::axisAlignedBox({0.9f, 0.9f, -0.43f}, {1.0f, 1.0f, -0.33f});
  const uint32_t first = uint32_t(slab.positions.size());
  slab.positions.insert(slab.positions.end(), block.positions.begin(), block.positions.end());
  for (const glm::uvec3& triangle : block.triangles) slab.triangles.push_back(triangle + first);
  const size_t other_side =
      expectForwardMatchesCpuFrom(slab, 8, {{20.0, "slab, front"}, {200.0, "slab, back"}}, 10.0);
  EXPECT_GT(other_side, 300u) << "no pixel took the cells across: the test sees no thin part";
}

// Golden image: spot at resolution 32 with gimp-brick tiles (T 64, quilted, seed 1), lit,
// 320x240, reviewed by eye. Tolerance: mean |difference| per channel < 1/255 and at most 0.5%
// of the bytes off by 16/255 or more (silhouette and tile-border pixels move first when a
// driver changes). Regenerate after an intended change, review, commit:
//   POLYTILE_UPDATE_GOLDEN=1 build/tests/test_render_polytile --gtest_filter=*Golden*
TEST(RenderPolytile, GoldenSpotPolytileLit) {
  const Fixture& f = spot();
  // Raw positions (the thesis's mapping) and the asset's optimized polycube coordinates.
  for (const bool raw : {true, false}) {
    RenderViewOptions options;
    options.render.width = 320;
    options.render.height = 240;
    options.render.camera.yaw_degrees = 150;
    options.raw_positions = raw;
    const Image image = renderView(test::sharedContext(), f.mesh, f.asset, nullptr, options).image;
    const std::string name =
        raw ? "spot_polytile_raw_lit_320x240.png" : "spot_polytile_lit_320x240.png";
    const std::filesystem::path golden =
        std::filesystem::path(POLYTILE_SOURCE_DIR) / "tests" / "data" / "golden" / name;
    writePng(
        test::scratchDir(std::string("render_polytile_golden_") + (raw ? "raw" : "optimized")) /
            name,
        image);
    const char* update = std::getenv("POLYTILE_UPDATE_GOLDEN");
    if (update && std::string(update) == "1") {
      writePng(golden, image);
      continue;
    }
    ASSERT_TRUE(std::filesystem::exists(golden)) << golden;
    const Image expected = loadImage(golden);
    ASSERT_EQ(expected.width, image.width);
    ASSERT_EQ(expected.height, image.height);
    double sum = 0;
    size_t off = 0;
    for (size_t i = 0; i < expected.rgba.size(); ++i) {
      const int difference = std::abs(int(expected.rgba[i]) - int(image.rgba[i]));
      sum += difference;
      off += difference >= 16;
    }
    EXPECT_LT(sum / double(expected.rgba.size()), 1.0) << name;
    EXPECT_LE(double(off), 0.005 * double(expected.rgba.size())) << name;
  }
}

// The deferred path (G-buffer + compute mapping) gives the forward path's image: same
// positions, same derivatives (both dFdxFine of the interpolated position), same filter level.
TEST(RenderPolytile, DeferredMatchesForward) {
  const Fixture& f = spot();
  PolycellScene scene(f.asset, f.mesh);
  RenderOptions options;
  options.width = 320;
  options.height = 240;
  options.mode = ShadingMode::Polytile;
  expectDeferredMatchesForward(scene, f.mesh, options, "spot");
  options.mipmaps = false;  // level 0 only: the forward shader's kLevel0, the shade's zero footprint
  expectDeferredMatchesForward(scene, f.mesh, options, "spot, level 0");
}

// The polytile position attribute (_POLYTILE_POS) is what the forward and deferred paths map:
// the raw positions given as the attribute draw the very image of no attribute, other
// positions another one, and the deferred path follows the attribute too.
TEST(RenderPolytile, PolytilePositionsAreMapped) {
  const Fixture& f = spot();
  PolycellScene scene(f.asset, f.mesh);
  Renderer& renderer = scene.renderer;
  RenderOptions options;
  options.width = 320;
  options.height = 240;
  options.mode = ShadingMode::Polytile;
  const Image raw = renderer.render(options).image;
  const GBuffer raw_gbuffer = renderer.renderGBuffer(options);
  renderer.setTriangleCases({});  // the shifted positions below are not the split's

  renderer.setPolytilePositions(f.mesh.positions);
  EXPECT_TRUE(renderer.render(options).image.rgba == raw.rgba);
  EXPECT_TRUE(renderer.renderGBuffer(options).position == raw_gbuffer.position);

  std::vector<glm::vec3> shifted = f.mesh.positions;
  for (glm::vec3& p : shifted) p.x += float(0.25 * f.asset.grid.cube_size);
  renderer.setPolytilePositions(shifted);
  const Image moved = renderer.render(options).image;
  size_t covered = 0, changed = 0;
  for (size_t i = 0; i < raw_gbuffer.coverage.size(); ++i) {
    if (!raw_gbuffer.coverage[i]) continue;
    ++covered;
    for (int c = 0; c < 3; ++c)
      if (std::abs(int(moved.rgba[i * 4 + size_t(c)]) - int(raw.rgba[i * 4 + size_t(c)])) > 8) {
        ++changed;
        break;
      }
  }
  EXPECT_GT(double(changed), 0.2 * double(covered))
      << changed << " of " << covered << " pixels changed";
  // The geometry is the mesh's own: the background stays where it was.
  for (size_t i = 0; i < raw_gbuffer.coverage.size(); ++i) {
    if (raw_gbuffer.coverage[i]) continue;
    ASSERT_EQ(moved.rgba[i * 4], raw.rgba[i * 4]) << "pixel " << i;
  }
  const GBuffer moved_gbuffer = renderer.renderGBuffer(options);
  for (size_t i = 0; i < moved_gbuffer.coverage.size(); i += 13) {
    if (!moved_gbuffer.coverage[i]) continue;
    EXPECT_NEAR(moved_gbuffer.position[i].x - raw_gbuffer.position[i].x,
                0.25 * f.asset.grid.cube_size, 1e-4)
        << "pixel " << i;
  }
  // The deferred path maps the attribute too (and lights with it: only the eye-facing test of
  // the normal sees the position, so the images agree as closely as without the attribute).
  expectDeferredMatchesForward(scene, f.mesh, options, "shifted attribute");
  options.lit = true;

  renderer.setPolytilePositions({});
  EXPECT_TRUE(renderer.render(options).image.rgba == raw.rgba);
  shifted.pop_back();
  try {
    renderer.setPolytilePositions(shifted);
    ADD_FAILURE() << "a short attribute was accepted";
  } catch (const Error& error) {
    EXPECT_NE(std::string(error.what())
                  .find(std::to_string(shifted.size()) + " positions for a mesh of " +
                        std::to_string(f.mesh.positions.size()) + " vertices"),
              std::string::npos)
        << error.what();
  }

  // renderView maps the asset's polycube coordinates unless told not to, and says which.
  PolytileAsset with_positions = f.asset;
  // One per vertex of the mesh the asset maps (spot subdivided to relax's edges).
  with_positions.polycube_positions = assetMesh(f.asset, f.mesh, "spot").positions;
  with_positions.optimization = "relax";
  RenderViewOptions view;
  view.render.width = 64;
  view.render.height = 48;
  EXPECT_TRUE(renderView(test::sharedContext(), f.mesh, with_positions, nullptr, view)
                  .optimized_coordinates);
  view.raw_positions = true;
  EXPECT_FALSE(renderView(test::sharedContext(), f.mesh, with_positions, nullptr, view)
                   .optimized_coordinates);
  view.raw_positions = false;
  view.shader = RenderShader::Polycube;
  EXPECT_FALSE(renderView(test::sharedContext(), f.mesh, with_positions, nullptr, view)
                   .optimized_coordinates);
  with_positions.polycube_positions.clear();
  view.shader = RenderShader::Polytile;
  EXPECT_FALSE(renderView(test::sharedContext(), f.mesh, with_positions, nullptr, view)
                   .optimized_coordinates);
}

// Screen-space seams: the mean colour gradient on pixels where a tile edge passes (the pixel
// and its right or lower neighbour map to different faces) over the mean elsewhere, near (the
// texture magnified), at mip level >= 2 and far. The naive ablation shows what a seam does to
// the same measure.
struct ScreenSeams {
  double ratio = 0.0;
  size_t edge_pixels = 0, other_pixels = 0;
};

// `optimized`: render through the asset's polycube coordinates (what renderView does by
// default) instead of the raw positions.
ScreenSeams screenSeams(const PolytileAsset& asset, const Mesh& mesh, double distance_factor,
                        bool optimized) {
  PolycellScene scene(asset, mesh);
  const PolycellTables& tables = scene.tables;
  Renderer& renderer = scene.renderer;
  if (optimized) scene.setPolytilePositions(asset.polycube_positions);
  RenderOptions options;
  options.width = 480;
  options.height = 360;
  options.mode = ShadingMode::Polytile;
  options.lit = false;
  const Bounds bounds = meshBounds(mesh);
  const double radius = 0.5 * glm::length(bounds.extent());
  options.camera.distance =
      distance_factor * radius / std::sin(glm::radians(0.5 * options.camera.fov_degrees));
  double edge_sum = 0.0, other_sum = 0.0;
  ScreenSeams seams;
  // Four views around the model: one view's few hundred far edge pixels sit where that view
  // happens to put them (a single far view measures 0.9 to 1.5 for the same tiles).
  for (int view = 0; view < 4; ++view) {
    options.camera.yaw_degrees = 30.0 + 90.0 * view;
    const Image image = renderer.render(options).image;
    // The G-buffer holds the position the shader maps: the attribute when there is one.
    const GBuffer gbuffer = renderer.renderGBuffer(options);
    const int w = options.width, h = options.height;
    std::vector<int64_t> face(size_t(w) * size_t(h), -1);
    for (size_t i = 0; i < face.size(); ++i) {
      if (!gbuffer.coverage[i]) continue;
      const PolycellPoint point = mapPoint(tables, glm::dvec3(glm::vec3(gbuffer.position[i])),
                                           glm::dvec3(glm::vec3(gbuffer.normal[i])));
      if (point.kind == PolycellKind::Direct) face[i] = point.face;
    }
    auto colour = [&](size_t i) {
      return glm::dvec3(image.rgba[i * 4], image.rgba[i * 4 + 1], image.rgba[i * 4 + 2]);
    };
    for (int y = 0; y + 1 < h; ++y)
      for (int x = 0; x + 1 < w; ++x) {
        const size_t i = size_t(y) * size_t(w) + size_t(x), right = i + 1, down = i + size_t(w);
        if (face[i] < 0 || face[right] < 0 || face[down] < 0) continue;
        const glm::dvec3 d1 = glm::abs(colour(i) - colour(right)),
                         d2 = glm::abs(colour(i) - colour(down));
        const double gradient = (d1.x + d1.y + d1.z + d2.x + d2.y + d2.z) / 6.0;
        if (face[i] != face[right] || face[i] != face[down]) {
          edge_sum += gradient;
          ++seams.edge_pixels;
        } else {
          other_sum += gradient;
          ++seams.other_pixels;
        }
      }
  }
  seams.ratio = (edge_sum / double(seams.edge_pixels)) / (other_sum / double(seams.other_pixels));
  return seams;
}

TEST(RenderPolytile, NoSeamsInScreenSpace) {
  Fixture f;
  f.mesh = test::loadSharedMesh("spot");
  f.texture = loadImage(test::sharedAsset("textures/gimp-walnut.png"));
  BuildOptions options;
  options.polycube.grid.resolution = 16;
  options.polycube.voxelizer = Voxelizer::Cpu;
  options.tiles.tile_size = 32;
  const BuildReport report = runBuildPipeline(f.mesh, f.texture, options, nullptr);
  f.asset = makeAsset(f.mesh, report, options);
  ASSERT_EQ(f.asset.polycube_positions.size(), f.mesh.positions.size());
  TileSetOptions naive_options = tileSetOptionsOf(f.asset);
  naive_options.colouring.naive = true;
  const PolytileAsset naive =
      withTileSet(f.asset, buildTileSet(f.asset.surface, f.texture, naive_options));
  // At distance factor 1 the 16-cube model spans ~512 texels over 360 pixels.
  for (double factor : {0.7, 3.0, 8.0}) {
    const ScreenSeams ours = screenSeams(f.asset, f.mesh, factor, true);
    const ScreenSeams raw = screenSeams(f.asset, f.mesh, factor, false);
    const ScreenSeams ablation = screenSeams(naive, f.mesh, factor, true);
    std::printf("distance x%.1f: ours %.3f (%zu edge pixels), raw positions %.3f, naive %.3f\n",
                factor, ours.ratio, ours.edge_pixels, raw.ratio, ablation.ratio);
    EXPECT_GT(ours.edge_pixels, 1000u);
    // Both the shipped render (optimized coordinates) and the raw positions hold the goal at
    // every distance (walnut: 0.99 / 1.01 near, 1.08 / 1.12 at x3, 0.95 / 0.95 at x8).
    EXPECT_LE(ours.ratio, 1.15) << "distance factor " << factor;
    EXPECT_LE(raw.ratio, 1.15) << "distance factor " << factor << ", raw positions";
    // Near, where texels are magnified and a seam is a seam, the measure sees the naive tiles'
    // seams (1.48). Minified it tells them apart less and less (1.13 at x3, 1.02 at x8: at
    // mip 3 the tiles' own variation hides a seam), so there it bounds ours but cannot prove
    // the seams gone; the seam goal is held against each pair's seamless prediction in
    // test_evaluate (EvaluationMeasures).
    if (factor < 1.0) {
      EXPECT_GE(ablation.ratio, 1.3) << "the measure must see the naive tiles' seams";
    }
  }
}

}  // namespace
}  // namespace polytile
