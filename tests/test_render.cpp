// The headless renderer: Renderer::render against the CPU rasterizer (renderMeshReference) in
// every shading mode, MSAA against no MSAA, a reviewed golden image, determinism, option
// errors, GPU timestamps; the G-buffer against the mesh surface and finite differences; the
// host-built mip chain. All on the shared validated context: any validation error fails.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "io/image_io.h"
#include "render/render.h"
#include "render/render_reference.h"
#include "render/render_setup.h"
#include "support/test_support.h"
#include "vk/buffer.h"
#include "vk/context.h"

namespace polytile {
namespace {

constexpr int kWidth = 320, kHeight = 240;

const Mesh& bunny() {
  static const Mesh mesh = test::loadSharedMesh("bunny");
  return mesh;
}

const Image& stoneTexture() {
  static const Image image = loadImage(test::sharedAsset("textures/gimp-stone33.png"));
  return image;
}

// One Renderer for the bunny, so the pipelines are built once per mode for the whole suite;
// destroyed with the suite, before the shared context.
class Render : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    renderer_ = std::make_unique<Renderer>(test::sharedContext(), bunny(), stoneTexture());
  }
  static void TearDownTestSuite() { renderer_.reset(); }
  static Renderer& bunnyRenderer() { return *renderer_; }

 private:
  static inline std::unique_ptr<Renderer> renderer_;
};

RenderOptions smallOptions(ShadingMode mode, bool lit) {
  RenderOptions options;
  options.width = kWidth;
  options.height = kHeight;
  options.mode = mode;
  options.lit = lit;
  options.background = {0.2f, 0.3f, 0.4f, 0.0f};  // alpha 0: the mesh is where alpha is 255
  return options;
}

std::vector<uint8_t> alphaCoverage(const Image& image) {
  std::vector<uint8_t> coverage(size_t(image.width) * size_t(image.height));
  for (size_t i = 0; i < coverage.size(); ++i) coverage[i] = image.rgba[i * 4 + 3] == 255;
  return coverage;
}

// Pixels whose 3x3 neighbourhood holds both values of `mask` (inside the image).
std::vector<uint8_t> maskBoundary(const std::vector<uint8_t>& mask, int width, int height) {
  std::vector<uint8_t> boundary(mask.size(), 0);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const uint8_t centre = mask[size_t(y) * size_t(width) + size_t(x)];
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx >= 0 && ny >= 0 && nx < width && ny < height &&
              mask[size_t(ny) * size_t(width) + size_t(nx)] != centre)
            boundary[size_t(y) * size_t(width) + size_t(x)] = 1;
        }
    }
  return boundary;
}

// Grows `mask` by one pixel in each direction (3x3).
std::vector<uint8_t> dilate(const std::vector<uint8_t>& mask, int width, int height) {
  std::vector<uint8_t> grown(mask.size(), 0);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx >= 0 && ny >= 0 && nx < width && ny < height &&
              mask[size_t(ny) * size_t(width) + size_t(nx)])
            grown[size_t(y) * size_t(width) + size_t(x)] = 1;
        }
  return grown;
}

int maxChannelDifference(const Image& a, const Image& b, size_t pixel) {
  int difference = 0;
  for (size_t c = 0; c < 3; ++c)
    difference =
        std::max(difference, std::abs(int(a.rgba[pixel * 4 + c]) - int(b.rgba[pixel * 4 + c])));
  return difference;
}

