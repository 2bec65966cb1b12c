#pragma once
// Vulkan plumbing the renderer needs beyond host/vk (which serves compute stages): owners for
// images, views, samplers, render passes, framebuffers and query pools; device images; and a
// graphics pipeline for meshes. Candidates to move into host/vk once a second user appears.
#include <cstdint>
#include <span>
#include <string_view>

#include <vulkan/vulkan.h>

#include "vk/context.h"
#include "vk/handle.h"

namespace polytile::gpu {

using UniqueImage = DeviceHandle<VkImage, vkDestroyImage>;
using UniqueImageView = DeviceHandle<VkImageView, vkDestroyImageView>;
using UniqueSampler = DeviceHandle<VkSampler, vkDestroySampler>;
using UniqueRenderPass = DeviceHandle<VkRenderPass, vkDestroyRenderPass>;
using UniqueFramebuffer = DeviceHandle<VkFramebuffer, vkDestroyFramebuffer>;
using UniqueQueryPool = DeviceHandle<VkQueryPool, vkDestroyQueryPool>;

struct ImageDesc {
  VkFormat format = VK_FORMAT_UNDEFINED;
  uint32_t width = 0, height = 0;  // > 0, within maxImageDimension2D
  uint32_t mip_levels = 1;
  uint32_t layers = 0;  // 0: a plain 2D image and view; n >= 1: a 2D array of n layers
  VkSampleCountFlagBits samples = VK_SAMPLE_COUNT_1_BIT;
  VkImageUsageFlags usage = 0;
  VkImageAspectFlags aspect = VK_IMAGE_ASPECT_COLOR_BIT;  // of the view
};

// A 2D image with its own device-local memory and a view of all its mip levels. Move-only;
// must not outlive its Context.
class DeviceImage {
 public:
  DeviceImage() = default;
  // Throws polytile::Error when the image needs more memory than one allocation may hold
  // (naming `what`), VulkanError when creation or allocation fails.
  DeviceImage(const Context& context, const ImageDesc& desc, std::string_view what);

  VkImage image() const { return image_.get(); }
  VkImageView view() const { return view_.get(); }
  const ImageDesc& desc() const { return desc_; }

 private:
  UniqueMemory memory_;  // declared first: destroyed after the image and its view
  UniqueImage image_;
  UniqueImageView view_;
  ImageDesc desc_;
};

// A layout transition of all mip levels and layers of `image` (one aspect), with the given
// scopes.
void imageBarrier(VkCommandBuffer command_buffer, VkImage image, VkImageAspectFlags aspect,
                  VkImageLayout old_layout, VkImageLayout new_layout,
                  VkPipelineStageFlags src_stage, VkAccessFlags src_access,
                  VkPipelineStageFlags dst_stage, VkAccessFlags dst_access);

// Whether `format` has all of `features` with optimal tiling.
bool hasFormatFeatures(const Context& context, VkFormat format, VkFormatFeatureFlags features);

// A pipeline drawing indexed triangles from the given vertex bindings, with depth test
// (LESS) and write, no culling, no blending, dynamic viewport and scissor.
struct MeshPipelineDesc {
  std::string_view vertex_shader;    // embedded shader id, "name.vert"
  std::string_view fragment_shader;  // "name.frag"
  VkPipelineLayout layout = VK_NULL_HANDLE;
  VkRenderPass render_pass = VK_NULL_HANDLE;  // subpass 0 is used
  VkSampleCountFlagBits samples = VK_SAMPLE_COUNT_1_BIT;
  uint32_t color_attachments = 1;
  std::span<const VkVertexInputBindingDescription> bindings;
  std::span<const VkVertexInputAttributeDescription> attributes;
  // The fragment stage's specialization constants: constant_id i gets fragment_constants[i].
  std::span<const uint32_t> fragment_constants;
};
// Built through the context's pipeline cache.
UniquePipeline createMeshPipeline(const Context& context, const MeshPipelineDesc& desc);

}  // namespace polytile::gpu
