#pragma once
// The viewer's window and swapchain: a GLFW window without a client API, its Vulkan surface,
// and a swapchain recreated on resize. Everything here runs on the main thread (GLFW's rule).
#include <cstdint>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "render/render_vk.h"
#include "vk/handle.h"

struct GLFWwindow;

namespace polytile {

namespace gpu {
class Context;
struct ContextOptions;
}  // namespace gpu

// Initializes GLFW for Vulkan and fills `options` with what presenting needs (the surface's
// instance extensions, VK_KHR_swapchain, a queue family that can present). Throws
// polytile::Error when there is no display or no Vulkan presentation.
void initWindowSystem(gpu::ContextOptions& options);
void terminateWindowSystem();

class Window {
 public:
  // A window of width x height framebuffer pixels (when the window system allows it).
  Window(int width, int height, const std::string& title);
  ~Window();
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;

  GLFWwindow* handle() const { return window_; }
  bool shouldClose() const;
  // Framebuffer size in pixels: 0 x 0 while minimized.
  VkExtent2D framebufferSize() const;
  void setTitle(const std::string& title);

 private:
  GLFWwindow* window_ = nullptr;
};

class Swapchain {
 public:
  // Creates the window's surface on the context's instance and a swapchain at the window's
  // framebuffer size. vsync off picks an immediate or mailbox present mode when there is one.
  Swapchain(gpu::Context& context, const Window& window, bool vsync);
  ~Swapchain();
  Swapchain(const Swapchain&) = delete;
  Swapchain& operator=(const Swapchain&) = delete;

  // Rebuilds the swapchain at the window's current size (waits for the device first).
  // Returns false while the window is minimized (no swapchain then).
  bool recreate();
  bool valid() const { return swapchain_ != VK_NULL_HANDLE; }

  VkSwapchainKHR handle() const { return swapchain_; }
  VkFormat format() const { return format_; }
  VkExtent2D extent() const { return extent_; }
  uint32_t minImageCount() const { return min_image_count_; }
  uint32_t imageCount() const { return uint32_t(images_.size()); }
  VkImage image(uint32_t index) const { return images_[index]; }
  VkImageView view(uint32_t index) const { return views_[index].get(); }
  // Whether the bytes of an image are B, G, R, A (else R, G, B, A).
  bool bgra() const;

 private:
  void create();
  void destroy();

  gpu::Context& context_;
  const Window& window_;
  bool vsync_ = true;
  VkSurfaceKHR surface_ = VK_NULL_HANDLE;
  VkSwapchainKHR swapchain_ = VK_NULL_HANDLE;
  VkFormat format_ = VK_FORMAT_UNDEFINED;
  VkExtent2D extent_{0, 0};
  uint32_t min_image_count_ = 2;
  std::vector<VkImage> images_;
  std::vector<gpu::UniqueImageView> views_;
};

}  // namespace polytile