// GPU against the CPU reference at mip level 0. Tolerances: colours are compared only where
// both cover the pixel. Mean |difference| per channel < 2/255 and >= 99% of the pixels within
// 8/255: lavapipe snaps vertices to 1/256 pixel and filters in reduced precision, and
// where the texture is minified (mip 0 on purpose, so no mip selection enters) a tiny shift
// of the sample point moves the colour by a few steps. Coverage differs only on silhouettes
// (the reference has no tie-breaking rule): at most 1% of the pixels, all of them next to a
// reference coverage boundary.
// Both images are written to <tmp>/polytile-tests/render_reference_<name>/ for inspection.
void expectMatchesReference(Renderer& renderer, ShadingMode mode, bool lit, const char* name) {
  SCOPED_TRACE(name);
  RenderOptions options = smallOptions(mode, lit);
  options.mipmaps = false;
  const RenderResult gpu = renderer.render(options);
  const ReferenceRender cpu = renderMeshReference(bunny(), stoneTexture(), options);
  const std::filesystem::path dir = test::scratchDir(std::string("render_reference_") + name);
  writePng(dir / "gpu.png", gpu.image);
  writePng(dir / "cpu.png", cpu.image);
  ASSERT_EQ(gpu.image.width, kWidth);
  ASSERT_EQ(gpu.image.height, kHeight);
  ASSERT_EQ(gpu.image.rgba.size(), cpu.image.rgba.size());

  const std::vector<uint8_t> gpu_coverage = alphaCoverage(gpu.image);
  const std::vector<uint8_t> silhouette = maskBoundary(cpu.coverage, kWidth, kHeight);
  size_t covered = 0, mismatched = 0, off_silhouette = 0, both = 0, within = 0;
  double sum[3] = {0, 0, 0};
  for (size_t i = 0; i < gpu_coverage.size(); ++i) {
    covered += cpu.coverage[i];
    if (gpu_coverage[i] != cpu.coverage[i]) {
      ++mismatched;
      off_silhouette += !silhouette[i];
      continue;
    }
    if (!cpu.coverage[i]) {
      // The background: the clear colour encodes back to the same bytes.
      EXPECT_LE(maxChannelDifference(gpu.image, cpu.image, i), 1) << "background pixel " << i;
      continue;
    }
    ++both;
    for (size_t c = 0; c < 3; ++c)
      sum[c] += std::abs(int(gpu.image.rgba[i * 4 + c]) - int(cpu.image.rgba[i * 4 + c]));
    within += maxChannelDifference(gpu.image, cpu.image, i) <= 8;
  }
  ASSERT_GT(covered, size_t(kWidth * kHeight / 10)) << "the bunny should fill the frame";
  EXPECT_LE(mismatched, size_t(kWidth * kHeight / 100));
  EXPECT_EQ(off_silhouette, 0u) << "coverage differs away from the silhouette";
  for (int c = 0; c < 3; ++c) EXPECT_LT(sum[c] / double(both), 2.0) << "channel " << c;
  EXPECT_GE(double(within), 0.99 * double(both));
}

TEST_F(Render, TriplanarMatchesCpuReference) {
  expectMatchesReference(bunnyRenderer(), ShadingMode::Triplanar, false, "triplanar");
}

TEST_F(Render, PlainMatchesCpuReference) {
  expectMatchesReference(bunnyRenderer(), ShadingMode::Plain, false, "plain");
}

TEST_F(Render, LitTriplanarMatchesCpuReference) {
  expectMatchesReference(bunnyRenderer(), ShadingMode::Triplanar, true, "triplanar_lit");
}

TEST_F(Render, NormalsMatchCpuReferenceAndDecodeToUnitVectors) {
  expectMatchesReference(bunnyRenderer(), ShadingMode::Normals, false, "normals");
  const RenderResult gpu = bunnyRenderer().render(smallOptions(ShadingMode::Normals, false));
  size_t checked = 0;
  for (size_t i = 0; i < gpu.image.rgba.size() / 4; ++i) {
    if (gpu.image.rgba[i * 4 + 3] != 255) continue;
    glm::dvec3 n;
    for (int c = 0; c < 3; ++c) n[c] = gpu.image.rgba[i * 4 + size_t(c)] / 255.0 * 2 - 1;
    EXPECT_NEAR(glm::length(n), 1.0, 0.02) << "pixel " << i;
    ++checked;
  }
  EXPECT_GT(checked, 1000u);
}

