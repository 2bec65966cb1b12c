#include "viewer/viewer_scene.h"

#include "core/error.h"
#include "mapping/polycell_gpu.h"
#include "mapping/polycell_map.h"
#include "render/render.h"
#include "vk/check.h"
#include "vk/context.h"

namespace polytile {

ViewerScene::ViewerScene(gpu::Context& context, const Mesh& mesh, const Image& texture,
                         PolytileAsset asset, const Mesh* mapped_mesh)
    : context_(context), input_mesh_(mesh), bounds_(meshBounds(mesh)) {
  setAsset(std::move(asset), texture, nullptr, mapped_mesh);
}

ViewerScene::~ViewerScene() = default;

void ViewerScene::setAsset(PolytileAsset asset, const Image& texture, const PolycellTables* tables,
                           const Mesh* mapped_mesh) {
  if (mapped_mesh) checkAssetMesh(asset, input_mesh_, "view");
  Mesh mapped = mapped_mesh ? *mapped_mesh : assetMesh(asset, input_mesh_, "view");
  const bool new_mesh = mapped.positions != mesh_.positions || mapped.triangles != mesh_.triangles;
  const PolycellTables built = tables ? PolycellTables{} : buildPolycellTables(asset, &mapped);
  VK_CHECK(vkDeviceWaitIdle(context_.device()));
  last_renderer_ = nullptr;
  naive_resources_.reset();
  polycube_renderer_.reset();
  const bool new_texture = texture.rgba != texture_.rgba || texture.width != texture_.width;
  asset_ = std::move(asset);
  texture_ = texture;
  cubes_ = 0;
  for (uint8_t solid : asset_.occupancy.solid) cubes_ += solid != 0;
  // Resources before the renderer that binds them; the old ones go after it.
  auto resources = std::make_unique<PolycellResources>(context_, tables ? *tables : built, asset_);
  if (new_mesh) mesh_ = std::move(mapped);
  if (!mesh_renderer_ || new_texture || new_mesh)
    mesh_renderer_ = std::make_unique<Renderer>(context_, mesh_, texture_);
  mesh_renderer_->setPolycell(resources.get());
  mesh_renderer_->setPolytilePositions(asset_.polycube_positions);
  // Each triangle's case with its own pipeline: the same image, and the viewer draws frame
  // after frame, so the specialized pipelines' compiles pay (polytile render, which draws a few
  // views, does not split). The naive tiles share the polycube, so its cases hold for them too.
  mesh_renderer_->setTriangleCases(
      triangleCases(tables ? *tables : built, mesh_, asset_.polycube_positions));
  resources_ = std::move(resources);
  polycube_mesh_ = polycubeMesh(asset_);
}

void ViewerScene::setNaiveAsset(PolytileAsset asset, const PolycellTables* tables) {
  checkAssetMesh(asset, input_mesh_, "view");
  const PolycellTables built = tables ? PolycellTables{} : buildPolycellTables(asset, &mesh_);
  VK_CHECK(vkDeviceWaitIdle(context_.device()));
  mesh_renderer_->setPolycell(resources_.get());
  naive_resources_ = std::make_unique<PolycellResources>(context_, tables ? *tables : built, asset);
}

bool ViewerScene::canDraw(RenderShader shader) const {
  if (renderShaderNeedsTexture(shader) && texture_.rgba.empty()) return false;
  if (shader == RenderShader::Naive) return naive_resources_ != nullptr;
  return true;
}

Renderer& ViewerScene::rendererFor(RenderShader shader) {
  if (!canDraw(shader))
    throw Error(std::string("view: the ") + std::string(renderShaderName(shader)) +
                (shader == RenderShader::Naive && !texture_.rgba.empty()
                     ? " shader's tiles are not built yet"
                     : " shader needs the texture (--texture)"));
  if (shader == RenderShader::Polycube) {
    if (!polycube_renderer_) {
      polycube_renderer_ = std::make_unique<Renderer>(context_, polycube_mesh_, Image{});
      polycube_renderer_->setPolycell(resources_.get());
    }
    return *polycube_renderer_;
  }
  // The previous frame has completed (one frame in flight), so the set can change.
  mesh_renderer_->setPolycell(shader == RenderShader::Naive ? naive_resources_.get()
                                                            : resources_.get());
  return *mesh_renderer_;
}

RenderOptions ViewerScene::modeOptions(RenderShader shader, const RenderOptions& options) const {
  RenderOptions render = options;
  render.mode = shadingModeOf(shader);
  // As renderView: every shader frames the mesh's box, so the polycube shares the view.
  if (!render.frame_bounds) render.frame_bounds = bounds_;
  return render;
}

VkImage ViewerScene::record(VkCommandBuffer command_buffer, RenderShader shader,
                            const RenderOptions& options) {
  Renderer& renderer = rendererFor(shader);
  last_renderer_ = &renderer;
  return renderer.recordRender(command_buffer, modeOptions(shader, options));
}

std::optional<double> ViewerScene::lastGpuFrameMs() {
  return last_renderer_ ? last_renderer_->lastGpuFrameMs() : std::nullopt;
}

RenderResult ViewerScene::renderHeadless(RenderShader shader, const RenderOptions& options) {
  Renderer& renderer = rendererFor(shader);
  last_renderer_ = &renderer;
  return renderer.render(modeOptions(shader, options));
}

}  // namespace polytile
