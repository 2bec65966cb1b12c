#pragma once
// Compute pipelines whose descriptor set 0 is N storage buffers (binding i = buffer i), plus
// optional push constants: the only shape polytile's compute stages need.
#include <cstdint>
#include <span>
#include <string_view>

#include <vulkan/vulkan.h>

#include "vk/context.h"
#include "vk/handle.h"

namespace polytile::gpu {

// A storage buffer range for one binding; size VK_WHOLE_SIZE = to the end of the buffer.
struct BufferBinding {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize offset = 0;
  VkDeviceSize size = VK_WHOLE_SIZE;
};

// The pieces compute passes are made of (ComputePipeline below and gpu::PointPass in
// vk/point_pass.h are built from them).
// A set layout for the compute stage with one descriptor of type types[i] at binding i.
UniqueDescriptorSetLayout computeSetLayout(VkDevice device,
                                           std::span<const VkDescriptorType> types);
// A set layout of `count` storage buffers at bindings 0..count-1, for the compute stage.
UniqueDescriptorSetLayout storageBufferSetLayout(VkDevice device, uint32_t count);
// A compute pipeline layout: `set_layouts` as sets 0, 1, ..., and `push_constant_bytes` at
// offset 0 (0: none).
UniquePipelineLayout computePipelineLayout(VkDevice device,
                                           std::span<const VkDescriptorSetLayout> set_layouts,
                                           uint32_t push_constant_bytes);
// A pool of up to `max_sets` sets of the computeSetLayout of `types`, freed one by one.
UniqueDescriptorPool computeSetPool(VkDevice device, uint32_t max_sets,
                                    std::span<const VkDescriptorType> types);
// Embedded shader `shader_id` ("name.comp") built with `layout` through the context's
// pipeline cache, with its specialization constants (none when null).
UniquePipeline createComputePipeline(const Context& context, std::string_view shader_id,
                                     VkPipelineLayout layout,
                                     const VkSpecializationInfo* specialization = nullptr);
// Points bindings first_binding.. of `set` at `buffers` (storage buffers).
void writeStorageBuffers(VkDevice device, VkDescriptorSet set,
                         std::span<const BufferBinding> buffers, uint32_t first_binding = 0);
// A view of `size` bytes of `buffer` from its start as `format` texels.
UniqueBufferView texelBufferView(VkDevice device, VkBuffer buffer, VkFormat format,
                                 VkDeviceSize size);
// Points binding `binding` of `set` (a uniform texel buffer) at `view`.
void writeUniformTexelBuffer(VkDevice device, VkDescriptorSet set, uint32_t binding,
                             VkBufferView view);

class ComputePipeline {
 public:
  // Builds embedded shader `shader_id` ("name.comp") through the context's pipeline cache.
  // Set 0 holds `storage_buffers` storage buffers at bindings 0..N-1; `push_constant_bytes`
  // (a multiple of 4; 0 = none) at offset 0. Throws polytile::Error when the push constants
  // exceed the device limit. Prefer Context::computePipeline, which builds each once.
  ComputePipeline(const Context& context, std::string_view shader_id, uint32_t storage_buffers,
                  uint32_t push_constant_bytes);

  VkPipeline pipeline() const { return pipeline_.get(); }
  VkPipelineLayout layout() const { return layout_.get(); }
  VkDescriptorSetLayout setLayout() const { return set_layout_.get(); }
  uint32_t storageBufferCount() const { return storage_buffers_; }
  uint32_t pushConstantBytes() const { return push_constant_bytes_; }

  // Binds the pipeline and `set` (from a DescriptorPool) for dispatches.
  void bind(VkCommandBuffer command_buffer, VkDescriptorSet set) const;
  // Pushes `values`, whose size must equal push_constant_bytes.
  template <typename T>
  void push(VkCommandBuffer command_buffer, const T& values) const {
    pushBytes(command_buffer, &values, uint32_t(sizeof(T)));
  }

 private:
  void pushBytes(VkCommandBuffer command_buffer, const void* data, uint32_t size) const;

  UniqueDescriptorSetLayout set_layout_;
  UniquePipelineLayout layout_;
  UniquePipeline pipeline_;
  uint32_t storage_buffers_ = 0;
  uint32_t push_constant_bytes_ = 0;
};

// Descriptor sets for ComputePipelines; all are freed with the pool. Move-only.
class DescriptorPool {
 public:
  // Room for `max_sets` sets holding `max_storage_buffers` storage buffers in all.
  DescriptorPool(const Context& context, uint32_t max_sets, uint32_t max_storage_buffers);

  // A set for `pipeline` with binding i = buffers[i]; buffers.size() must equal the
  // pipeline's storage buffer count. Throws VulkanError when the pool is exhausted.
  VkDescriptorSet allocate(const ComputePipeline& pipeline, std::span<const BufferBinding> buffers);

 private:
  VkDevice device_ = VK_NULL_HANDLE;
  UniqueDescriptorPool pool_;
};

}  // namespace polytile::gpu