// With 4 samples the fragment shader still runs once per pixel, at its centre: pixels inside
// one surface keep their colour (within a few steps); silhouettes and depth discontinuities,
// where several surfaces share a pixel, blend.
TEST_F(Render, Msaa4DiffersFromMsaa1OnlyAlongEdges) {
  gpu::Context& context = test::sharedContext();
  const VkSampleCountFlags counts =
      context.limits().framebufferColorSampleCounts & context.limits().framebufferDepthSampleCounts;
  ASSERT_TRUE(counts & VK_SAMPLE_COUNT_4_BIT) << "every Vulkan device supports 4 samples";
  RenderOptions options = smallOptions(ShadingMode::Triplanar, true);
  const RenderResult single = bunnyRenderer().render(options);
  options.msaa = 4;
  const RenderResult multi = bunnyRenderer().render(options);

  // Edges: the silhouette, and depth steps of over 2% between neighbouring pixels (the ears
  // in front of the body), from the reference's depth buffer; grown by one pixel.
  const ReferenceRender cpu = renderMeshReference(bunny(), stoneTexture(), options);
  std::vector<uint8_t> edges = maskBoundary(cpu.coverage, kWidth, kHeight);
  for (int y = 0; y + 1 < kHeight; ++y)
    for (int x = 0; x + 1 < kWidth; ++x) {
      const size_t i = size_t(y) * kWidth + size_t(x);
      for (size_t j : {i + 1, i + size_t(kWidth)}) {
        const float a = cpu.depth[i], b = cpu.depth[j];
        if (std::isfinite(a) && std::isfinite(b) && std::abs(a - b) > 0.02f * std::min(a, b))
          edges[i] = edges[j] = 1;
      }
    }
  edges = dilate(edges, kWidth, kHeight);

  // Off the edges, pixels partly covered by two triangles of one smooth surface blend two
  // fragments evaluated at the same centre: a few steps at creases, nothing more.
  size_t changed_on_edges = 0, off_edges = 0, off_edges_within = 0;
  int worst_off_edges = 0;
  for (size_t i = 0; i < edges.size(); ++i) {
    const int difference = maxChannelDifference(single.image, multi.image, i);
    if (edges[i]) {
      changed_on_edges += difference > 8;
      continue;
    }
    ++off_edges;
    off_edges_within += difference <= 4;
    worst_off_edges = std::max(worst_off_edges, difference);
  }
  EXPECT_GT(changed_on_edges, size_t(kWidth + kHeight) / 4) << "4x MSAA should smooth edges";
  EXPECT_LE(worst_off_edges, 16);
  EXPECT_GE(double(off_edges_within), 0.99 * double(off_edges));
}

TEST_F(Render, SameInputsGiveByteIdenticalImages) {
  const RenderOptions options = smallOptions(ShadingMode::Triplanar, true);
  const RenderResult first = bunnyRenderer().render(options);
  const RenderResult second = bunnyRenderer().render(options);
  EXPECT_TRUE(first.image.rgba == second.image.rgba);
  // A fresh Renderer (new buffers, texture and pipelines) draws the same bytes.
  const RenderResult fresh = renderMesh(test::sharedContext(), bunny(), stoneTexture(), options);
  EXPECT_TRUE(first.image.rgba == fresh.image.rgba);
}

