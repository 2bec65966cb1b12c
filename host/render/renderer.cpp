#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <tuple>
#include <vector>

#include <glm/gtc/packing.hpp>

#include "mapping/polycell_gpu.h"
#include "mapping/polycell_map.h"
#include "render/deferred_shade.h"
#include "render/render.h"
#include "render/render_setup.h"
#include "render/render_vk.h"
#include "render_layout.h"
#include "vk/buffer.h"
#include "vk/check.h"
#include "vk/context.h"
#include "vk/gpu_timer.h"
#include "vk/point_pass.h"

namespace polytile {
namespace {

using gpu::RenderUniforms;

// std140 layout of shaders/shared/render_layout.h, as the shaders see it.
static_assert(sizeof(RenderUniforms) == 208);
static_assert(offsetof(RenderUniforms, mvp) == 0 && offsetof(RenderUniforms, model) == 64 &&
              offsetof(RenderUniforms, camera_position) == 128 &&
              offsetof(RenderUniforms, light_direction) == 144 &&
              offsetof(RenderUniforms, texture_params) == 160 &&
              offsetof(RenderUniforms, plain_u) == 176 && offsetof(RenderUniforms, plain_v) == 192);

// Vertex bindings, each a tightly packed vec3 array: the positions and the normals live in
// one buffer (positions first), the mapping positions (_POLYTILE_POS) in their own or, when
// none are set, are the positions again: one vertex input serves both cases.
constexpr uint32_t kPositionBinding = 0;          // kRenderPositionLocation
constexpr uint32_t kNormalBinding = 1;            // kRenderNormalLocation
constexpr uint32_t kPolytilePositionBinding = 2;  // kRenderPolytilePositionLocation
constexpr uint32_t kVertexBindingCount = 3;
static_assert(sizeof(glm::vec3) == 12);

constexpr VkFormat kColourFormat = VK_FORMAT_R8G8B8A8_SRGB;
constexpr VkFormat kDepthFormat = VK_FORMAT_D32_SFLOAT;
constexpr VkFormat kTextureFormat = VK_FORMAT_R8G8B8A8_SRGB;
// Attachment order = kGBuffer*Location.
constexpr VkFormat kGBufferFormats[gpu::kGBufferTargetCount] = {
    VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R32G32B32A32_SFLOAT, VK_FORMAT_R32G32B32A32_SFLOAT,
    VK_FORMAT_R16G16B16A16_SFLOAT};
constexpr VkDeviceSize kGBufferTexelBytes[gpu::kGBufferTargetCount] = {16, 16, 16, 8};

enum class Pass { Forward, GBuffer };

const char* shaderFor(ShadingMode mode) {
  switch (mode) {
    case ShadingMode::Plain:
      return "render_plain.frag";
    case ShadingMode::Triplanar:
      return "render_triplanar.frag";
    case ShadingMode::Normals:
      return "render_normals.frag";
    case ShadingMode::Polytile:
    case ShadingMode::Cells:
    case ShadingMode::Distortion:
    case ShadingMode::TileBorders:
      return "render_polytile.frag";
  }
  return "render_triplanar.frag";  // unreachable: checkRenderOptions rejects other values
}

const char* modeName(ShadingMode mode) {
  switch (mode) {
    case ShadingMode::Plain:
      return "Plain";
    case ShadingMode::Triplanar:
      return "Triplanar";
    case ShadingMode::Normals:
      return "Normals";
    case ShadingMode::Polytile:
      return "Polytile";
    case ShadingMode::Cells:
      return "Cells";
    case ShadingMode::Distortion:
      return "Distortion";
    case ShadingMode::TileBorders:
      return "TileBorders";
  }
  return "?";
}

std::string sampleCountList(VkSampleCountFlags counts) {
  std::string list;
  for (int samples = 1; samples <= 64; samples *= 2)
    if (counts & VkSampleCountFlags(samples))
      list += (list.empty() ? "" : ", ") + std::to_string(samples);
  return list;
}

// The render pass of `pass` with `samples` per pixel. Forward: colour (+ depth) with samples,
// resolved into a single-sample image when samples > 1; the image read back ends in
// TRANSFER_SRC_OPTIMAL. G-buffer: kGBufferTargetCount single-sample colour targets + depth.
gpu::UniqueRenderPass createRenderPass(VkDevice device, Pass pass, VkSampleCountFlagBits samples) {
  std::vector<VkAttachmentDescription> attachments;
  std::vector<VkAttachmentReference> colour_refs;
  const auto add = [&](VkFormat format, VkSampleCountFlagBits count, VkAttachmentLoadOp load,
                       VkAttachmentStoreOp store, VkImageLayout final_layout) {
    VkAttachmentDescription attachment{};
    attachment.format = format;
    attachment.samples = count;
    attachment.loadOp = load;
    attachment.storeOp = store;
    attachment.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    attachment.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    attachment.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;  // cleared, resolved or overwritten
    attachment.finalLayout = final_layout;
    attachments.push_back(attachment);
    return uint32_t(attachments.size() - 1);
  };
  const bool resolve = pass == Pass::Forward && samples != VK_SAMPLE_COUNT_1_BIT;
  if (pass == Pass::Forward) {
    const uint32_t colour = add(
        kColourFormat, samples, VK_ATTACHMENT_LOAD_OP_CLEAR,
        resolve ? VK_ATTACHMENT_STORE_OP_DONT_CARE : VK_ATTACHMENT_STORE_OP_STORE,
        resolve ? VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL : VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
    colour_refs.push_back({colour, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL});
  } else {
    // Only the position target is cleared (w = 0: uncovered); the others are zeroed where
    // uncovered on read-back, which saves clearing three full-screen float targets a frame.
    for (uint32_t t = 0; t < gpu::kGBufferTargetCount; ++t) {
      const uint32_t target =
          add(kGBufferFormats[t], VK_SAMPLE_COUNT_1_BIT,
              t == gpu::kGBufferPositionLocation ? VK_ATTACHMENT_LOAD_OP_CLEAR
                                                 : VK_ATTACHMENT_LOAD_OP_DONT_CARE,
              VK_ATTACHMENT_STORE_OP_STORE, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL);
      colour_refs.push_back({target, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL});
    }
  }
  const VkAttachmentReference depth_ref{
      add(kDepthFormat, samples, VK_ATTACHMENT_LOAD_OP_CLEAR, VK_ATTACHMENT_STORE_OP_DONT_CARE,
          VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL),
      VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
  VkAttachmentReference resolve_ref{VK_ATTACHMENT_UNUSED, VK_IMAGE_LAYOUT_UNDEFINED};
  if (resolve)
    resolve_ref = {add(kColourFormat, VK_SAMPLE_COUNT_1_BIT, VK_ATTACHMENT_LOAD_OP_DONT_CARE,
                       VK_ATTACHMENT_STORE_OP_STORE, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL),
                   VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};

  VkSubpassDescription subpass{};
  subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
  subpass.colorAttachmentCount = uint32_t(colour_refs.size());
  subpass.pColorAttachments = colour_refs.data();
  subpass.pResolveAttachments = resolve ? &resolve_ref : nullptr;
  subpass.pDepthStencilAttachment = &depth_ref;

  // In: the previous frame's attachment writes and read-back copy finish before this frame
  // clears the same images. Out: colour writes (and the resolve) are visible to the copy.
  VkSubpassDependency dependencies[2]{};
  dependencies[0].srcSubpass = VK_SUBPASS_EXTERNAL;
  dependencies[0].dstSubpass = 0;
  dependencies[0].srcStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT |
                                 VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT |
                                 VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
  dependencies[0].srcAccessMask =
      VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
  dependencies[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT |
                                 VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT |
                                 VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
  dependencies[0].dstAccessMask =
      VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT |
      VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
  dependencies[1].srcSubpass = 0;
  dependencies[1].dstSubpass = VK_SUBPASS_EXTERNAL;
  dependencies[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
  dependencies[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
  dependencies[1].dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
  dependencies[1].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;

  auto info = gpu::makeInfo<VkRenderPassCreateInfo>(VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO);
  info.attachmentCount = uint32_t(attachments.size());
  info.pAttachments = attachments.data();
  info.subpassCount = 1;
  info.pSubpasses = &subpass;
  info.dependencyCount = 2;
  info.pDependencies = dependencies;
  VkRenderPass render_pass = VK_NULL_HANDLE;
  VK_CHECK(vkCreateRenderPass(device, &info, nullptr, &render_pass));
  return gpu::UniqueRenderPass(device, render_pass);
}

// The images one pass draws into at one size, the framebuffer over them, and the host buffer
// they are read back into.
struct Targets {
  uint32_t width = 0, height = 0;
  VkSampleCountFlagBits samples = VK_SAMPLE_COUNT_1_BIT;
  std::vector<gpu::DeviceImage> colour;  // Forward: [colour] or [colour, resolve]; G-buffer
  gpu::DeviceImage depth;
  gpu::UniqueFramebuffer framebuffer;
  gpu::Buffer readback;
  std::vector<VkDeviceSize> readback_offsets;  // per read-back image
  std::vector<VkImage> read_images;            // the images copied into readback
};

using CasePipelines = std::array<VkPipeline, kTriangleCaseCount>;  // by TriangleCase
using CaseCounts = std::array<uint32_t, kTriangleCaseCount>;

}  // namespace

struct Renderer::Impl {
  gpu::Context& context;
  Bounds bounds;
  uint32_t vertex_count = 0;
  uint32_t index_count = 0;
  // The mesh's triangles, and how many of each TriangleCase the index buffer holds, in case
  // order (setTriangleCases; without it every triangle is ThinPart).
  std::vector<glm::uvec3> triangles;
  CaseCounts case_triangles{};
  bool has_texture = false;

  gpu::Buffer vertices, indices, uniforms;  // vertices: vertex_count positions, then normals
  gpu::Buffer polytile_positions;           // empty: the positions are mapped
  gpu::DeviceImage texture;
  gpu::UniqueSampler mip_sampler, level0_sampler;
  gpu::UniqueDescriptorSetLayout set_layout;
  gpu::UniquePipelineLayout pipeline_layout;
  const PolycellResources* polycell = nullptr;
  VkShaderStageFlags polycell_stages = 0;  // of the set layout polycell_layout was made with
  gpu::UniquePipelineLayout polycell_layout;  // set 0 + the polycell include's set 1
  gpu::UniqueDescriptorPool descriptor_pool;  // frees the sets
  VkDescriptorSet mip_set = VK_NULL_HANDLE, level0_set = VK_NULL_HANDLE;
  gpu::GpuTimer timer;  // around every frame's render pass
  // Declared before the targets and pipelines that were made with them.
  std::map<std::pair<Pass, VkSampleCountFlagBits>, gpu::UniqueRenderPass> render_passes;
  // Keyed by pass, mode, samples, lit (the textured modes) and, for the polycell modes, level 0
  // only, the triangle case and whether the tables store every brick (specialization constants,
  // as the view is: a CPU device runs every branch a shader has); the G-buffer's by the case it
  // marks.
  std::map<std::tuple<Pass, ShadingMode, VkSampleCountFlagBits, bool, TriangleCase, bool, bool>,
           gpu::UniquePipeline>
      pipelines;
  // One set per pass (Pass::Forward, Pass::GBuffer), each remade only for another size or
  // sample count: a renderer that draws both (a deferred frame beside forward ones) keeps both
  // rather than making the other's afresh, whose first touch inside the pass costs more than
  // the pass (on a CPU device, the G-buffer pass of spot at 1280x720 after a forward frame took
  // 2.75x a forward triplanar frame when it made its targets afresh, 0.755x with them kept).
  std::unique_ptr<Targets> targets[2];
  // The baselines' deferred shade (shadeGBuffer, shaders/shade_baseline.comp.glsl), a pass per
  // mode (plain, triplanar) and lighting (unlit, lit) with the renderer's set as set 0, built on
  // first use.
  std::unique_ptr<gpu::PointPass> shade_passes[2][2];
  ShadeBuffers shade_buffers;  // the shades', kept between calls
  double shade_submit_ms = 0.0;

  Impl(gpu::Context& context_in, const Mesh& mesh, const Image& texture_image);
  // Throws polytile::Error when the device cannot render `options` in `pass`.
  void checkDevice(Pass pass, const RenderOptions& options, const char* what) const;
  VkRenderPass renderPass(Pass pass, VkSampleCountFlagBits samples);
  // For the polycell modes and the G-buffer, specialized to `triangle_case`.
  VkPipeline pipeline(Pass pass, ShadingMode mode, VkSampleCountFlagBits samples, bool lit,
                      bool level0 = false, TriangleCase triangle_case = TriangleCase::ThinPart);
  // The pipeline of each case (all `pipeline(...)` alike unless the cases are split).
  CasePipelines casePipelines(Pass pass, ShadingMode mode, VkSampleCountFlagBits samples, bool lit,
                              bool level0, bool split);
  Targets& ensureTargets(Pass pass, uint32_t width, uint32_t height, VkSampleCountFlagBits samples);
  void writeUniforms(const RenderOptions& options);
  // Submits `frames` renders of the prepared targets, the last one read back; returns the
  // GPU time of each (empty without timestamps).
  std::vector<double> draw(Pass pass, const CasePipelines& pipelines, VkDescriptorSet set,
                           std::span<const VkClearValue> clear_values, int frames,
                           bool polycell_set = false);
  // One frame's render pass (between two timestamps when the queue has them): each case's
  // triangles with its pipeline.
  void recordPass(VkCommandBuffer command_buffer, Pass pass, const CasePipelines& pipelines,
                  VkDescriptorSet set, std::span<const VkClearValue> clear_values,
                  bool polycell_set);
  void uploadIndices(std::span<const glm::uvec3> ordered);
  // The checks, pipeline, targets, uniforms and clear values of a forward render.
  struct ForwardFrame {
    CasePipelines pipelines{};
    VkDescriptorSet set = VK_NULL_HANDLE;
    VkClearValue clear_values[3]{};
    uint32_t clear_count = 2;
    bool polycell_set = false;
  };
  ForwardFrame prepareForward(const RenderOptions& options, const char* what);
  gpu::PointPass& shadePass(bool triplanar, bool lit);
};

Renderer::Impl::Impl(gpu::Context& context_in, const Mesh& mesh, const Image& texture_image)
    : context(context_in), timer(context_in) {
  validateMesh(mesh, "Renderer");
  if (mesh.positions.size() > UINT32_MAX || mesh.triangles.size() > UINT32_MAX / 3)
    throw Error("Renderer: " + std::to_string(mesh.triangles.size()) + " triangles over " +
                std::to_string(mesh.positions.size()) +
                " vertices exceed 32-bit indices; split the mesh");
  bounds = meshBounds(mesh);
  vertex_count = uint32_t(mesh.positions.size());
  index_count = uint32_t(mesh.triangles.size() * 3);
  triangles = mesh.triangles;
  case_triangles[size_t(TriangleCase::ThinPart)] = uint32_t(mesh.triangles.size());
  const VkDevice device = context.device();
  const VkPhysicalDeviceLimits& limits = context.limits();

  uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(context.physicalDevice(), &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(context.physicalDevice(), &family_count,
                                           families.data());
  const VkQueueFamilyProperties& family = families.at(context.queueFamily());
  if (!(family.queueFlags & VK_QUEUE_GRAPHICS_BIT))
    throw Error("Renderer: the queue polytile uses on " + std::string(context.deviceName()) +
                " has no graphics support; rendering needs a graphics queue");
  if (!gpu::hasFormatFeatures(context, kDepthFormat,
                              VK_FORMAT_FEATURE_DEPTH_STENCIL_ATTACHMENT_BIT))
    throw Error("Renderer: " + std::string(context.deviceName()) +
                " cannot render to D32_SFLOAT depth");

  // The texture (a white texel stands in when there is none, so the set is always complete).
  has_texture =
      !texture_image.rgba.empty() || texture_image.width != 0 || texture_image.height != 0;
  if (has_texture) checkTexture(texture_image, "Renderer");
  const Image placeholder{1, 1, {255, 255, 255, 255}};
  const Image& source = has_texture ? texture_image : placeholder;
  const uint32_t max_texture = limits.maxImageDimension2D;
  if (uint32_t(source.width) > max_texture || uint32_t(source.height) > max_texture)
    throw Error("Renderer: the texture is " + std::to_string(source.width) + " x " +
                std::to_string(source.height) + " pixels; " + std::string(context.deviceName()) +
                " samples at most " + std::to_string(max_texture) + " a side");
  const std::vector<Image> levels = mipChain(source);
  texture =
      gpu::DeviceImage(context,
                       {.format = kTextureFormat,
                        .width = uint32_t(source.width),
                        .height = uint32_t(source.height),
                        .mip_levels = uint32_t(levels.size()),
                        .usage = VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT},
                       "the texture");

  // One staging buffer for the vertices, the indices and every mip level.
  const std::vector<glm::vec3> normals = vertexNormals(mesh);
  const VkDeviceSize position_bytes = VkDeviceSize(vertex_count) * sizeof(glm::vec3);
  const VkDeviceSize vertex_bytes = 2 * position_bytes;
  const VkDeviceSize index_bytes = VkDeviceSize(index_count) * sizeof(uint32_t);
  VkDeviceSize staging_bytes = vertex_bytes + index_bytes;
  std::vector<VkBufferImageCopy> level_copies;
  for (uint32_t level = 0; level < levels.size(); ++level) {
    VkBufferImageCopy copy{};
    copy.bufferOffset = staging_bytes;  // a multiple of 4, the texel size
    copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, level, 0, 1};
    copy.imageExtent = {uint32_t(levels[level].width), uint32_t(levels[level].height), 1};
    level_copies.push_back(copy);
    staging_bytes += levels[level].rgba.size();
  }
  const gpu::Buffer staging(context, staging_bytes, gpu::MemoryDomain::Upload,
                            VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
  std::memcpy(staging.mapped(), mesh.positions.data(), position_bytes);
  std::memcpy(staging.mapped() + position_bytes, normals.data(), position_bytes);
  std::memcpy(staging.mapped() + vertex_bytes, mesh.triangles.data(), index_bytes);
  for (uint32_t level = 0; level < levels.size(); ++level)
    std::memcpy(staging.mapped() + level_copies[level].bufferOffset, levels[level].rgba.data(),
                levels[level].rgba.size());
  vertices = gpu::Buffer(context, vertex_bytes, gpu::MemoryDomain::Device,
                         VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  indices = gpu::Buffer(context, index_bytes, gpu::MemoryDomain::Device,
                        VK_BUFFER_USAGE_INDEX_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  context.submitAndWait([&](VkCommandBuffer command_buffer) {
    const VkBufferCopy vertex_copy{0, 0, vertex_bytes};
    vkCmdCopyBuffer(command_buffer, staging.get(), vertices.get(), 1, &vertex_copy);
    const VkBufferCopy index_copy{vertex_bytes, 0, index_bytes};
    vkCmdCopyBuffer(command_buffer, staging.get(), indices.get(), 1, &index_copy);
    gpu::imageBarrier(command_buffer, texture.image(), VK_IMAGE_ASPECT_COLOR_BIT,
                      VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, 0, VK_PIPELINE_STAGE_TRANSFER_BIT,
                      VK_ACCESS_TRANSFER_WRITE_BIT);
    vkCmdCopyBufferToImage(command_buffer, staging.get(), texture.image(),
                           VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, uint32_t(level_copies.size()),
                           level_copies.data());
    gpu::imageBarrier(command_buffer, texture.image(), VK_IMAGE_ASPECT_COLOR_BIT,
                      VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                      VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL, VK_PIPELINE_STAGE_TRANSFER_BIT,
                      VK_ACCESS_TRANSFER_WRITE_BIT,
                      VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT | VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                      VK_ACCESS_SHADER_READ_BIT);
    // Later submissions draw from these buffers.
    gpu::memoryBarrier(command_buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_VERTEX_INPUT_BIT,
                       VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT | VK_ACCESS_INDEX_READ_BIT);
  });

  // Samplers: trilinear, and level 0 only (bilinear) for exact comparisons. Anisotropic
  // filtering stays off: lavapipe's differs from GPUs', and the baselines do without.
  const auto sampler = [&](float max_lod) {
    auto info = gpu::makeInfo<VkSamplerCreateInfo>(VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO);
    info.magFilter = VK_FILTER_LINEAR;
    info.minFilter = VK_FILTER_LINEAR;
    info.mipmapMode = VK_SAMPLER_MIPMAP_MODE_LINEAR;
    info.addressModeU = VK_SAMPLER_ADDRESS_MODE_REPEAT;
    info.addressModeV = VK_SAMPLER_ADDRESS_MODE_REPEAT;
    info.addressModeW = VK_SAMPLER_ADDRESS_MODE_REPEAT;
    info.maxLod = max_lod;
    VkSampler handle = VK_NULL_HANDLE;
    VK_CHECK(vkCreateSampler(device, &info, nullptr, &handle));
    return gpu::UniqueSampler(device, handle);
  };
  mip_sampler = sampler(VK_LOD_CLAMP_NONE);
  level0_sampler = sampler(0.0f);

  const VkDescriptorSetLayoutBinding bindings[] = {
      {gpu::kRenderUniformsBinding, VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 1,
       VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT | VK_SHADER_STAGE_COMPUTE_BIT,
       nullptr},
      {gpu::kRenderTextureBinding, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1,
       VK_SHADER_STAGE_FRAGMENT_BIT | VK_SHADER_STAGE_COMPUTE_BIT, nullptr}};
  auto set_info = gpu::makeInfo<VkDescriptorSetLayoutCreateInfo>(
      VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO);
  set_info.bindingCount = 2;
  set_info.pBindings = bindings;
  VkDescriptorSetLayout raw_set_layout = VK_NULL_HANDLE;
  VK_CHECK(vkCreateDescriptorSetLayout(device, &set_info, nullptr, &raw_set_layout));
  set_layout = gpu::UniqueDescriptorSetLayout(device, raw_set_layout);
  // Set kRenderSet only; the polytile mode appends the polycell include's layout as set 1.
  auto layout_info =
      gpu::makeInfo<VkPipelineLayoutCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO);
  layout_info.setLayoutCount = 1;
  layout_info.pSetLayouts = &raw_set_layout;
  VkPipelineLayout raw_layout = VK_NULL_HANDLE;
  VK_CHECK(vkCreatePipelineLayout(device, &layout_info, nullptr, &raw_layout));
  pipeline_layout = gpu::UniquePipelineLayout(device, raw_layout);

  const VkDescriptorPoolSize pool_sizes[] = {{VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, 2},
                                             {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 2}};
  auto pool_info =
      gpu::makeInfo<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
  pool_info.maxSets = 2;
  pool_info.poolSizeCount = 2;
  pool_info.pPoolSizes = pool_sizes;
  VkDescriptorPool raw_pool = VK_NULL_HANDLE;
  VK_CHECK(vkCreateDescriptorPool(device, &pool_info, nullptr, &raw_pool));
  descriptor_pool = gpu::UniqueDescriptorPool(device, raw_pool);

  uniforms = gpu::Buffer(context, sizeof(RenderUniforms), gpu::MemoryDomain::Upload,
                         VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT);
  for (auto [set, set_sampler] :
       {std::pair{&mip_set, mip_sampler.get()}, std::pair{&level0_set, level0_sampler.get()}}) {
    auto allocate =
        gpu::makeInfo<VkDescriptorSetAllocateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO);
    allocate.descriptorPool = raw_pool;
    allocate.descriptorSetCount = 1;
    allocate.pSetLayouts = &raw_set_layout;
    VK_CHECK(vkAllocateDescriptorSets(device, &allocate, set));
    const VkDescriptorBufferInfo buffer_info{uniforms.get(), 0, sizeof(RenderUniforms)};
    const VkDescriptorImageInfo image_info{set_sampler, texture.view(),
                                           VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    VkWriteDescriptorSet writes[2];
    for (VkWriteDescriptorSet& write : writes) {
      write = gpu::makeInfo<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
      write.dstSet = *set;
      write.descriptorCount = 1;
    }
    writes[0].dstBinding = gpu::kRenderUniformsBinding;
    writes[0].descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER;
    writes[0].pBufferInfo = &buffer_info;
    writes[1].dstBinding = gpu::kRenderTextureBinding;
    writes[1].descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    writes[1].pImageInfo = &image_info;
    vkUpdateDescriptorSets(device, 2, writes, 0, nullptr);
  }

}

void Renderer::Impl::checkDevice(Pass pass, const RenderOptions& options, const char* what) const {
  const VkPhysicalDeviceLimits& limits = context.limits();
  const uint32_t max_width = std::min(limits.maxImageDimension2D, limits.maxFramebufferWidth);
  const uint32_t max_height = std::min(limits.maxImageDimension2D, limits.maxFramebufferHeight);
  if (uint32_t(options.width) > max_width || uint32_t(options.height) > max_height)
    throw Error(std::string(what) + ": an image of " + std::to_string(options.width) + " x " +
                std::to_string(options.height) + " pixels exceeds what " +
                std::string(context.deviceName()) + " renders: at most " +
                std::to_string(max_width) + " x " + std::to_string(max_height) +
                " (maxImageDimension2D, maxFramebufferWidth / Height)");
  const VkSampleCountFlags supported =
      limits.framebufferColorSampleCounts & limits.framebufferDepthSampleCounts;
  if (!(supported & VkSampleCountFlags(options.msaa)))
    throw Error(std::string(what) + ": msaa " + std::to_string(options.msaa) +
                " is not supported by " + std::string(context.deviceName()) + "; it supports " +
                sampleCountList(supported));

  // Every target's size, before anything is created: images past the format's resource limit
  // are invalid usage, and past the allocation limit they fail late with a bare VkResult.
  const auto check = [&](VkFormat format, VkImageUsageFlags usage, VkSampleCountFlagBits samples,
                         uint64_t texel_bytes, const char* name) {
    VkImageFormatProperties properties{};
    const VkResult result =
        vkGetPhysicalDeviceImageFormatProperties(context.physicalDevice(), format, VK_IMAGE_TYPE_2D,
                                                 VK_IMAGE_TILING_OPTIMAL, usage, 0, &properties);
    if (result != VK_SUCCESS)
      throw Error(std::string(what) + ": " + std::string(context.deviceName()) + " cannot make " +
                  name + " (" + gpu::resultName(result) + ")");
    const uint64_t bytes =
        uint64_t(options.width) * uint64_t(options.height) * texel_bytes * uint64_t(samples);
    const uint64_t limit =
        std::min<uint64_t>(properties.maxResourceSize, context.maxAllocationSize());
    if (bytes > limit)
      throw Error(std::string(what) + ": " + name + " of " + std::to_string(options.width) + " x " +
                  std::to_string(options.height) + " pixels with msaa " +
                  std::to_string(int(samples)) + " needs " + std::to_string(bytes >> 20) +
                  " MiB; " + std::string(context.deviceName()) + " allows " +
                  std::to_string(limit >> 20) + " MiB per image");
  };
  constexpr VkImageUsageFlags kRead =
      VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  const auto samples =
      pass == Pass::Forward ? VkSampleCountFlagBits(options.msaa) : VK_SAMPLE_COUNT_1_BIT;
  check(kDepthFormat, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT, samples, 4, "the depth target");
  if (pass == Pass::Forward) {
    check(kColourFormat, kRead, samples, 4, "the colour target");
  } else {
    for (uint32_t t = 0; t < gpu::kGBufferTargetCount; ++t)
      check(kGBufferFormats[t], kRead, VK_SAMPLE_COUNT_1_BIT, kGBufferTexelBytes[t],
            "a G-buffer target");
  }
}

VkRenderPass Renderer::Impl::renderPass(Pass pass, VkSampleCountFlagBits samples) {
  gpu::UniqueRenderPass& render_pass = render_passes[{pass, samples}];
  if (!render_pass) render_pass = createRenderPass(context.device(), pass, samples);
  return render_pass.get();
}

VkPipeline Renderer::Impl::pipeline(Pass pass, ShadingMode mode, VkSampleCountFlagBits samples,
                                    bool lit, bool level0, TriangleCase triangle_case) {
  if (pass == Pass::GBuffer) mode = ShadingMode::Triplanar;  // one G-buffer pipeline
  const bool polycell_shader = pass == Pass::Forward && isPolycellMode(mode);
  level0 = level0 && polycell_shader;
  // The G-buffer marks its pixels' cases, for the shade.
  if (!(polycell_shader || pass == Pass::GBuffer)) triangle_case = TriangleCase::ThinPart;
  // The tables' layout, for the polycell modes (kEveryBrick).
  const bool every_brick = polycell_shader && polycell != nullptr && polycell->everyBrick();
  // kLit: a constant of the forward shaders that texture (the G-buffer and normals never light).
  lit = lit && pass == Pass::Forward && mode != ShadingMode::Normals;
  gpu::UniquePipeline& pipeline =
      pipelines[{pass, mode, samples, level0, triangle_case, every_brick, lit}];
  if (!pipeline) {
    const VkVertexInputBindingDescription bindings[kVertexBindingCount] = {
        {kPositionBinding, sizeof(glm::vec3), VK_VERTEX_INPUT_RATE_VERTEX},
        {kNormalBinding, sizeof(glm::vec3), VK_VERTEX_INPUT_RATE_VERTEX},
        {kPolytilePositionBinding, sizeof(glm::vec3), VK_VERTEX_INPUT_RATE_VERTEX}};
    const VkVertexInputAttributeDescription attributes[] = {
        {gpu::kRenderPositionLocation, kPositionBinding, VK_FORMAT_R32G32B32_SFLOAT, 0},
        {gpu::kRenderNormalLocation, kNormalBinding, VK_FORMAT_R32G32B32_SFLOAT, 0},
        {gpu::kRenderPolytilePositionLocation, kPolytilePositionBinding, VK_FORMAT_R32G32B32_SFLOAT,
         0}};
    // render_polytile.frag's specialization constants: the view, level 0 only, the blend, the
    // cells, the tables' layout, the lighting.
    const uint32_t polycell_constants[6] = {
        polycellView(mode),           level0 ? 1u : 0u,      thinPartsConstant(triangle_case),
        cellsConstant(triangle_case), every_brick ? 1u : 0u, lit ? 1u : 0u};
    // render_gbuffer.frag's: the case.
    const uint32_t gbuffer_constants[1] = {uint32_t(triangle_case)};
    // render_plain.frag's and render_triplanar.frag's: the lighting.
    const uint32_t baseline_constants[1] = {lit ? 1u : 0u};
    pipeline = gpu::createMeshPipeline(
        context,
        {.vertex_shader = "render_mesh.vert",
         .fragment_shader = pass == Pass::GBuffer ? "render_gbuffer.frag" : shaderFor(mode),
         .layout = pass == Pass::Forward && isPolycellMode(mode) ? polycell_layout.get()
                                                                 : pipeline_layout.get(),
         .render_pass = renderPass(pass, samples),
         .samples = samples,
         .color_attachments = pass == Pass::GBuffer ? gpu::kGBufferTargetCount : 1u,
         .bindings = bindings,
         .attributes = attributes,
         .fragment_constants =
             polycell_shader                ? std::span<const uint32_t>(polycell_constants)
             : pass == Pass::GBuffer        ? std::span<const uint32_t>(gbuffer_constants)
             : mode == ShadingMode::Normals ? std::span<const uint32_t>()
                                            : std::span<const uint32_t>(baseline_constants)});
  }
  return pipeline.get();
}

Targets& Renderer::Impl::ensureTargets(Pass pass, uint32_t width, uint32_t height,
                                       VkSampleCountFlagBits samples) {
  std::unique_ptr<Targets>& kept = targets[size_t(pass)];
  if (kept && kept->width == width && kept->height == height && kept->samples == samples)
    return *kept;
  kept.reset();  // free the old size's memory first
  auto made = std::make_unique<Targets>();
  made->width = width;
  made->height = height;
  made->samples = samples;
  const auto image = [&](VkFormat format, VkSampleCountFlagBits count, VkImageUsageFlags usage,
                         VkImageAspectFlags aspect, const char* what) {
    return gpu::DeviceImage(context,
                            {.format = format,
                             .width = width,
                             .height = height,
                             .samples = count,
                             .usage = usage,
                             .aspect = aspect},
                            what);
  };
  constexpr VkImageUsageFlags kReadTarget =
      VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  std::vector<VkDeviceSize> texel_bytes;
  if (pass == Pass::Forward) {
    const bool resolve = samples != VK_SAMPLE_COUNT_1_BIT;
    made->colour.push_back(
        image(kColourFormat, samples,
              resolve ? VkImageUsageFlags(VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT) : kReadTarget,
              VK_IMAGE_ASPECT_COLOR_BIT, "the colour target"));
    if (resolve)
      made->colour.push_back(image(kColourFormat, VK_SAMPLE_COUNT_1_BIT, kReadTarget,
                                   VK_IMAGE_ASPECT_COLOR_BIT, "the resolve target"));
    made->read_images.push_back(made->colour.back().image());
    texel_bytes.push_back(4);
  } else {
    for (uint32_t t = 0; t < gpu::kGBufferTargetCount; ++t) {
      made->colour.push_back(image(kGBufferFormats[t], VK_SAMPLE_COUNT_1_BIT, kReadTarget,
                                   VK_IMAGE_ASPECT_COLOR_BIT, "a G-buffer target"));
      made->read_images.push_back(made->colour.back().image());
      texel_bytes.push_back(kGBufferTexelBytes[t]);
    }
  }
  made->depth = image(kDepthFormat, samples, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT,
                      VK_IMAGE_ASPECT_DEPTH_BIT, "the depth target");

  // Attachment order of createRenderPass: colour targets, depth, resolve.
  std::vector<VkImageView> views;
  for (size_t i = 0; i < made->colour.size(); ++i)
    if (pass == Pass::GBuffer || i == 0) views.push_back(made->colour[i].view());
  views.push_back(made->depth.view());
  if (pass == Pass::Forward && made->colour.size() == 2) views.push_back(made->colour[1].view());
  auto framebuffer_info =
      gpu::makeInfo<VkFramebufferCreateInfo>(VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO);
  framebuffer_info.renderPass = renderPass(pass, samples);
  framebuffer_info.attachmentCount = uint32_t(views.size());
  framebuffer_info.pAttachments = views.data();
  framebuffer_info.width = width;
  framebuffer_info.height = height;
  framebuffer_info.layers = 1;
  VkFramebuffer framebuffer = VK_NULL_HANDLE;
  VK_CHECK(vkCreateFramebuffer(context.device(), &framebuffer_info, nullptr, &framebuffer));
  made->framebuffer = gpu::UniqueFramebuffer(context.device(), framebuffer);

  // Offsets are multiples of 16 (the largest texel), as copies into buffers require.
  VkDeviceSize offset = 0;
  for (VkDeviceSize bytes : texel_bytes) {
    made->readback_offsets.push_back(offset);
    offset += VkDeviceSize(width) * height * bytes;
  }
  made->readback =
      gpu::Buffer(context, offset, gpu::MemoryDomain::Readback, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  kept = std::move(made);
  return *kept;
}

void Renderer::Impl::writeUniforms(const RenderOptions& options) {
  const RenderView view = makeRenderView(options.frame_bounds ? *options.frame_bounds : bounds, options);
  RenderUniforms values{};
  values.mvp = glm::mat4(view.mvp);  // products in double, then rounded once
  values.model = glm::mat4(1.0f);
  values.camera_position = glm::vec4(glm::vec3(view.eye), 1.0f);
  values.light_direction = glm::vec4(glm::vec3(view.light), 0.0f);
  values.texture_params =
      glm::vec4(float(view.texture_frequency), gpu::kTriplanarSharpness, 0.0f, 0.0f);
  values.plain_u = glm::vec4(glm::vec3(view.plain_u), 0.0f);
  values.plain_v = glm::vec4(glm::vec3(view.plain_v), 0.0f);
  // The previous submission has completed (submitAndWait), so nothing reads the buffer now.
  std::memcpy(uniforms.mapped(), &values, sizeof(values));
}

void Renderer::Impl::recordPass(VkCommandBuffer command_buffer, Pass pass,
                                const CasePipelines& case_pipelines, VkDescriptorSet set,
                                std::span<const VkClearValue> clear_values, bool polycell_set) {
  const Targets& target = *targets[size_t(pass)];
  timer.begin(command_buffer);
  auto begin = gpu::makeInfo<VkRenderPassBeginInfo>(VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO);
  begin.renderPass = renderPass(pass, target.samples);
  begin.framebuffer = target.framebuffer.get();
  begin.renderArea = {{0, 0}, {target.width, target.height}};
  begin.clearValueCount = uint32_t(clear_values.size());
  begin.pClearValues = clear_values.data();
  vkCmdBeginRenderPass(command_buffer, &begin, VK_SUBPASS_CONTENTS_INLINE);
  const VkViewport viewport{0, 0, float(target.width), float(target.height), 0, 1};
  vkCmdSetViewport(command_buffer, 0, 1, &viewport);
  vkCmdSetScissor(command_buffer, 0, 1, &begin.renderArea);
  const VkBuffer vertex_buffers[kVertexBindingCount] = {
      vertices.get(), vertices.get(),
      polytile_positions.get() != VK_NULL_HANDLE ? polytile_positions.get() : vertices.get()};
  const VkDeviceSize vertex_offsets[kVertexBindingCount] = {
      0, VkDeviceSize(vertex_count) * sizeof(glm::vec3), 0};
  vkCmdBindVertexBuffers(command_buffer, 0, kVertexBindingCount, vertex_buffers, vertex_offsets);
  vkCmdBindIndexBuffer(command_buffer, indices.get(), 0, VK_INDEX_TYPE_UINT32);
  if (polycell_set) {
    const VkDescriptorSet sets[2] = {set, polycell->set()};
    vkCmdBindDescriptorSets(command_buffer, VK_PIPELINE_BIND_POINT_GRAPHICS, polycell_layout.get(),
                            gpu::kRenderSet, 2, sets, 0, nullptr);
  } else {
    vkCmdBindDescriptorSets(command_buffer, VK_PIPELINE_BIND_POINT_GRAPHICS, pipeline_layout.get(),
                            gpu::kRenderSet, 1, &set, 0, nullptr);
  }
  // Each case's triangles with its pipeline; neighbours that share one in a single draw.
  uint32_t first_triangle = 0;
  for (int c = 0; c < kTriangleCaseCount;) {
    uint32_t count = 0;
    int next = c;
    for (; next < kTriangleCaseCount && case_pipelines[size_t(next)] == case_pipelines[size_t(c)];
         ++next)
      count += case_triangles[size_t(next)];
    if (count > 0) {
      vkCmdBindPipeline(command_buffer, VK_PIPELINE_BIND_POINT_GRAPHICS, case_pipelines[size_t(c)]);
      vkCmdDrawIndexed(command_buffer, 3 * count, 1, 3 * first_triangle, 0, 0);
    }
    first_triangle += count;
    c = next;
  }
  vkCmdEndRenderPass(command_buffer);
  timer.end(command_buffer);
}

std::vector<double> Renderer::Impl::draw(Pass pass, const CasePipelines& case_pipelines,
                                         VkDescriptorSet set,
                                         std::span<const VkClearValue> clear_values, int frames,
                                         bool polycell_set) {
  Targets& target = *targets[size_t(pass)];
  std::vector<double> frame_ms;
  for (int frame = 0; frame < frames; ++frame) {
    const bool read_back = frame == frames - 1;
    context.submitAndWait([&](VkCommandBuffer command_buffer) {
      recordPass(command_buffer, pass, case_pipelines, set, clear_values, polycell_set);
      if (!read_back) return;
      for (size_t i = 0; i < target.read_images.size(); ++i) {
        VkBufferImageCopy copy{};
        copy.bufferOffset = target.readback_offsets[i];
        copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
        copy.imageExtent = {target.width, target.height, 1};
        vkCmdCopyImageToBuffer(command_buffer, target.read_images[i],
                               VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, target.readback.get(), 1,
                               &copy);
      }
      gpu::memoryBarrier(command_buffer, VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_ACCESS_TRANSFER_WRITE_BIT, VK_PIPELINE_STAGE_HOST_BIT,
                         VK_ACCESS_HOST_READ_BIT);
    });
    if (const std::optional<double> ms = timer.milliseconds()) frame_ms.push_back(*ms);
  }
  return frame_ms;
}

Renderer::Renderer(gpu::Context& context, const Mesh& mesh, const Image& texture)
    : impl_(std::make_unique<Impl>(context, mesh, texture)) {}

Renderer::~Renderer() = default;

void Renderer::setPolycell(const PolycellResources* resources) {
  impl_->polycell = resources;
  if (resources == nullptr) return;
  // An identically defined set layout (same stages) is compatible: the pipelines stay. The
  // pipeline layout made with the first one stays valid after that one is destroyed.
  if (impl_->polycell_layout && resources->stages() == impl_->polycell_stages) return;
  // A new set layout: pipelines made with the old polycell layout are stale.
  for (auto it = impl_->pipelines.begin(); it != impl_->pipelines.end();)
    it = isPolycellMode(std::get<1>(it->first)) ? impl_->pipelines.erase(it) : std::next(it);
  impl_->polycell_stages = resources->stages();
  const VkDescriptorSetLayout layouts[2] = {impl_->set_layout.get(), resources->setLayout()};
  static_assert(gpu::kRenderSet == 0 && gpu::kRenderPolytileSet == 1);
  auto layout_info = gpu::makeInfo<VkPipelineLayoutCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO);
  layout_info.setLayoutCount = 2;
  layout_info.pSetLayouts = layouts;
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VK_CHECK(vkCreatePipelineLayout(impl_->context.device(), &layout_info, nullptr, &layout));
  impl_->polycell_layout = gpu::UniquePipelineLayout(impl_->context.device(), layout);
}

void Renderer::setPolytilePositions(std::span<const glm::vec3> positions) {
  if (positions.empty()) {
    // The previous submission has completed (submitAndWait): nothing reads the buffer now.
    impl_->polytile_positions = gpu::Buffer();
    return;
  }
  if (positions.size() != impl_->vertex_count)
    throw Error("setPolytilePositions: " + std::to_string(positions.size()) +
                " positions for a mesh of " + std::to_string(impl_->vertex_count) +
                " vertices (one per vertex, or none for the raw positions)");
  for (size_t v = 0; v < positions.size(); ++v)
    if (!std::isfinite(positions[v].x) || !std::isfinite(positions[v].y) ||
        !std::isfinite(positions[v].z))
      throw Error("setPolytilePositions: the position of vertex " + std::to_string(v) +
                  " is not finite");
  gpu::Context& context = impl_->context;
  const VkDeviceSize bytes = positions.size_bytes();
  const gpu::Buffer staging(context, bytes, gpu::MemoryDomain::Upload,
                            VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
  std::memcpy(staging.mapped(), positions.data(), bytes);
  gpu::Buffer uploaded(context, bytes, gpu::MemoryDomain::Device,
                       VK_BUFFER_USAGE_VERTEX_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  context.submitAndWait([&](VkCommandBuffer command_buffer) {
    const VkBufferCopy copy{0, 0, bytes};
    vkCmdCopyBuffer(command_buffer, staging.get(), uploaded.get(), 1, &copy);
    gpu::memoryBarrier(command_buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_VERTEX_INPUT_BIT, VK_ACCESS_VERTEX_ATTRIBUTE_READ_BIT);
  });
  impl_->polytile_positions = std::move(uploaded);
}

void Renderer::Impl::uploadIndices(std::span<const glm::uvec3> ordered) {
  const VkDeviceSize bytes = ordered.size_bytes();
  const gpu::Buffer staging(context, bytes, gpu::MemoryDomain::Upload,
                            VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
  std::memcpy(staging.mapped(), ordered.data(), bytes);
  // The previous submission has completed (submitAndWait): nothing reads the buffer now.
  context.submitAndWait([&](VkCommandBuffer command_buffer) {
    const VkBufferCopy copy{0, 0, bytes};
    vkCmdCopyBuffer(command_buffer, staging.get(), indices.get(), 1, &copy);
    gpu::memoryBarrier(command_buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_VERTEX_INPUT_BIT, VK_ACCESS_INDEX_READ_BIT);
  });
}

void Renderer::setTriangleCases(std::span<const TriangleCase> cases) {
  Impl& impl = *impl_;
  const bool was_split =
      impl.case_triangles[size_t(TriangleCase::ThinPart)] != impl.triangles.size();
  if (cases.empty()) {
    if (was_split) impl.uploadIndices(impl.triangles);
    impl.case_triangles = {};
    impl.case_triangles[size_t(TriangleCase::ThinPart)] = uint32_t(impl.triangles.size());
    return;
  }
  if (cases.size() != impl.triangles.size())
    throw Error("setTriangleCases: " + std::to_string(cases.size()) + " cases for a mesh of " +
                std::to_string(impl.triangles.size()) + " triangles (one per triangle, or none)");
  CaseCounts counts{};
  for (TriangleCase c : cases) {
    if (uint32_t(c) >= uint32_t(kTriangleCaseCount))
      throw Error("setTriangleCases: case " + std::to_string(int(c)) + " is not a TriangleCase");
    ++counts[size_t(c)];
  }
  // In case order, each case's triangles in mesh order.
  CaseCounts next{};
  for (int c = 1; c < kTriangleCaseCount; ++c)
    next[size_t(c)] = next[size_t(c - 1)] + counts[size_t(c - 1)];
  std::vector<glm::uvec3> ordered(impl.triangles.size());
  for (size_t t = 0; t < impl.triangles.size(); ++t)
    ordered[next[size_t(cases[t])]++] = impl.triangles[t];
  impl.uploadIndices(ordered);
  impl.case_triangles = counts;
}

CasePipelines Renderer::Impl::casePipelines(Pass pass, ShadingMode mode,
                                            VkSampleCountFlagBits samples, bool lit, bool level0,
                                            bool split) {
  CasePipelines made;
  made.fill(pipeline(pass, mode, samples, lit, level0, TriangleCase::ThinPart));
  if (split)
    for (int c = 0; c < kTriangleCaseCount - 1; ++c)
      if (case_triangles[size_t(c)] > 0)
        made[size_t(c)] = pipeline(pass, mode, samples, lit, level0, TriangleCase(c));
  return made;
}

Renderer::Impl::ForwardFrame Renderer::Impl::prepareForward(const RenderOptions& options,
                                                            const char* what) {
  checkRenderOptions(options, what);
  checkDevice(Pass::Forward, options, what);
  ForwardFrame frame;
  frame.polycell_set = isPolycellMode(options.mode);
  if (frame.polycell_set && polycell == nullptr)
    throw Error(std::string(what) + ": ShadingMode::" + modeName(options.mode) +
                " needs the polycell resources of an asset (Renderer::setPolycell)");
  if (options.mode != ShadingMode::Normals && !frame.polycell_set && !has_texture)
    throw Error(std::string(what) + ": ShadingMode::" + modeName(options.mode) +
                " samples a texture, and this Renderer was made without one");
  const auto samples = VkSampleCountFlagBits(options.msaa);
  // Each case's triangles take their own pipeline; not with MSAA, whose pixel centres may lie
  // outside the triangle.
  frame.pipelines =
      casePipelines(Pass::Forward, options.mode, samples, options.lit, !options.mipmaps,
                    frame.polycell_set && samples == VK_SAMPLE_COUNT_1_BIT);
  ensureTargets(Pass::Forward, uint32_t(options.width), uint32_t(options.height), samples);
  writeUniforms(options);
  frame.set = options.mipmaps ? mip_set : level0_set;
  // The clear colour is linear: the sRGB attachment encodes it back to options.background.
  for (int c = 0; c < 3; ++c)
    frame.clear_values[0].color.float32[c] = float(srgbToLinear(options.background[c]));
  frame.clear_values[0].color.float32[3] = options.background.a;
  frame.clear_values[1].depthStencil = {1.0f, 0};
  frame.clear_count = samples == VK_SAMPLE_COUNT_1_BIT ? 2 : 3;
  return frame;
}

RenderResult Renderer::render(const RenderOptions& options) {
  const Impl::ForwardFrame frame = impl_->prepareForward(options, "render");
  RenderResult result;
  result.gpu_frame_ms = impl_->draw(Pass::Forward, frame.pipelines, frame.set,
                                    std::span(frame.clear_values, frame.clear_count),
                                    options.frames, frame.polycell_set);
  result.image = {options.width, options.height,
                  std::vector<uint8_t>(size_t(options.width) * size_t(options.height) * 4)};
  std::memcpy(result.image.rgba.data(), impl_->targets[size_t(Pass::Forward)]->readback.mapped(),
              result.image.rgba.size());
  return result;
}

VkImage Renderer::recordRender(VkCommandBuffer command_buffer, const RenderOptions& options) {
  const Impl::ForwardFrame frame = impl_->prepareForward(options, "recordRender");
  impl_->recordPass(command_buffer, Pass::Forward, frame.pipelines, frame.set,
                    std::span(frame.clear_values, frame.clear_count), frame.polycell_set);
  return impl_->targets[size_t(Pass::Forward)]->colour.back().image();
}

std::optional<double> Renderer::lastGpuFrameMs() { return impl_->timer.milliseconds(); }

GBuffer Renderer::renderGBuffer(const RenderOptions& options) {
  checkRenderOptions(options, "renderGBuffer");
  if (options.msaa != 1)
    throw Error("renderGBuffer: msaa " + std::to_string(options.msaa) +
                "; the G-buffer holds one sample per pixel (use msaa 1)");
  impl_->checkDevice(Pass::GBuffer, options, "renderGBuffer");
  const uint32_t width = uint32_t(options.width), height = uint32_t(options.height);
  const CasePipelines case_pipelines = impl_->casePipelines(
      Pass::GBuffer, ShadingMode::Triplanar, VK_SAMPLE_COUNT_1_BIT, false, false, true);
  const Targets& target = impl_->ensureTargets(Pass::GBuffer, width, height, VK_SAMPLE_COUNT_1_BIT);
  impl_->writeUniforms(options);
  VkClearValue clear_values[gpu::kGBufferTargetCount + 1]{};  // zeros: uncovered
  clear_values[gpu::kGBufferTargetCount].depthStencil = {1.0f, 0};
  const std::vector<double> frame_ms =
      impl_->draw(Pass::GBuffer, case_pipelines, impl_->mip_set, clear_values, 1);

  GBuffer result;
  result.gpu_ms = frame_ms.empty() ? 0.0 : frame_ms.front();
  result.width = options.width;
  result.height = options.height;
  const size_t pixels = size_t(width) * height;
  const auto floats = [&](uint32_t target_index) {
    std::vector<glm::vec4> values(pixels);
    std::memcpy(values.data(), target.readback.mapped() + target.readback_offsets[target_index],
                pixels * sizeof(glm::vec4));
    return values;
  };
  result.position = floats(gpu::kGBufferPositionLocation);
  result.ddx = floats(gpu::kGBufferDdxLocation);
  result.ddy = floats(gpu::kGBufferDdyLocation);
  result.normal.resize(pixels);
  const std::byte* halves =
      target.readback.mapped() + target.readback_offsets[gpu::kGBufferNormalLocation];
  for (size_t i = 0; i < pixels; ++i) {
    uint64_t packed;
    std::memcpy(&packed, halves + i * sizeof(packed), sizeof(packed));
    result.normal[i] = glm::unpackHalf4x16(packed);
  }
  result.coverage.resize(pixels);
  result.cases.resize(pixels);
  for (size_t i = 0; i < pixels; ++i) {
    result.coverage[i] = result.position[i].w > 0.5f ? 1 : 0;
    // The case, exact in 16-bit float; uncovered pixels ThinPart.
    const float stored_case = result.normal[i].w;
    result.cases[i] = result.coverage[i] && stored_case >= 0.0f && stored_case < 2.5f
                          ? TriangleCase(uint8_t(stored_case + 0.5f))
                          : TriangleCase::ThinPart;
    if (!result.coverage[i]) result.ddx[i] = result.ddy[i] = result.normal[i] = glm::vec4(0.0f);
    result.normal[i].w = result.coverage[i] ? 1.0f : 0.0f;
  }
  return result;
}

RenderResult renderMesh(gpu::Context& context, const Mesh& mesh, const Image& texture,
                        const RenderOptions& options) {
  return Renderer(context, mesh, texture).render(options);
}

namespace {
constexpr size_t kShadeBatch = size_t(1) << 20;  // pixels per submission: 64 MiB of buffers
// The own set of shade_baseline.comp (its set 1): the packed G-buffer pixels, colours.
constexpr VkDescriptorType kShadeSet[2] = {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER,
                                           VK_DESCRIPTOR_TYPE_STORAGE_BUFFER};
}  // namespace

gpu::PointPass& Renderer::Impl::shadePass(bool triplanar, bool lit) {
  std::unique_ptr<gpu::PointPass>& made = shade_passes[triplanar ? 1 : 0][lit ? 1 : 0];
  if (made) return *made;
  const VkBool32 values[2] = {triplanar ? VK_TRUE : VK_FALSE, lit ? VK_TRUE : VK_FALSE};
  const VkSpecializationMapEntry entries[2] = {{0, 0, sizeof(VkBool32)},
                                               {1, sizeof(VkBool32), sizeof(VkBool32)}};
  const VkSpecializationInfo specialization{2, entries, sizeof(values), values};
  made = std::make_unique<gpu::PointPass>(context, "shade_baseline.comp", kShadeSet,
                                          set_layout.get(), gpu::kRenderSet, 0, &specialization);
  return *made;
}

std::vector<glm::vec4> Renderer::shadeGBuffer(const GBuffer& gbuffer,
                                              const RenderOptions& options) {
  if (options.mode != ShadingMode::Plain && options.mode != ShadingMode::Triplanar)
    throw Error(std::string("shadeGBuffer: ShadingMode::") + modeName(options.mode) +
                " has no baseline shade here (Plain or Triplanar; the polytile modes shade "
                "through GpuPolycellMapper::shade)");
  if (!impl_->has_texture)
    throw Error(std::string("shadeGBuffer: ShadingMode::") + modeName(options.mode) +
                " samples a texture, and this Renderer was made without one");
  if (impl_->polytile_positions.get() != VK_NULL_HANDLE)
    throw Error(
        "shadeGBuffer: this Renderer's G-buffer holds the polytile positions "
        "(setPolytilePositions), not the object-space positions the baselines shade");
  const size_t pixels = gbuffer.position.size();
  if (gbuffer.ddx.size() != pixels || gbuffer.ddy.size() != pixels ||
      gbuffer.normal.size() != pixels)
    throw Error("shadeGBuffer: the G-buffer's planes differ in size");
  if (uint64_t(gbuffer.width) * uint64_t(std::max(gbuffer.height, 0)) != pixels ||
      gbuffer.width != options.width || gbuffer.height != options.height)
    throw Error("shadeGBuffer: the G-buffer holds " + std::to_string(pixels) + " pixels as " +
                std::to_string(gbuffer.width) + " x " + std::to_string(gbuffer.height) +
                "; shading it needs the options it was rendered with (" +
                std::to_string(options.width) + " x " + std::to_string(options.height) + ")");
  gpu::Context& context = impl_->context;
  gpu::PointPass& pass = impl_->shadePass(options.mode == ShadingMode::Triplanar, options.lit);
  impl_->writeUniforms(options);
  const VkDescriptorSet render_set = options.mipmaps ? impl_->mip_set : impl_->level0_set;
  impl_->shade_submit_ms = 0.0;
  return shadeCoveredPixels(context, gbuffer.position, gbuffer.ddx, gbuffer.ddy, gbuffer.normal, {},
                            kShadeBatch, impl_->shade_buffers,
                            [&](const ShadeSubmission& submission) {
                              impl_->shade_submit_ms +=
                                  pass.run(render_set, submission.input,
                                           std::span(&submission.colours, 1), submission.count)
                                      .submit_ms;
                            });
}

double Renderer::lastShadeSubmitMs() const {
  return impl_->shade_submit_ms;
}

GBuffer renderGBuffer(gpu::Context& context, const Mesh& mesh, const RenderOptions& options) {
  return Renderer(context, mesh, Image{}).renderGBuffer(options);
}

}  // namespace polytile
