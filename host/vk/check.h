#pragma once
// VK_CHECK: the one way Vulkan results are checked. It throws in every build type (release
// builds that check nothing turn a driver error into a crash far from its cause).
#include <string>

#include <vulkan/vulkan.h>

#include "core/error.h"

namespace polytile {

// A Vulkan call failed. what() names the call text, file:line and the VkResult
// ("vkAllocateMemory(...) failed at buffer.cpp:42: VK_ERROR_OUT_OF_DEVICE_MEMORY").
class VulkanError : public Error {
 public:
  VulkanError(VkResult result, const std::string& message) : Error(message), result_(result) {}
  VkResult result() const { return result_; }

 private:
  VkResult result_;
};

namespace gpu {

// "VK_ERROR_DEVICE_LOST" etc.; "VkResult(<n>)" for values the headers do not know.
std::string resultName(VkResult result);

// Throws VulkanError for `result` from `call` at file:line. VK_ERROR_DEVICE_LOST gets an
// explanation the user can act on. Used by VK_CHECK; call it directly for results that are
// not plain success/failure (VK_TIMEOUT, VK_INCOMPLETE).
[[noreturn]] void throwVulkanError(VkResult result, const char* call, const char* file, int line);

}  // namespace gpu
}  // namespace polytile

// Evaluates `expr` (a VkResult) once; anything but VK_SUCCESS throws polytile::VulkanError.
#define VK_CHECK(expr)                                                                        \
  do {                                                                                        \
    const VkResult polytile_vk_check_result = (expr);                                         \
    if (polytile_vk_check_result != VK_SUCCESS)                                               \
      ::polytile::gpu::throwVulkanError(polytile_vk_check_result, #expr, __FILE__, __LINE__); \
  } while (false)