// Golden image: spot, lit triplanar with gimp-brick at 320x240, reviewed by eye. Compared with
// tolerance (mean |difference| per channel < 1/255, max < 16/255) so a driver update that
// moves a few pixels along edges passes; it is lavapipe's image, other devices may differ.
// To regenerate after an intended change, review the new image and commit it:
//   POLYTILE_UPDATE_GOLDEN=1 build/tests/test_render --gtest_filter=Render.GoldenSpot*
// writes tests/data/golden/spot_triplanar_lit_320x240.png (lavapipe, validation on).
TEST_F(Render, GoldenSpotTriplanarLit) {
  const Mesh spot = test::loadSharedMesh("spot");
  const Image brick = loadImage(test::sharedAsset("textures/gimp-brick.png"));
  RenderOptions options;
  options.width = kWidth;
  options.height = kHeight;
  options.mode = ShadingMode::Triplanar;
  options.lit = true;
  options.camera.yaw_degrees = 150;  // spot looks down -z: a front three-quarter view
  const RenderResult result = renderMesh(test::sharedContext(), spot, brick, options);
  const std::filesystem::path golden = std::filesystem::path(POLYTILE_SOURCE_DIR) / "tests" /
                                       "data" / "golden" / "spot_triplanar_lit_320x240.png";
  const char* update = std::getenv("POLYTILE_UPDATE_GOLDEN");
  if (update && std::string(update) == "1") {
    std::filesystem::create_directories(golden.parent_path());
    writePng(golden, result.image);
    GTEST_SKIP() << "wrote " << golden << "; review it before committing";
  }
  ASSERT_TRUE(std::filesystem::exists(golden)) << golden;
  const Image expected = loadImage(golden);
  ASSERT_EQ(expected.width, result.image.width);
  ASSERT_EQ(expected.height, result.image.height);
  double sum = 0;
  int worst = 0;
  for (size_t i = 0; i < expected.rgba.size(); ++i) {
    const int difference = std::abs(int(expected.rgba[i]) - int(result.image.rgba[i]));
    sum += difference;
    worst = std::max(worst, difference);
  }
  EXPECT_LT(sum / double(expected.rgba.size()), 1.0);
  EXPECT_LT(worst, 16);
  writePng(test::scratchDir("render_golden") / "spot_triplanar_lit_320x240.png", result.image);
}

template <typename Function>
std::string errorMessage(Function&& function) {
  try {
    function();
  } catch (const Error& error) {
    return error.what();
  }
  return "(no polytile::Error)";
}

TEST_F(Render, BadOptionsThrowClearErrors) {
  Renderer& renderer = bunnyRenderer();
  const auto message = [&](RenderOptions options) {
    return errorMessage([&] { renderer.render(options); });
  };
  RenderOptions options = smallOptions(ShadingMode::Triplanar, false);

  options.width = options.height = 0;
  EXPECT_NE(message(options).find("0 x 0 pixels"), std::string::npos) << message(options);
  options.width = 100000;
  options.height = 10;
  EXPECT_NE(message(options).find("100000 x 10"), std::string::npos) << message(options);
  // Within the device-independent range but beyond the device.
  const uint32_t limit = test::sharedContext().limits().maxFramebufferWidth;
  options.width = int(std::min<uint32_t>(limit + 1, kMaxRenderDimension));
  if (uint32_t(options.width) > limit) {
    EXPECT_NE(message(options).find("exceeds what"), std::string::npos) << message(options);
  }

  // The largest size with 4 samples: more bytes per target than lavapipe allocates.
  const VkPhysicalDeviceLimits& limits = test::sharedContext().limits();
  const uint32_t largest = std::min(
      {limits.maxImageDimension2D, limits.maxFramebufferWidth, limits.maxFramebufferHeight});
  if (uint64_t(largest) * largest * 4 * 4 > test::sharedContext().maxAllocationSize()) {
    options.width = options.height = int(largest);
    options.msaa = 4;
    EXPECT_NE(message(options).find("MiB per image"), std::string::npos) << message(options);
  }

  options = smallOptions(ShadingMode::Triplanar, false);
  for (int msaa : {0, 3, 64, -1}) {
    options.msaa = msaa;
    EXPECT_NE(message(options).find("msaa " + std::to_string(msaa) + " is not a sample count"),
              std::string::npos)
        << message(options);
  }
  const VkSampleCountFlags counts = test::sharedContext().limits().framebufferColorSampleCounts &
                                    test::sharedContext().limits().framebufferDepthSampleCounts;
  for (int msaa : {2, 8})
    if (!(counts & VkSampleCountFlags(msaa))) {
      options.msaa = msaa;
      EXPECT_NE(message(options).find("is not supported by"), std::string::npos)
          << message(options);
    }

  const auto expectRejected = [&](auto change, const char* needle) {
    RenderOptions changed = smallOptions(ShadingMode::Triplanar, false);
    change(changed);
    const std::string text = message(changed);
    EXPECT_NE(text.find(needle), std::string::npos) << text;
  };
  expectRejected([](RenderOptions& o) { o.frames = 0; }, "frames is 0");
  expectRejected([](RenderOptions& o) { o.camera.fov_degrees = 0; }, "field of view");
  expectRejected([](RenderOptions& o) { o.camera.pitch_degrees = 90; }, "pitch");
  expectRejected([](RenderOptions& o) { o.camera.yaw_degrees = std::nan(""); }, "yaw");
  expectRejected([](RenderOptions& o) { o.camera.distance = -1; }, "distance");
  expectRejected([](RenderOptions& o) { o.texture_scale = -0.5; }, "texture scale");
  expectRejected([](RenderOptions& o) { o.texture_scale = INFINITY; }, "texture scale");
  expectRejected([](RenderOptions& o) { o.background.g = 2; }, "background green is 2");
  expectRejected([](RenderOptions& o) { o.mode = ShadingMode(7); }, "shading mode");

  // The same checks guard the G-buffer pass, which also wants one sample.
  options = smallOptions(ShadingMode::Triplanar, false);
  options.msaa = 4;
  EXPECT_NE(errorMessage([&] { renderer.renderGBuffer(options); }).find("one sample"),
            std::string::npos);
  options.msaa = 1;
  options.width = 0;
  EXPECT_NE(errorMessage([&] { renderer.renderGBuffer(options); }).find("0 x 240"),
            std::string::npos);
}

