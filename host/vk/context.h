#pragma once
// The Vulkan instance, device and queue every GPU stage runs on (DESIGN "Shape": a real GPU
// when present, else lavapipe). One Context per program; everything created from it must be
// destroyed before it (declare it first). Not thread-safe: use a Context from one thread.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <vulkan/vulkan.h>

#include "vk/check.h"
#include "vk/handle.h"

namespace polytile::gpu {

class ComputePipeline;

struct ContextOptions {
  std::string device{};     // substring of the device name (case-insensitive); empty = best
  bool validation = false;  // Khronos validation layer; also forced on by POLYTILE_VALIDATION=1
  // A submitAndWait that takes longer throws instead of hanging on a lost or stuck device.
  std::chrono::seconds submit_timeout{300};
  // For presenting to a window (the viewer): more instance and device extensions, and a test
  // the queue family must pass as well (e.g. glfwGetPhysicalDevicePresentationSupport). A
  // device without the extensions or such a queue is not usable.
  std::vector<std::string> instance_extensions{};
  std::vector<std::string> device_extensions{};
  std::function<bool(VkInstance, VkPhysicalDevice, uint32_t queue_family)> queue_filter{};
};

// Names of the Vulkan devices the loader reports (empty when there is no Vulkan at all).
std::vector<std::string> listDeviceNames();

class Context {
 public:
  // Picks a device (discrete > integrated > virtual GPU > CPU, or by options.device) that has
  // Vulkan 1.2, shaderInt64 and a compute queue. Throws polytile::Error when there is no
  // Vulkan device, when options.device matches none (listing the names), when no device
  // meets the requirements (saying why), or when validation is requested but the layer is
  // not installed.
  explicit Context(const ContextOptions& options = {});
  // Waits for the device, saves the pipeline cache (failures ignored), destroys everything.
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;

  // Raw handles, owned by the Context; the queue is the one compute (and, when the device
  // has one, graphics) queue all submissions go to.
  VkInstance instance() const { return instance_.get(); }
  VkPhysicalDevice physicalDevice() const { return physical_device_; }
  VkDevice device() const { return device_.get(); }
  VkQueue queue() const { return queue_; }
  uint32_t queueFamily() const { return queue_family_; }
  VkPipelineCache pipelineCache() const { return pipeline_cache_.get(); }

  // The chosen device's properties (name, type, API version, pipelineCacheUUID).
  const VkPhysicalDeviceProperties& properties() const { return properties_; }
  // maxStorageBufferRange, maxComputeWorkGroupCount, maxImageArrayLayers, ...
  const VkPhysicalDeviceLimits& limits() const { return properties_.limits; }
  // Largest single VkDeviceMemory allocation (Vulkan 1.1 maintenance3).
  VkDeviceSize maxAllocationSize() const { return max_allocation_size_; }
  std::string_view deviceName() const { return properties_.deviceName; }  // "llvmpipe (...)"

  // Whether the Khronos validation layer (with synchronization validation) is on.
  bool validationEnabled() const { return validation_; }
  // Validation messages of ERROR / WARNING severity so far (each is also printed to stderr).
  uint64_t validationErrorCount() const { return messages_.errors.load(); }
  uint64_t validationWarningCount() const { return messages_.warnings.load(); }

  // Where the pipeline cache is stored (empty when no cache directory is known), and how
  // many bytes were loaded from it at start (0: none, or ignored as corrupt / another device).
  const std::filesystem::path& pipelineCachePath() const { return pipeline_cache_path_; }
  size_t pipelineCacheLoadedBytes() const { return pipeline_cache_loaded_bytes_; }
  // Writes the pipeline cache now (atomically); returns false when it could not be written.
  bool savePipelineCache() const;

  // Index of a memory type allowed by `type_bits` that has all of `required` flags,
  // preferring one that also has `preferred`. Throws polytile::Error when none has `required`.
  uint32_t findMemoryType(uint32_t type_bits, VkMemoryPropertyFlags required,
                          VkMemoryPropertyFlags preferred = 0) const;

  // Records commands with `record` into a fresh command buffer, submits it and waits. Throws
  // VulkanError (VK_ERROR_DEVICE_LOST explained) or polytile::Error after submit_timeout.
  void submitAndWait(const std::function<void(VkCommandBuffer)>& record);

  // The compute pipeline for embedded shader `shader_id`, built on first use and kept for
  // the Context's lifetime (lavapipe compiles SPIR-V with LLVM at creation: hundreds of ms).
  // See ComputePipeline for the layout parameters.
  const ComputePipeline& computePipeline(std::string_view shader_id, uint32_t storage_buffers,
                                         uint32_t push_constant_bytes);

 private:
  struct MessageCounts {
    std::atomic<uint64_t> errors{0};
    std::atomic<uint64_t> warnings{0};
  };
  class DebugMessenger {
   public:
    DebugMessenger() = default;
    DebugMessenger(VkInstance instance, const VkDebugUtilsMessengerCreateInfoEXT& info);
    DebugMessenger(DebugMessenger&& other) noexcept;
    DebugMessenger& operator=(DebugMessenger&& other) noexcept;
    ~DebugMessenger();

   private:
    VkInstance instance_ = VK_NULL_HANDLE;
    VkDebugUtilsMessengerEXT messenger_ = VK_NULL_HANDLE;
    PFN_vkDestroyDebugUtilsMessengerEXT destroy_ = nullptr;
  };

  static VKAPI_ATTR VkBool32 VKAPI_CALL onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                  VkDebugUtilsMessageTypeFlagsEXT types,
                                                  const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                  void* user_data);
  void createPipelineCache();

  // Declaration order is destruction order reversed: the counts outlive the instance (the
  // layer reports during vkDestroyInstance), the device outlives everything made from it.
  MessageCounts messages_;
  bool validation_ = false;
  std::chrono::seconds submit_timeout_{300};
  UniqueInstance instance_;
  DebugMessenger messenger_;
  VkPhysicalDevice physical_device_ = VK_NULL_HANDLE;
  VkPhysicalDeviceProperties properties_{};
  VkPhysicalDeviceMemoryProperties memory_properties_{};
  VkDeviceSize max_allocation_size_ = 0;
  uint32_t queue_family_ = 0;
  UniqueDevice device_;
  VkQueue queue_ = VK_NULL_HANDLE;
  UniqueCommandPool command_pool_;
  UniquePipelineCache pipeline_cache_;
  std::filesystem::path pipeline_cache_path_;
  size_t pipeline_cache_loaded_bytes_ = 0;
  std::map<std::string, std::unique_ptr<ComputePipeline>, std::less<>> pipelines_;
};

}  // namespace polytile::gpu
