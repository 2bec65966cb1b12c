#pragma once
// GPU time of a span of recorded commands: two timestamps around it (where the queue has
// them), read back after the submission completed.
#include <optional>

#include <vulkan/vulkan.h>

#include "vk/handle.h"

namespace polytile::gpu {

class Context;

using UniqueTimestampPool = DeviceHandle<VkQueryPool, vkDestroyQueryPool>;

class GpuTimer {
 public:
  // No timestamps (valid() false) when the context's queue has no valid timestamp bits.
  explicit GpuTimer(const Context& context);
  bool valid() const { return bool(pool_); }
  // Record before and after the commands to time (no-ops without timestamps).
  void begin(VkCommandBuffer command_buffer) const;
  void end(VkCommandBuffer command_buffer) const;
  // Milliseconds between the last begin and end (waits for them); nullopt without timestamps.
  std::optional<double> milliseconds() const;

 private:
  VkDevice device_ = VK_NULL_HANDLE;
  uint32_t valid_bits_ = 0;
  double period_ns_ = 0.0;
  UniqueTimestampPool pool_;
};

}  // namespace polytile::gpu