TEST_F(Render, BadInputsThrowClearErrors) {
  gpu::Context& context = test::sharedContext();
  const Image broken{4, 4, std::vector<uint8_t>(10)};
  EXPECT_NE(errorMessage([&] { Renderer(context, bunny(), broken); }).find("holds 10 bytes"),
            std::string::npos);
  EXPECT_NE(errorMessage([&] { Renderer(context, Mesh{}, stoneTexture()); }).find("no triangles"),
            std::string::npos);
  // Without a texture only the normals can be drawn.
  Renderer untextured(context, bunny(), Image{});
  EXPECT_NE(errorMessage([&] {
              untextured.render(smallOptions(ShadingMode::Triplanar, false));
            }).find("without one"),
            std::string::npos);
  EXPECT_EQ(untextured.render(smallOptions(ShadingMode::Normals, false)).image.width, kWidth);
}

// GPU time is measured, not asserted on (benchmarks/bench_render.cpp measures it).
TEST_F(Render, FramesAreTimedWithTimestamps) {
  RenderOptions options = smallOptions(ShadingMode::Plain, false);
  options.frames = 3;
  const RenderResult result = bunnyRenderer().render(options);
  ASSERT_EQ(result.gpu_frame_ms.size(), 3u) << "lavapipe supports timestamps";
  for (double ms : result.gpu_frame_ms) {
    EXPECT_TRUE(std::isfinite(ms));
    EXPECT_GE(ms, 0.0);
  }
  options.frames = 1;
  EXPECT_TRUE(result.image.rgba == bunnyRenderer().render(options).image.rgba);
}

// Closest distance from `p` to triangle abc (Ericson, Real-Time Collision Detection 5.1.5).
double pointTriangleDistance(glm::dvec3 p, glm::dvec3 a, glm::dvec3 b, glm::dvec3 c) {
  const glm::dvec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return glm::length(p - a);
  const glm::dvec3 bp = p - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return glm::length(p - b);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return glm::length(p - (a + d1 / (d1 - d3) * ab));
  const glm::dvec3 cp = p - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return glm::length(p - c);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return glm::length(p - (a + d2 / (d2 - d6) * ac));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0)
    return glm::length(p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b)));
  const double denominator = 1 / (va + vb + vc);
  return glm::length(p - (a + ab * (vb * denominator) + ac * (vc * denominator)));
}

