#include "vk/buffer.h"

#include <cassert>
#include <cstring>

namespace polytile::gpu {

Buffer::Buffer(const Context& context, VkDeviceSize size, MemoryDomain domain,
               VkBufferUsageFlags usage)
    : size_(size), domain_(domain) {
  assert(size > 0);
  if (size > context.maxAllocationSize())
    throw Error("a " + std::to_string(size) + "-byte buffer exceeds the largest allocation of " +
                std::string(context.deviceName()) + " (" +
                std::to_string(context.maxAllocationSize()) + " bytes)");
  const VkDevice device = context.device();
  auto buffer_info = makeInfo<VkBufferCreateInfo>(VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO);
  buffer_info.size = size;
  buffer_info.usage = usage;
  buffer_info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  VkBuffer buffer = VK_NULL_HANDLE;
  VK_CHECK(vkCreateBuffer(device, &buffer_info, nullptr, &buffer));
  buffer_ = UniqueBuffer(device, buffer);

  VkMemoryRequirements requirements;
  vkGetBufferMemoryRequirements(device, buffer, &requirements);
  VkMemoryPropertyFlags required = 0, preferred = 0;
  switch (domain) {
    case MemoryDomain::Device:
      preferred = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
      break;
    case MemoryDomain::Upload:
      required = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
      break;
    case MemoryDomain::Readback:
      required = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
      preferred = VK_MEMORY_PROPERTY_HOST_CACHED_BIT;  // CPU reads of uncached memory crawl
      break;
  }
  auto allocate = makeInfo<VkMemoryAllocateInfo>(VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO);
  allocate.allocationSize = requirements.size;
  allocate.memoryTypeIndex =
      context.findMemoryType(requirements.memoryTypeBits, required, preferred);
  VkDeviceMemory memory = VK_NULL_HANDLE;
  VK_CHECK(vkAllocateMemory(device, &allocate, nullptr, &memory));
  memory_ = UniqueMemory(device, memory);
  VK_CHECK(vkBindBufferMemory(device, buffer, memory, 0));
  if (domain != MemoryDomain::Device) {
    void* mapped = nullptr;
    // Unmapped implicitly when the memory is freed.
    VK_CHECK(vkMapMemory(device, memory, 0, VK_WHOLE_SIZE, 0, &mapped));
    mapped_ = static_cast<std::byte*>(mapped);
  }
}

Buffer uploadBuffer(Context& context, std::span<const std::byte> bytes, VkBufferUsageFlags usage) {
  Buffer staging(context, bytes.size(), MemoryDomain::Upload, VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
  std::memcpy(staging.mapped(), bytes.data(), bytes.size());
  Buffer device_buffer(context, bytes.size(), MemoryDomain::Device,
                       usage | VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  context.submitAndWait([&](VkCommandBuffer command_buffer) {
    const VkBufferCopy region{0, 0, bytes.size()};
    vkCmdCopyBuffer(command_buffer, staging.get(), device_buffer.get(), 1, &region);
    // The host write to `staging` is made visible by the submission itself; later users of
    // the buffer are ordered by the fence wait and their own submissions.
  });
  return device_buffer;
}

void readBuffer(Context& context, const Buffer& source, VkDeviceSize offset,
                std::span<std::byte> out) {
  assert(offset + out.size() <= source.size());
  if (out.empty()) return;
  if (source.mapped()) {
    std::memcpy(out.data(), source.mapped() + offset, out.size());
    return;
  }
  Buffer readback(context, out.size(), MemoryDomain::Readback, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  context.submitAndWait([&](VkCommandBuffer command_buffer) {
    // Earlier submissions' writes to `source` are complete (submitAndWait waited) but not
    // necessarily visible to transfers: make them so, then make the copy visible to the host.
    memoryBarrier(command_buffer, VK_PIPELINE_STAGE_ALL_COMMANDS_BIT, VK_ACCESS_MEMORY_WRITE_BIT,
                  VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
    const VkBufferCopy region{offset, 0, out.size()};
    vkCmdCopyBuffer(command_buffer, source.get(), readback.get(), 1, &region);
    memoryBarrier(command_buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                  VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
  });
  std::memcpy(out.data(), readback.mapped(), out.size());
}

void memoryBarrier(VkCommandBuffer command_buffer, VkPipelineStageFlags src_stage,
                   VkAccessFlags src_access, VkPipelineStageFlags dst_stage,
                   VkAccessFlags dst_access) {
  auto barrier = makeInfo<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
  barrier.srcAccessMask = src_access;
  barrier.dstAccessMask = dst_access;
  vkCmdPipelineBarrier(command_buffer, src_stage, dst_stage, 0, 1, &barrier, 0, nullptr, 0,
                       nullptr);
}

}  // namespace polytile::gpu
