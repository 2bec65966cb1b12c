#pragma once
// The polycell include's resources on a device (shaders/polytile.glsl): its uniforms, the
// lookup tables and the tile array with mips, behind one descriptor set layout of three
// bindings; and a compute mapper that runs the include on batches of points
// (shaders/map_points.comp.glsl), checked against the CPU reference mapPoint().
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <vulkan/vulkan.h>
#include <glm/glm.hpp>

#include "asset/asset.h"
#include "mapping/polycell_map.h"

namespace polytile {

struct GBuffer;  // render/render.h

namespace gpu {
class Context;
}

class PolycellResources {
 public:
  // Uploads `tables` and the asset's tiles. `stages` may use the set. Throws polytile::Error
  // when the device's limits (texel buffer elements, array layers, image size) cannot hold
  // them, naming the limit; VulkanError when the device fails.
  // `max_array_layers` caps the tile array's layers as PolytileUploadTarget's does (0: none).
  PolycellResources(gpu::Context& context, const PolycellTables& tables, const PolytileAsset& asset,
                    VkShaderStageFlags stages = VK_SHADER_STAGE_FRAGMENT_BIT |
                                                VK_SHADER_STAGE_COMPUTE_BIT,
                    uint32_t max_array_layers = 0);
  ~PolycellResources();
  PolycellResources(const PolycellResources&) = delete;
  PolycellResources& operator=(const PolycellResources&) = delete;

  VkDescriptorSetLayout setLayout() const;
  // Resources made with the same stages have identically defined set layouts (a uniform
  // block, the table words, one tile array), so a pipeline made with one's layout binds
  // another's set (Vulkan's layout compatibility): swapping assets rebuilds no pipeline
  // (except for a change of everyBrick, a specialization constant of the renderer's).
  VkShaderStageFlags stages() const;
  VkDescriptorSet set() const;   // bind at the index the shader's POLYTILE_SET names
  // The tables store every brick (gpu::kPolytileEveryBrick): shaders for them may define
  // POLYTILE_EVERY_BRICK true.
  bool everyBrick() const;
  uint64_t deviceBytes() const;  // tables + tiles + uniforms

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// What map_points.comp reports for one point (float precision).
struct GpuPolycellPoint {
  PolycellKind kind = PolycellKind::Unmapped;
  CellClass cell_class = CellClass::Empty;
  uint32_t face = 0, tile = 0, rotation = 0;
  glm::vec2 face_uv{0.0f}, tile_uv{0.0f};
  glm::vec3 surface{0.0f};  // grid coordinates
  glm::vec4 colour{0.0f};   // level-0 bilinear texel, linear RGB (the tiles are sRGB)
};

// Maps points with the include on the GPU. Keeps its pipeline; not thread-safe.
class GpuPolycellMapper {
 public:
  GpuPolycellMapper(gpu::Context& context, const PolycellResources& resources);
  ~GpuPolycellMapper();
  GpuPolycellMapper(const GpuPolycellMapper&) = delete;
  GpuPolycellMapper& operator=(const GpuPolycellMapper&) = delete;

  // Object-space points; any count (split into dispatches within the device's limits).
  std::vector<GpuPolycellPoint> map(std::span<const glm::vec3> positions);

  // The deferred path's compute pass (shaders/shade_points.comp.glsl): per pixel of a
  // G-buffer, the include's filtered sample (polytileSample) and the renderer's lighting. All spans
  // have one entry per pixel; positions' w = 1 marks covered pixels (others come back zero).
  // `cases` (GBuffer::cases; empty: every pixel ThinPart) gives each pixel its triangle's
  // case: each case is shaded by a pipeline specialized to it (the same colours, cheaper on CPU
  // devices).
  struct ShadeInput {
    std::span<const glm::vec4> positions, ddx, ddy, normals;
    std::span<const TriangleCase> cases;
    bool lit = true;
    bool mip0 = false;                                                   // level 0 only
    glm::vec3 camera_position{0.0f}, light_direction{0.0f, 1.0f, 0.0f};  // object space
  };
  // A G-buffer's planes as a shade's input (lit, trilinear, the camera and light as
  // ShadeInput's defaults: set them after).
  static ShadeInput shadeInputOf(const GBuffer& gbuffer);
  // Linear RGB, alpha 1 on covered pixels.
  std::vector<glm::vec4> shade(const ShadeInput& input);
  // GPU time of the last shade()'s dispatches, milliseconds (0 without timestamps).
  double lastShadeGpuMs() const;
  // Host time of the last shade()'s submissions, from submit to fence, milliseconds (the
  // uploads and read-back excluded): with the G-buffer pass's GPU time, the deferred path's
  // frame time. It bounds the dispatches' cost from above where timestamps do not cover compute
  // work: lavapipe's read 0.08 ms around a 1280 x 720 shade whose submission takes ~75 ms.
  double lastShadeSubmitMs() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace polytile