TEST_F(Render, GBufferPositionsLieOnTheSurface) {
  const RenderOptions options = smallOptions(ShadingMode::Triplanar, false);
  const GBuffer gbuffer = renderGBuffer(test::sharedContext(), bunny(), options);
  ASSERT_EQ(gbuffer.width, kWidth);
  ASSERT_EQ(gbuffer.height, kHeight);
  ASSERT_EQ(gbuffer.position.size(), size_t(kWidth * kHeight));
  // Coverage agrees with the colour pass's (the same rasterization).
  const RenderResult colour = bunnyRenderer().render(options);
  EXPECT_TRUE(gbuffer.coverage == alphaCoverage(colour.image));

  const Bounds bounds = meshBounds(bunny());
  const double tolerance = 1e-3 * glm::length(bounds.extent());
  const Mesh& mesh = bunny();
  size_t checked = 0;
  for (size_t i = 0; i < gbuffer.position.size(); i += 37) {  // a subsample
    if (!gbuffer.coverage[i]) {
      EXPECT_EQ(gbuffer.position[i], glm::vec4(0)) << "uncovered pixel " << i;
      continue;
    }
    const glm::dvec3 p = glm::dvec3(gbuffer.position[i]);
    double nearest = std::numeric_limits<double>::infinity();
    for (const glm::uvec3& tri : mesh.triangles)
      nearest =
          std::min(nearest, pointTriangleDistance(p, mesh.positions[tri.x], mesh.positions[tri.y],
                                                  mesh.positions[tri.z]));
    EXPECT_LT(nearest, tolerance) << "pixel " << i;
    EXPECT_NEAR(glm::length(glm::dvec3(gbuffer.normal[i])), 1.0, 2e-3) << "pixel " << i;
    EXPECT_EQ(gbuffer.position[i].w, 1.0f);
    ++checked;
  }
  EXPECT_GT(checked, 300u);
}

// ddx / ddy against central differences of the neighbours' positions, where the surface is
// smooth: all 3x3 neighbours covered and the second difference under 20% of the first (no
// depth step, no sharp crease). The derivative is the gradient of one triangle, the central
// difference spans the neighbouring ones: on the scanned bunny (facets of 2-3 pixels here)
// they differ by 1.3% at the median and 11% at the 99th percentile. Tolerance: 99% of the
// smooth pixels within 20% of the difference's length, median under 2%.
TEST_F(Render, GBufferDerivativesMatchFiniteDifferences) {
  const GBuffer gbuffer =
      bunnyRenderer().renderGBuffer(smallOptions(ShadingMode::Triplanar, false));
  const auto at = [&](int x, int y) {
    return glm::dvec3(gbuffer.position[size_t(y) * kWidth + size_t(x)]);
  };
  const auto covered = [&](int x, int y) {
    return gbuffer.coverage[size_t(y) * kWidth + size_t(x)] != 0;
  };
  size_t smooth = 0, passed = 0;
  std::vector<double> errors;
  for (int y = 1; y + 1 < kHeight; ++y)
    for (int x = 1; x + 1 < kWidth; ++x) {
      bool all = true;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) all = all && covered(x + dx, y + dy);
      if (!all) continue;
      const size_t i = size_t(y) * kWidth + size_t(x);
      bool ok = true, is_smooth = true;
      for (const auto& [derivative, step] :
           {std::pair{glm::dvec3(gbuffer.ddx[i]), glm::ivec2(1, 0)},
            std::pair{glm::dvec3(gbuffer.ddy[i]), glm::ivec2(0, 1)}}) {
        const glm::dvec3 forward = at(x + step.x, y + step.y) - at(x, y);
        const glm::dvec3 backward = at(x, y) - at(x - step.x, y - step.y);
        const glm::dvec3 central = 0.5 * (forward + backward);
        if (glm::length(forward - backward) > 0.2 * glm::length(central)) is_smooth = false;
        const double error = glm::length(derivative - central) / glm::length(central);
        ok = ok && error < 0.2;
        errors.push_back(error);
      }
      if (!is_smooth) {
        errors.resize(errors.size() - 2);
        continue;
      }
      ++smooth;
      passed += ok;
    }
  ASSERT_GT(smooth, size_t(kWidth * kHeight / 20));
  EXPECT_GE(double(passed), 0.99 * double(smooth)) << passed << " of " << smooth;
  std::nth_element(errors.begin(), errors.begin() + long(errors.size() / 2), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.02);
}

