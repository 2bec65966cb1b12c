#include "mapping/polycell_gpu.h"

#include <algorithm>
#include <cstddef>

#include "core/error.h"
#include "render/deferred_shade.h"
#include "render/render.h"
#include "render_layout.h"
#include "runtime/device_upload.h"
#include "vk/buffer.h"
#include "vk/check.h"
#include "vk/context.h"
#include "vk/point_pass.h"

namespace polytile {

static_assert(offsetof(gpu::PolytileUniforms, lattice) == 16 && offsetof(gpu::PolytileUniforms, bricks) == 32 &&
              offsetof(gpu::PolytileUniforms, tiles) == 48 && offsetof(gpu::PolytileUniforms, offsets) == 64 &&
              offsetof(gpu::PolytileUniforms, offsets2) == 80);

// The runtime upload (host/runtime/device_upload.h) into the context's device, owned here.
struct PolycellResources::Impl {
  VkDevice device = VK_NULL_HANDLE;
  VkShaderStageFlags stages = 0;
  bool every_brick = false;
  PolytileDeviceObjects objects;
  ~Impl() { destroyPolytileDeviceObjects(device, objects); }
};

PolycellResources::PolycellResources(gpu::Context& context, const PolycellTables& tables,
                                     const PolytileAsset& asset, VkShaderStageFlags stages,
                                     uint32_t max_array_layers)
    : impl_(std::make_unique<Impl>()) {
  impl_->device = context.device();
  impl_->stages = stages;
  impl_->every_brick = (tables.uniforms.offsets.x & gpu::kPolytileEveryBrick) != 0;
  // A transient pool on the context's queue family, for the one upload submission.
  auto pool_info = gpu::makeInfo<VkCommandPoolCreateInfo>(VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO);
  pool_info.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
  pool_info.queueFamilyIndex = context.queueFamily();
  VkCommandPool raw_pool = VK_NULL_HANDLE;
  VK_CHECK(vkCreateCommandPool(context.device(), &pool_info, nullptr, &raw_pool));
  const gpu::UniqueCommandPool pool(context.device(), raw_pool);
  impl_->objects = uploadPolytileTables(
      tables, asset,
      {context.physicalDevice(), context.device(), context.queue(), raw_pool, max_array_layers},
      stages);
}

PolycellResources::~PolycellResources() = default;
VkDescriptorSetLayout PolycellResources::setLayout() const { return impl_->objects.set_layout; }
VkDescriptorSet PolycellResources::set() const { return impl_->objects.set; }
VkShaderStageFlags PolycellResources::stages() const { return impl_->stages; }
bool PolycellResources::everyBrick() const {
  return impl_->every_brick;
}
uint64_t PolycellResources::deviceBytes() const { return impl_->objects.device_bytes; }

namespace {
constexpr uint32_t kMapBatch = 1u << 20;  // points per submission: 80 MiB of buffers at most
constexpr VkDeviceSize kIdBytes = 16, kValueBytes = 48;
// A triangle case with fewer pixels than this in a shade submission is shaded by the next, more
// general case's pipeline (a superset of its cells: the same colours) rather than by a dispatch
// of its own: on lavapipe a dispatch costs about 65 us, a pixel in the more general pipeline a
// few ns more. Measured on spot at 1280 x 720 (24588 / 60155 / 657 / 5586 pixels by case), its
// 657 pixels of any cells with the thin parts' pipeline: the shade 1.0385 -> 1.026x
// triplanar's, each directly after it. The flat cells' 24588 pixels gain nothing with the
// direct cells' pipeline (1.044x).
constexpr uint32_t kShadeMergeBelow = 8192;
}  // namespace

// Push constants of shade_points.comp after {first, count}.
struct ShadeConstants {
  uint32_t mip0;
  uint32_t unused;  // the vec4s' 16-byte alignment in the shader's block
  glm::vec4 camera_position, light_direction;
};
// After the pass's {first, count}: offset 8 of the shader's push constants.
static_assert(sizeof(ShadeConstants) == 40 && offsetof(ShadeConstants, camera_position) == 8);

struct GpuPolycellMapper::Impl {
  gpu::Context& context;
  VkDescriptorSet polycell_set;
  // The polycell include's set is their set 1. The shade has a pipeline per TriangleCase and
  // lighting (shade_points.comp's kThinParts, kCells and kLit, with kEveryBrick of the tables),
  // built on first use: pipeline c + kTriangleCaseCount * lit.
  gpu::PointPass map_pass;
  std::unique_ptr<gpu::PointPass> shade_pass;
  ShadeBuffers shade_buffers;  // the shade's, kept between calls
  VkDescriptorSetLayout polycell_layout;
  bool every_brick;
  double shade_gpu_ms = 0.0;     // of the last shade()
  double shade_submit_ms = 0.0;  // of the last shade()
  Impl(gpu::Context& c, const PolycellResources& resources)
      : context(c),
        polycell_set(resources.set()),
        map_pass(c, "map_points.comp", kMapSet, resources.setLayout(), 1, 0),
        polycell_layout(resources.setLayout()),
        every_brick(resources.everyBrick()) {}
  gpu::PointPass& shadePass() {
    if (shade_pass) return *shade_pass;
    constexpr int kPipelines = 2 * kTriangleCaseCount;
    uint32_t values[kPipelines][4];
    const VkSpecializationMapEntry entries[4] = {{0, 0, sizeof(uint32_t)},
                                                 {1, sizeof(uint32_t), sizeof(uint32_t)},
                                                 {2, 2 * sizeof(uint32_t), sizeof(uint32_t)},
                                                 {3, 3 * sizeof(uint32_t), sizeof(uint32_t)}};
    VkSpecializationInfo specializations[kPipelines];
    for (int p = 0; p < kPipelines; ++p) {
      const TriangleCase c = TriangleCase(p % kTriangleCaseCount);
      values[p][0] = thinPartsConstant(c);
      values[p][1] = cellsConstant(c);
      values[p][2] = every_brick ? 1u : 0u;
      values[p][3] = p >= kTriangleCaseCount ? 1u : 0u;
      specializations[p] = {4, entries, sizeof(values[p]), values[p]};
    }
    shade_pass = std::make_unique<gpu::PointPass>(
        context, "shade_points.comp", kShadeSet, polycell_layout, 1,
        uint32_t(sizeof(ShadeConstants)), std::span<const VkSpecializationInfo>(specializations));
    return *shade_pass;
  }
  // Set 0 of map_points.comp (points, ids, values) and of shade_points.comp (the packed
  // G-buffer pixels, colours).
  static constexpr VkDescriptorType kMapSet[3] = {VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                                  VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
                                                  VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
  static constexpr VkDescriptorType kShadeSet[2] = {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                                    VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
};

GpuPolycellMapper::GpuPolycellMapper(gpu::Context& context, const PolycellResources& resources)
    : impl_(std::make_unique<Impl>(context, resources)) {}

GpuPolycellMapper::~GpuPolycellMapper() = default;

std::vector<GpuPolycellPoint> GpuPolycellMapper::map(std::span<const glm::vec3> positions) {
  gpu::Context& context = impl_->context;
  std::vector<GpuPolycellPoint> results(positions.size());
  for (size_t start = 0; start < positions.size(); start += kMapBatch) {
    const uint32_t count = uint32_t(std::min<size_t>(kMapBatch, positions.size() - start));
    const gpu::Buffer points(context, VkDeviceSize(count) * 16, gpu::MemoryDomain::Upload);
    const gpu::Buffer ids(context, VkDeviceSize(count) * kIdBytes, gpu::MemoryDomain::Readback);
    const gpu::Buffer values(context, VkDeviceSize(count) * kValueBytes, gpu::MemoryDomain::Readback);
    auto* packed = reinterpret_cast<glm::vec4*>(points.mapped());
    for (uint32_t i = 0; i < count; ++i) packed[i] = glm::vec4(positions[start + i], 1.0f);

    const VkBuffer storage[3] = {points.get(), ids.get(), values.get()};
    impl_->map_pass.run(impl_->polycell_set, VK_NULL_HANDLE, storage, count);

    const auto* id_words = reinterpret_cast<const glm::uvec4*>(ids.mapped());
    const auto* value_words = reinterpret_cast<const glm::vec4*>(values.mapped());
    for (uint32_t i = 0; i < count; ++i) {
      GpuPolycellPoint& out = results[start + i];
      const glm::uvec4 id = id_words[i];
      out.kind = PolycellKind(std::min<uint32_t>(id.x, 3));
      out.cell_class = CellClass(id.y & 0xFFu);
      out.rotation = id.y >> 8;
      out.face = id.z;
      out.tile = id.w;
      const glm::vec4 uv = value_words[3 * i];
      out.face_uv = {uv.x, uv.y};
      out.tile_uv = {uv.z, uv.w};
      out.surface = glm::vec3(value_words[3 * i + 1]);
      out.colour = value_words[3 * i + 2];
    }
  }
  return results;
}

double GpuPolycellMapper::lastShadeGpuMs() const { return impl_->shade_gpu_ms; }
double GpuPolycellMapper::lastShadeSubmitMs() const { return impl_->shade_submit_ms; }

GpuPolycellMapper::ShadeInput GpuPolycellMapper::shadeInputOf(const GBuffer& gbuffer) {
  ShadeInput input;
  input.positions = gbuffer.position;
  input.ddx = gbuffer.ddx;
  input.ddy = gbuffer.ddy;
  input.normals = gbuffer.normal;
  input.cases = gbuffer.cases;
  return input;
}

std::vector<glm::vec4> GpuPolycellMapper::shade(const ShadeInput& input) {
  gpu::Context& context = impl_->context;
  const size_t pixels = input.positions.size();
  if (input.ddx.size() != pixels || input.ddy.size() != pixels || input.normals.size() != pixels)
    throw Error("GpuPolycellMapper::shade: the G-buffer's planes differ in size");
  impl_->shade_gpu_ms = 0.0;
  impl_->shade_submit_ms = 0.0;
  const ShadeConstants constants{input.mip0 ? 1u : 0u, 0u, glm::vec4(input.camera_position, 1.0f),
                                 glm::vec4(input.light_direction, 0.0f)};
  return shadeCoveredPixels(context, input.positions, input.ddx, input.ddy, input.normals,
                            input.cases, kMapBatch, impl_->shade_buffers,
                            [&](const ShadeSubmission& batch) {
                              // Each case's pixels with its pipeline, in one submission.
                              std::vector<gpu::PointPass::Range> ranges;
                              const uint32_t lit_pipelines =
                                  input.lit ? uint32_t(kTriangleCaseCount) : 0u;
                              uint32_t begin = batch.case_begin[0];
                              for (uint32_t c = 0; c < uint32_t(kTriangleCaseCount); ++c) {
                                const uint32_t end = batch.case_begin[c + 1];
                                const bool last = c + 1 == uint32_t(kTriangleCaseCount);
                                if (!last && end - begin < kShadeMergeBelow) continue;
                                ranges.push_back({c + lit_pipelines, begin, end});
                                begin = end;
                              }
                              const auto times = impl_->shadePass().run(
                                  impl_->polycell_set, batch.input, std::span(&batch.colours, 1),
                                  ranges, std::as_bytes(std::span(&constants, 1)));
                              impl_->shade_gpu_ms += times.gpu_ms;
                              impl_->shade_submit_ms += times.submit_ms;
                            });
}

}  // namespace polytile
