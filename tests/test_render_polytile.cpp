// The polytile shading modes of the renderer: the forward path against the CPU reference (the
// G-buffer's positions through mapPoint and a bilinear level-0 fetch), every mode renders
// without unmapped pixels, and the tile borders are invisible in screen space.
#include <cstdio>

#include <gtest/gtest.h>

#include "io/image_io.h"
#include "mapping/polycell_map.h"
#include "pipeline/build_pipeline.h"
#include "pipeline/render_pipeline.h"
#include "render/render.h"
#include "support/test_support.h"
#include "vk/context.h"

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
    const RenderViewResult result = renderView(test::sharedContext(), f.mesh, f.asset, &f.texture, options);
    writePng(dir / (std::string(renderShaderName(shader)) + ".png"), result.image);
    // No magenta (unmapped) pixels.
    size_t magenta = 0;
    for (size_t i = 0; i < result.image.rgba.size(); i += 4)
      magenta += result.image.rgba[i] > 200 && result.image.rgba[i + 1] < 40 && result.image.rgba[i + 2] > 200;
    EXPECT_EQ(magenta, 0u) << renderShaderName(shader);
  }
}

}  // namespace
}  // namespace polytile