// The deferred shade keeps its buffers from call to call (ShadeBuffers), growing them for a
// larger view: shading a view, a smaller one and the first again gives each the colours it
// gets first, bit for bit, and a new renderer's.
TEST_F(Render, DeferredShadeReusesItsBuffersAcrossViews) {
  Renderer& renderer = bunnyRenderer();
  RenderOptions large = smallOptions(ShadingMode::Triplanar, true);
  RenderOptions small = large;
  small.width = kWidth / 2;
  small.height = kHeight / 2;
  const GBuffer large_gbuffer = renderer.renderGBuffer(large);
  const GBuffer small_gbuffer = renderer.renderGBuffer(small);
  const std::vector<glm::vec4> small_first = renderer.shadeGBuffer(small_gbuffer, small);
  const std::vector<glm::vec4> large_first = renderer.shadeGBuffer(large_gbuffer, large);
  EXPECT_EQ(renderer.shadeGBuffer(small_gbuffer, small), small_first);
  EXPECT_EQ(renderer.shadeGBuffer(large_gbuffer, large), large_first);
  Renderer fresh(test::sharedContext(), bunny(), stoneTexture());
  EXPECT_EQ(fresh.shadeGBuffer(large_gbuffer, large), large_first);
  size_t covered = 0;
  for (const glm::vec4& colour : small_first) covered += colour.a == 1.0f;
  EXPECT_GT(covered, size_t(small.width * small.height / 10));
}

