#pragma once
// Buffers by intent (Device, Upload, Readback) and the few transfers the stages need.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include <vulkan/vulkan.h>

#include "vk/context.h"
#include "vk/handle.h"

namespace polytile::gpu {

enum class MemoryDomain {
  Device,    // GPU-local; reached through transfers
  Upload,    // host-visible, coherent, mapped: CPU writes, GPU reads
  Readback,  // host-visible, coherent (cached when possible), mapped: GPU writes, CPU reads
};

inline constexpr VkBufferUsageFlags kDefaultBufferUsage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT |
                                                          VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
                                                          VK_BUFFER_USAGE_TRANSFER_DST_BIT;

// A VkBuffer with its own VkDeviceMemory. Move-only; must not outlive its Context.
class Buffer {
 public:
  Buffer() = default;
  // `size` > 0 bytes. Throws polytile::Error when size exceeds the device's largest
  // allocation, VulkanError (VK_ERROR_OUT_OF_DEVICE_MEMORY, ...) when allocation fails.
  Buffer(const Context& context, VkDeviceSize size, MemoryDomain domain,
         VkBufferUsageFlags usage = kDefaultBufferUsage);

  VkBuffer get() const { return buffer_.get(); }
  VkDeviceSize size() const { return size_; }
  MemoryDomain domain() const { return domain_; }
  // Persistently mapped bytes for Upload and Readback buffers; nullptr for Device.
  std::byte* mapped() const { return mapped_; }

 private:
  UniqueMemory memory_;  // declared first: the buffer is destroyed before its memory
  UniqueBuffer buffer_;
  VkDeviceSize size_ = 0;
  MemoryDomain domain_ = MemoryDomain::Device;
  std::byte* mapped_ = nullptr;
};

// A new Device buffer holding `bytes` (non-empty), filled through a staging buffer; waits.
Buffer uploadBuffer(Context& context, std::span<const std::byte> bytes,
                    VkBufferUsageFlags usage = kDefaultBufferUsage);
template <typename T>
Buffer uploadBuffer(Context& context, std::span<const T> values,
                    VkBufferUsageFlags usage = kDefaultBufferUsage) {
  return uploadBuffer(context, std::as_bytes(values), usage);
}

// Copies out.size() bytes from `source` at `offset` into `out`, through a Readback buffer
// unless `source` is mapped; waits.
void readBuffer(Context& context, const Buffer& source, VkDeviceSize offset,
                std::span<std::byte> out);
template <typename T>
std::vector<T> readBuffer(Context& context, const Buffer& source) {
  std::vector<T> values(size_t(source.size() / sizeof(T)));
  readBuffer(context, source, 0, std::as_writable_bytes(std::span(values)));
  return values;
}

// A global memory barrier: writes by `src_stage` (`src_access`) become visible to
// `dst_stage` (`dst_access`). Buffer-granular barriers buy nothing for these workloads.
void memoryBarrier(VkCommandBuffer command_buffer, VkPipelineStageFlags src_stage,
                   VkAccessFlags src_access, VkPipelineStageFlags dst_stage,
                   VkAccessFlags dst_access);

}  // namespace polytile::gpu
