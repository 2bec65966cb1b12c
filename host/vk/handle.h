#pragma once
// Single-owner RAII for Vulkan handles: move-only, destroyed exactly once.
//
// Why not Vulkan-Hpp's vk::raii: vulkan_raii.hpp pulls in ~240k lines of headers, 7 s and
// 400 MB of compiler memory per translation unit here (vulkan.h: 0.2 s), on a 2-core machine
// where every GPU file would pay it. polytile uses a few dozen entry points; a 60-line
// template over the C API keeps the code as readable and the build fast. Objects are
// destroyed in reverse declaration order, so declare the Context first.
#include <utility>

#include <vulkan/vulkan.h>

namespace polytile::gpu {

// A zeroed Vulkan structure with its sType set (aggregate braces would trip
// -Wmissing-field-initializers for every field left out).
template <typename Info>
Info makeInfo(VkStructureType type) {
  Info info{};
  info.sType = type;
  return info;
}

// A handle created from a VkDevice and destroyed with kDestroy(device, handle, nullptr).
template <typename Handle, void (*kDestroy)(VkDevice, Handle, const VkAllocationCallbacks*)>
class DeviceHandle {
 public:
  DeviceHandle() = default;
  // Takes ownership of `handle` (may be VK_NULL_HANDLE).
  DeviceHandle(VkDevice device, Handle handle) : device_(device), handle_(handle) {}
  DeviceHandle(DeviceHandle&& other) noexcept
      : device_(other.device_), handle_(std::exchange(other.handle_, VK_NULL_HANDLE)) {}
  DeviceHandle& operator=(DeviceHandle&& other) noexcept {
    if (this != &other) {
      reset();
      device_ = other.device_;
      handle_ = std::exchange(other.handle_, VK_NULL_HANDLE);
    }
    return *this;
  }
  DeviceHandle(const DeviceHandle&) = delete;
  DeviceHandle& operator=(const DeviceHandle&) = delete;
  ~DeviceHandle() { reset(); }

  // Destroys the handle now (no-op when empty).
  void reset() {
    if (handle_ != VK_NULL_HANDLE) kDestroy(device_, handle_, nullptr);
    handle_ = VK_NULL_HANDLE;
  }
  // Gives up ownership without destroying (for handles the GPU may still use after a timeout).
  Handle release() { return std::exchange(handle_, VK_NULL_HANDLE); }
  Handle get() const { return handle_; }
  explicit operator bool() const { return handle_ != VK_NULL_HANDLE; }

 private:
  VkDevice device_ = VK_NULL_HANDLE;
  Handle handle_ = VK_NULL_HANDLE;
};

// A root handle (VkInstance, VkDevice) destroyed with kDestroy(handle, nullptr).
template <typename Handle, void (*kDestroy)(Handle, const VkAllocationCallbacks*)>
class RootHandle {
 public:
  RootHandle() = default;
  explicit RootHandle(Handle handle) : handle_(handle) {}
  RootHandle(RootHandle&& other) noexcept : handle_(std::exchange(other.handle_, VK_NULL_HANDLE)) {}
  RootHandle& operator=(RootHandle&& other) noexcept {
    if (this != &other) {
      reset();
      handle_ = std::exchange(other.handle_, VK_NULL_HANDLE);
    }
    return *this;
  }
  RootHandle(const RootHandle&) = delete;
  RootHandle& operator=(const RootHandle&) = delete;
  ~RootHandle() { reset(); }

  void reset() {
    if (handle_ != VK_NULL_HANDLE) kDestroy(handle_, nullptr);
    handle_ = VK_NULL_HANDLE;
  }
  Handle get() const { return handle_; }
  explicit operator bool() const { return handle_ != VK_NULL_HANDLE; }

 private:
  Handle handle_ = VK_NULL_HANDLE;
};

using UniqueInstance = RootHandle<VkInstance, vkDestroyInstance>;
using UniqueDevice = RootHandle<VkDevice, vkDestroyDevice>;
using UniqueBuffer = DeviceHandle<VkBuffer, vkDestroyBuffer>;
using UniqueBufferView = DeviceHandle<VkBufferView, vkDestroyBufferView>;
using UniqueMemory = DeviceHandle<VkDeviceMemory, vkFreeMemory>;
using UniqueFence = DeviceHandle<VkFence, vkDestroyFence>;
using UniqueCommandPool = DeviceHandle<VkCommandPool, vkDestroyCommandPool>;
using UniquePipelineCache = DeviceHandle<VkPipelineCache, vkDestroyPipelineCache>;
using UniqueShaderModule = DeviceHandle<VkShaderModule, vkDestroyShaderModule>;
using UniqueDescriptorSetLayout = DeviceHandle<VkDescriptorSetLayout, vkDestroyDescriptorSetLayout>;
using UniqueDescriptorPool = DeviceHandle<VkDescriptorPool, vkDestroyDescriptorPool>;
using UniquePipelineLayout = DeviceHandle<VkPipelineLayout, vkDestroyPipelineLayout>;
using UniquePipeline = DeviceHandle<VkPipeline, vkDestroyPipeline>;

}  // namespace polytile::gpu
