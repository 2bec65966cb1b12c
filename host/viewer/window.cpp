#include "viewer/window.h"

#include <algorithm>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include "core/error.h"
#include "vk/check.h"
#include "vk/context.h"

namespace polytile {

namespace {
std::string glfwProblem() {
  const char* description = nullptr;
  glfwGetError(&description);
  return description ? description : "no reason given";
}
}  // namespace

void initWindowSystem(gpu::ContextOptions& options) {
  if (!glfwInit())
    throw Error("cannot open a window (" + glfwProblem() +
                "); is DISPLAY set? For headless images use 'polytile render'");
  if (!glfwVulkanSupported()) {
    glfwTerminate();
    throw Error("the window system has no Vulkan presentation (GLFW found no Vulkan loader)");
  }
  uint32_t count = 0;
  const char** names = glfwGetRequiredInstanceExtensions(&count);
  for (uint32_t i = 0; i < count; ++i) options.instance_extensions.emplace_back(names[i]);
  options.device_extensions.emplace_back(VK_KHR_SWAPCHAIN_EXTENSION_NAME);
  options.queue_filter = [](VkInstance instance, VkPhysicalDevice device, uint32_t family) {
    return glfwGetPhysicalDevicePresentationSupport(instance, device, family) == GLFW_TRUE;
  };
}

void terminateWindowSystem() {
  glfwTerminate();
}

Window::Window(int width, int height, const std::string& title) {
  glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
  glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
  window_ = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
  if (!window_) throw Error("cannot create a window: " + glfwProblem());
}

Window::~Window() {
  if (window_) glfwDestroyWindow(window_);
}

bool Window::shouldClose() const {
  return glfwWindowShouldClose(window_) == GLFW_TRUE;
}

VkExtent2D Window::framebufferSize() const {
  int width = 0, height = 0;
  glfwGetFramebufferSize(window_, &width, &height);
  return {uint32_t(std::max(width, 0)), uint32_t(std::max(height, 0))};
}

void Window::setTitle(const std::string& title) {
  glfwSetWindowTitle(window_, title.c_str());
}

Swapchain::Swapchain(gpu::Context& context, const Window& window, bool vsync)
    : context_(context), window_(window), vsync_(vsync) {
  VK_CHECK(glfwCreateWindowSurface(context.instance(), window.handle(), nullptr, &surface_));
  VkBool32 supported = VK_FALSE;
  VK_CHECK(vkGetPhysicalDeviceSurfaceSupportKHR(context.physicalDevice(), context.queueFamily(),
                                                surface_, &supported));
  if (!supported) {
    vkDestroySurfaceKHR(context.instance(), surface_, nullptr);
    throw Error("the Vulkan device's queue cannot present to this window");
  }
  recreate();
}

Swapchain::~Swapchain() {
  destroy();
  vkDestroySurfaceKHR(context_.instance(), surface_, nullptr);
}

bool Swapchain::bgra() const {
  return format_ == VK_FORMAT_B8G8R8A8_SRGB || format_ == VK_FORMAT_B8G8R8A8_UNORM;
}

void Swapchain::destroy() {
  views_.clear();
  images_.clear();
  if (swapchain_ != VK_NULL_HANDLE) vkDestroySwapchainKHR(context_.device(), swapchain_, nullptr);
  swapchain_ = VK_NULL_HANDLE;
}

bool Swapchain::recreate() {
  VK_CHECK(vkDeviceWaitIdle(context_.device()));
  const VkExtent2D size = window_.framebufferSize();
  if (size.width == 0 || size.height == 0) {
    destroy();
    return false;
  }
  create();
  return true;
}

void Swapchain::create() {
  const VkPhysicalDevice physical = context_.physicalDevice();
  VkSurfaceCapabilitiesKHR capabilities{};
  VK_CHECK(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(physical, surface_, &capabilities));
  // The scene is blitted in and screenshots are copied out.
  constexpr VkImageUsageFlags kUsage = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT |
                                       VK_IMAGE_USAGE_TRANSFER_DST_BIT |
                                       VK_IMAGE_USAGE_TRANSFER_SRC_BIT;
  if ((capabilities.supportedUsageFlags & kUsage) != kUsage)
    throw Error("the window's swapchain images cannot be copied to and from (transfer usage)");

  uint32_t count = 0;
  VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(physical, surface_, &count, nullptr));
  std::vector<VkSurfaceFormatKHR> formats(count);
  VK_CHECK(vkGetPhysicalDeviceSurfaceFormatsKHR(physical, surface_, &count, formats.data()));
  if (formats.empty()) throw Error("the window's surface offers no image format");
  // An sRGB format: the renderer's image is sRGB-encoded, and a blit between sRGB formats
  // keeps the bytes, so the window shows what 'polytile render' writes.
  VkSurfaceFormatKHR chosen = formats[0];
  for (const VkSurfaceFormatKHR& format : formats)
    if ((format.format == VK_FORMAT_B8G8R8A8_SRGB || format.format == VK_FORMAT_R8G8B8A8_SRGB) &&
        format.colorSpace == VK_COLOR_SPACE_SRGB_NONLINEAR_KHR) {
      chosen = format;
      break;
    }

