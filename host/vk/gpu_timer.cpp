#include "vk/gpu_timer.h"

#include <vector>

#include "vk/check.h"
#include "vk/context.h"

namespace polytile::gpu {

GpuTimer::GpuTimer(const Context& context) : device_(context.device()) {
  uint32_t count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(context.physicalDevice(), &count, nullptr);
  std::vector<VkQueueFamilyProperties> families(count);
  vkGetPhysicalDeviceQueueFamilyProperties(context.physicalDevice(), &count, families.data());
  period_ns_ = context.limits().timestampPeriod;
  valid_bits_ = period_ns_ > 0 ? families.at(context.queueFamily()).timestampValidBits : 0;
  if (valid_bits_ == 0) return;
  auto info = makeInfo<VkQueryPoolCreateInfo>(VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO);
  info.queryType = VK_QUERY_TYPE_TIMESTAMP;
  info.queryCount = 2;
  VkQueryPool pool = VK_NULL_HANDLE;
  VK_CHECK(vkCreateQueryPool(device_, &info, nullptr, &pool));
  pool_ = UniqueTimestampPool(device_, pool);
}

void GpuTimer::begin(VkCommandBuffer command_buffer) const {
  if (!pool_) return;
  vkCmdResetQueryPool(command_buffer, pool_.get(), 0, 2);
  vkCmdWriteTimestamp(command_buffer, VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, pool_.get(), 0);
}

void GpuTimer::end(VkCommandBuffer command_buffer) const {
  if (pool_)
    vkCmdWriteTimestamp(command_buffer, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool_.get(), 1);
}

std::optional<double> GpuTimer::milliseconds() const {
  if (!pool_) return std::nullopt;
  uint64_t stamps[2] = {0, 0};
  VK_CHECK(vkGetQueryPoolResults(device_, pool_.get(), 0, 2, sizeof(stamps), stamps,
                                 sizeof(uint64_t),
                                 VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT));
  const uint64_t mask = valid_bits_ >= 64 ? ~0ull : (1ull << valid_bits_) - 1;
  const uint64_t ticks = (stamps[1] - stamps[0]) & mask;  // wraps within the valid bits
  return double(ticks) * period_ns_ * 1e-6;
}

}  // namespace polytile::gpu
