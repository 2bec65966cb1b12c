#include "vk/check.h"

#include <filesystem>

#include <vulkan/vk_enum_string_helper.h>

namespace polytile::gpu {

std::string resultName(VkResult result) {
  const std::string name = string_VkResult(result);
  // string_VkResult answers "Unhandled VkResult" for values newer than the headers.
  if (name.rfind("VK_", 0) == 0) return name;
  return "VkResult(" + std::to_string(int(result)) + ")";
}

void throwVulkanError(VkResult result, const char* call, const char* file, int line) {
  std::string message = std::string(call) + " failed at " +
                        std::filesystem::path(file).filename().string() + ":" +
                        std::to_string(line) + ": " + resultName(result);
  if (result == VK_ERROR_DEVICE_LOST)
    message +=
        " (the GPU driver reset or crashed; results are lost — rerun, or pick another "
        "device with --device)";
  throw VulkanError(result, message);
}

}  // namespace polytile::gpu