  VK_CHECK(vkGetPhysicalDeviceSurfacePresentModesKHR(physical, surface_, &count, nullptr));
  std::vector<VkPresentModeKHR> modes(count);
  VK_CHECK(vkGetPhysicalDeviceSurfacePresentModesKHR(physical, surface_, &count, modes.data()));
  VkPresentModeKHR mode = VK_PRESENT_MODE_FIFO_KHR;  // always supported
  if (!vsync_)
    for (VkPresentModeKHR wanted : {VK_PRESENT_MODE_IMMEDIATE_KHR, VK_PRESENT_MODE_MAILBOX_KHR})
      if (mode == VK_PRESENT_MODE_FIFO_KHR &&
          std::find(modes.begin(), modes.end(), wanted) != modes.end())
        mode = wanted;

  VkExtent2D extent = capabilities.currentExtent;
  if (extent.width == UINT32_MAX) {  // the surface takes the swapchain's size
    const VkExtent2D size = window_.framebufferSize();
    extent.width = std::clamp(size.width, capabilities.minImageExtent.width,
                              capabilities.maxImageExtent.width);
    extent.height = std::clamp(size.height, capabilities.minImageExtent.height,
                               capabilities.maxImageExtent.height);
  }
  uint32_t image_count = std::max(capabilities.minImageCount + 1, 2u);
  if (capabilities.maxImageCount > 0)
    image_count = std::min(image_count, capabilities.maxImageCount);

  auto info = gpu::makeInfo<VkSwapchainCreateInfoKHR>(VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR);
  info.surface = surface_;
  info.minImageCount = image_count;
  info.imageFormat = chosen.format;
  info.imageColorSpace = chosen.colorSpace;
  info.imageExtent = extent;
  info.imageArrayLayers = 1;
  info.imageUsage = kUsage;
  info.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
  info.preTransform = capabilities.currentTransform;
  info.compositeAlpha = (capabilities.supportedCompositeAlpha & VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR)
                            ? VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR
                            : VkCompositeAlphaFlagBitsKHR(capabilities.supportedCompositeAlpha &
                                                          -capabilities.supportedCompositeAlpha);
  info.presentMode = mode;
  info.clipped = VK_TRUE;
  info.oldSwapchain = swapchain_;
  VkSwapchainKHR swapchain = VK_NULL_HANDLE;
  VK_CHECK(vkCreateSwapchainKHR(context_.device(), &info, nullptr, &swapchain));
  destroy();  // the old one (retired by oldSwapchain, idle after recreate's wait)
  swapchain_ = swapchain;
  format_ = chosen.format;
  extent_ = extent;
  min_image_count_ = image_count;

  VK_CHECK(vkGetSwapchainImagesKHR(context_.device(), swapchain_, &count, nullptr));
  images_.resize(count);
  VK_CHECK(vkGetSwapchainImagesKHR(context_.device(), swapchain_, &count, images_.data()));
  for (VkImage image : images_) {
    auto view_info = gpu::makeInfo<VkImageViewCreateInfo>(VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO);
    view_info.image = image;
    view_info.viewType = VK_IMAGE_VIEW_TYPE_2D;
    view_info.format = format_;
    view_info.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    VkImageView view = VK_NULL_HANDLE;
    VK_CHECK(vkCreateImageView(context_.device(), &view_info, nullptr, &view));
    views_.emplace_back(context_.device(), view);
  }
}

}  // namespace polytile