// recordRender's image stays valid until a call with another size or sample count: a G-buffer
// pass in between keeps it (the renderer holds a set of targets per pass), so the frame recorded
// before it can still be copied out after it, and reads as render() draws it.
TEST_F(Render, RecordedImageOutlivesAGBufferPass) {
  Renderer& renderer = bunnyRenderer();
  const RenderOptions options = smallOptions(ShadingMode::Triplanar, true);
  gpu::Context& context = test::sharedContext();
  VkImage image = VK_NULL_HANDLE;
  context.submitAndWait([&](VkCommandBuffer command_buffer) {
    image = renderer.recordRender(command_buffer, options);
  });
  ASSERT_NE(image, VK_NULL_HANDLE);
  const GBuffer gbuffer = renderer.renderGBuffer(options);
  EXPECT_GT(std::count(gbuffer.coverage.begin(), gbuffer.coverage.end(), uint8_t(1)), 0);
  const VkDeviceSize bytes = VkDeviceSize(kWidth) * kHeight * 4;
  gpu::Buffer readback(context, bytes, gpu::MemoryDomain::Readback,
                       VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  context.submitAndWait([&](VkCommandBuffer command_buffer) {
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {uint32_t(kWidth), uint32_t(kHeight), 1};
    vkCmdCopyImageToBuffer(command_buffer, image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                           readback.get(), 1, &region);
  });
  std::vector<uint8_t> recorded(bytes);
  std::memcpy(recorded.data(), readback.mapped(), bytes);
  EXPECT_EQ(recorded, renderer.render(options).image.rgba);
}

// The baselines' deferred path (the like-for-like comparison of the polytile deferred path's
// cost): the G-buffer shaded in compute gives the forward image, lit and unlit, trilinear
// and level 0 (measured: mean 0.04-0.07 of 255, no byte off by more than 4). The forward
// shaders differentiate uv implicitly, the shade takes the G-buffer's fine derivatives through
// textureGrad, so the filter may differ slightly.
TEST_F(Render, DeferredBaselinesMatchForward) {
  Renderer& renderer = bunnyRenderer();
  for (ShadingMode mode : {ShadingMode::Plain, ShadingMode::Triplanar})
    for (bool lit : {false, true})
      for (bool mipmaps : {true, false}) {
        RenderOptions options = smallOptions(mode, lit);
        options.mipmaps = mipmaps;
        const Image forward = renderer.render(options).image;
        const GBuffer gbuffer = renderer.renderGBuffer(options);
        const std::vector<glm::vec4> colours = renderer.shadeGBuffer(gbuffer, options);
        ASSERT_EQ(colours.size(), size_t(kWidth * kHeight));
        size_t covered = 0, over = 0;
        double total = 0.0;
        for (size_t i = 0; i < colours.size(); ++i) {
          if (!gbuffer.coverage[i]) {
            EXPECT_EQ(colours[i], glm::vec4(0.0f)) << "uncovered pixel " << i;
            continue;
          }
          ++covered;
          EXPECT_EQ(colours[i].a, 1.0f);
          for (int c = 0; c < 3; ++c) {
            const int difference =
                std::abs(int(encodeSrgb8(colours[i][c])) - int(forward.rgba[i * 4 + size_t(c)]));
            total += difference;
            over += difference > 4;
          }
        }
        ASSERT_GT(covered, size_t(kWidth * kHeight / 10));
        const double mean = total / double(3 * covered);
        std::printf(
            "%s lit %d mipmaps %d: deferred vs forward mean %.4f, %zu of %zu bytes over 4\n",
            mode == ShadingMode::Plain ? "plain" : "triplanar", int(lit), int(mipmaps), mean, over,
            3 * covered);
        EXPECT_LT(mean, 0.15);
        EXPECT_LT(double(over), 1e-3 * double(3 * covered));
      }
}

TEST_F(Render, DeferredBaselinesRejectWhatTheyCannotShade) {
  Renderer& renderer = bunnyRenderer();
  RenderOptions options = smallOptions(ShadingMode::Plain, false);
  const GBuffer gbuffer = renderer.renderGBuffer(options);
  options.mode = ShadingMode::Polytile;
  EXPECT_NE(
      errorMessage([&] { renderer.shadeGBuffer(gbuffer, options); }).find("Plain or Triplanar"),
      std::string::npos);
  options.mode = ShadingMode::Plain;
  GBuffer ragged = gbuffer;
  ragged.ddx.pop_back();
  EXPECT_NE(errorMessage([&] { renderer.shadeGBuffer(ragged, options); }).find("differ in size"),
            std::string::npos);
  RenderOptions wider = options;
  wider.width = kWidth + 2;
  EXPECT_NE(errorMessage([&] { renderer.shadeGBuffer(gbuffer, wider); }).find("rendered with"),
            std::string::npos);
  Renderer untextured(test::sharedContext(), bunny(), Image{});
  EXPECT_NE(errorMessage([&] { untextured.shadeGBuffer(gbuffer, options); }).find("without one"),
            std::string::npos);
  Renderer attributed(test::sharedContext(), bunny(), stoneTexture());
  attributed.setPolytilePositions(bunny().positions);
  EXPECT_NE(errorMessage([&] {
              attributed.shadeGBuffer(gbuffer, options);
            }).find("object-space positions"),
            std::string::npos);
}

TEST_F(Render, MipChainAveragesInLinearLight) {
  // 2 x 2 black and white checks: one level down is their linear mean, sRGB 188, not 128.
  const Image checks{2, 2, {0, 0, 0, 255, 255, 255, 255, 255, 255, 255, 255, 255, 0, 0, 0, 255}};
  const std::vector<Image> levels = mipChain(checks);
  ASSERT_EQ(levels.size(), 2u);
  EXPECT_EQ(levels[1].width, 1);
  EXPECT_EQ(levels[1].height, 1);
  EXPECT_EQ(levels[1].rgba, (std::vector<uint8_t>{188, 188, 188, 255}));

  // Odd, non-square sizes halve rounding down to 1 x 1; a constant image stays constant.
  const Image flat{127, 80, std::vector<uint8_t>(127 * 80 * 4, 77)};
  const std::vector<Image> flat_levels = mipChain(flat);
  ASSERT_EQ(flat_levels.size(), 7u);  // 127x80, 63x40, 31x20, 15x10, 7x5, 3x2, 1x1
  EXPECT_EQ(flat_levels[1].width, 63);
  EXPECT_EQ(flat_levels[1].height, 40);
  EXPECT_EQ(flat_levels.back().width, 1);
  EXPECT_EQ(flat_levels.back().height, 1);
  for (const Image& level : flat_levels)
    for (uint8_t value : level.rgba) ASSERT_EQ(value, 77);
}

}  // namespace
}  // namespace polytile
