#pragma once
// What the viewer draws: one mesh with an asset, in every shader of 'polytile render', recorded
// into the viewer's frame instead of read back. The naive tiles and the polycube mesh are made
// on first use and dropped when the asset changes.
#include <memory>
#include <optional>

#include <vulkan/vulkan.h>

#include "asset/asset.h"
#include "core/mesh.h"
#include "io/image_io.h"
#include "mapping/polycell_map.h"
#include "pipeline/render_pipeline.h"

namespace polytile {

namespace gpu {
class Context;
}
class PolycellResources;
class Renderer;

class ViewerScene {
 public:
  // `mesh` is the asset's mesh (checked), drawn as the asset maps it: `mapped_mesh`
  // (assetMesh(asset, mesh), made here when null). `texture` may be empty (then the triplanar
  // and naive shaders are unavailable).
  ViewerScene(gpu::Context& context, const Mesh& mesh, const Image& texture, PolytileAsset asset,
              const Mesh* mapped_mesh = nullptr);
  ~ViewerScene();
  ViewerScene(const ViewerScene&) = delete;
  ViewerScene& operator=(const ViewerScene&) = delete;

  // A new asset for the same mesh (a rebuild), with the texture it was built from, the mesh it
  // maps and its lookup tables (assetMesh(asset, mesh) and buildPolycellTables(asset,
  // &mapped_mesh); made here when null). Waits for the device.
  void setAsset(PolytileAsset asset, const Image& texture, const PolycellTables* tables = nullptr,
                const Mesh* mapped_mesh = nullptr);
  // The naive ablation's asset (the same polycube with unmatched tiles), from a rebuild.
  void setNaiveAsset(PolytileAsset asset, const PolycellTables* tables = nullptr);
  bool hasNaiveAsset() const { return naive_resources_ != nullptr; }

  const PolytileAsset& asset() const { return asset_; }
  const Mesh& mesh() const { return mesh_; }  // the mesh drawn: the asset's mapped mesh
  const Image& texture() const { return texture_; }
  // Whether `shader` can be drawn now (a texture for triplanar and plain, naive tiles for
  // naive).
  bool canDraw(RenderShader shader) const;

  // Records `shader`'s render of `options` (its mode is set from the shader; the mesh's own
  // box is framed unless options.frame_bounds says otherwise) into `command_buffer` and
  // returns the colour image (see Renderer::recordRender). Throws polytile::Error when the
  // shader cannot be drawn now.
  VkImage record(VkCommandBuffer command_buffer, RenderShader shader, const RenderOptions& options);
  // GPU time of the last recorded frame (waits); nullopt without timestamps.
  std::optional<double> lastGpuFrameMs();
  // The same frame rendered headless (Renderer::render): the reference the viewer's image
  // and frame times are compared with.
  RenderResult renderHeadless(RenderShader shader, const RenderOptions& options);

  uint64_t cubes() const { return cubes_; }

 private:
  Renderer& rendererFor(RenderShader shader);
  RenderOptions modeOptions(RenderShader shader, const RenderOptions& options) const;

  gpu::Context& context_;
  Mesh input_mesh_;  // the assets' mesh
  Mesh mesh_;        // the current asset's mapped mesh (its subdivision, or input_mesh_)
  Image texture_;
  PolytileAsset asset_;
  Bounds bounds_;
  uint64_t cubes_ = 0;
  std::unique_ptr<PolycellResources> resources_, naive_resources_;
  // The naive tiles are drawn by the mesh's renderer with their own set: the set layouts are
  // compatible, so switching keeps the pipelines.
  std::unique_ptr<Renderer> mesh_renderer_, polycube_renderer_;
  Mesh polycube_mesh_;
  Renderer* last_renderer_ = nullptr;
};

}  // namespace polytile
