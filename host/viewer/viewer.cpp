#include "viewer/viewer.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <string_view>

#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <nlohmann/json.hpp>

#if POLYTILE_HAS_IMGUI
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>
#endif

#include "core/atomic_file.h"
#include "core/error.h"
#include "render/render_setup.h"
#include "render/render_vk.h"
#include "viewer/rebuild.h"
#include "viewer/viewer_scene.h"
#include "viewer/window.h"
#include "vk/buffer.h"
#include "vk/check.h"
#include "vk/context.h"

namespace polytile {

namespace fs = std::filesystem;

const char* viewerControls() {
  return "left drag: orbit | right or middle drag: pan | wheel: zoom | F: frame the model\n"
         "1-7: polytile, triplanar, naive, polycube, cells, distortion, borders | L: lighting\n"
         "R: new seed | [ ]: coarser / finer cubes | T: tile size | Q: quilt / graph cut\n"
         "N: next texture in its folder (or drop an image on the window) | P: screenshot\n"
         "H: hide the panel | Esc: quit";
}

void checkViewerScript(const std::vector<std::string>& script);

namespace {

using Clock = std::chrono::steady_clock;

constexpr RenderShader kShaderKeys[] = {
    RenderShader::Polytile, RenderShader::Triplanar,  RenderShader::Naive,  RenderShader::Polycube,
    RenderShader::Cells,    RenderShader::Distortion, RenderShader::Borders};
constexpr int kTileSizes[] = {32, 64, 128};

// The GLFW key of a script token ("R", "[", "3", "esc"); GLFW_KEY_UNKNOWN for anything else.
int scriptKey(const std::string& token) {
  if (token == "esc") return GLFW_KEY_ESCAPE;
  if (token.size() != 1) return GLFW_KEY_UNKNOWN;
  const char c = char(std::toupper(static_cast<unsigned char>(token[0])));
  if (c >= '1' && c <= '7') return GLFW_KEY_1 + (c - '1');
  if (c == '[') return GLFW_KEY_LEFT_BRACKET;
  if (c == ']') return GLFW_KEY_RIGHT_BRACKET;
  if (std::string_view("FLHPRTQN").find(c) != std::string_view::npos) return GLFW_KEY_A + (c - 'A');
  return GLFW_KEY_UNKNOWN;
}

// The size of a "resize:WxH" token, or {0, 0}.
VkExtent2D scriptResize(const std::string& token) {
  unsigned width = 0, height = 0;
  char tail = 0;
  if (token.rfind("resize:", 0) != 0 ||
      std::sscanf(token.c_str() + 7, "%ux%u%c", &width, &height, &tail) != 2 || width == 0 ||
      height == 0 || width > 16384 || height > 16384)
    return {0, 0};
  return {width, height};
}

double median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  return values[values.size() / 2];
}

// What the window's callbacks collect between frames (GLFW calls them from glfwPollEvents).
struct Input {
  double scroll = 0.0;
  std::vector<int> keys;  // pressed this frame
  std::vector<std::string> dropped;
};

void onScroll(GLFWwindow* window, double /*dx*/, double dy) {
#if POLYTILE_HAS_IMGUI
  if (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureMouse) return;
#endif
  static_cast<Input*>(glfwGetWindowUserPointer(window))->scroll += dy;
}

void onKey(GLFWwindow* window, int key, int /*scancode*/, int action, int /*mods*/) {
#if POLYTILE_HAS_IMGUI
  if (ImGui::GetCurrentContext() && ImGui::GetIO().WantCaptureKeyboard) return;
#endif
  if (action == GLFW_PRESS)
    static_cast<Input*>(glfwGetWindowUserPointer(window))->keys.push_back(key);
}

void onDrop(GLFWwindow* window, int count, const char** paths) {
  auto* input = static_cast<Input*>(glfwGetWindowUserPointer(window));
  for (int i = 0; i < count; ++i) input->dropped.emplace_back(paths[i]);
}

// The orbit camera with a pan offset of the framed box.
struct OrbitCamera {
  Camera camera;
  glm::dvec3 pan{0.0};

  RenderOptions apply(RenderOptions options, const Bounds& bounds) const {
    options.camera = camera;
    Bounds moved = bounds;
    moved.min += pan;
    moved.max += pan;
    options.frame_bounds = moved;
    return options;
  }
  double distance(const Bounds& bounds, const RenderOptions& options) const {
    if (camera.distance > 0) return camera.distance;
    const RenderView view = makeRenderView(bounds, apply(options, bounds));
    return glm::length(view.eye - 0.5 * (bounds.min + bounds.max) - pan);
  }
  void orbit(double dx, double dy) {
    camera.yaw_degrees = std::fmod(camera.yaw_degrees - 0.3 * dx, 360.0);
    camera.pitch_degrees = std::clamp(camera.pitch_degrees + 0.3 * dy, -89.0, 89.0);
  }
  void movePan(double dx, double dy, double pixels_per_unit) {
    const double yaw = glm::radians(camera.yaw_degrees), pitch = glm::radians(camera.pitch_degrees);
    const glm::dvec3 to_eye(std::cos(pitch) * std::sin(yaw), std::sin(pitch),
                            std::cos(pitch) * std::cos(yaw));
    const glm::dvec3 right(std::cos(yaw), 0.0, -std::sin(yaw));
    const glm::dvec3 up = glm::cross(to_eye, right);
    pan += (-dx * right + dy * up) / pixels_per_unit;
  }
};

// The per-frame Vulkan objects: one frame in flight (the renderer has one set of targets and
// uniforms), a present semaphore per swapchain image (one may still be waited on by the
// presentation engine while another image is drawn), the overlay pass over the swapchain
// image, and a buffer that screenshots are read back through.
struct FrameObjects {
  VkDevice device = VK_NULL_HANDLE;
  gpu::UniqueCommandPool pool;
  VkCommandBuffer command_buffer = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  VkSemaphore acquired = VK_NULL_HANDLE;
  std::vector<VkSemaphore> presentable;
  gpu::UniqueRenderPass overlay_pass;
  std::vector<gpu::UniqueFramebuffer> framebuffers;
  gpu::Buffer screenshot;

  explicit FrameObjects(gpu::Context& context) : device(context.device()) {
    auto pool_info =
        gpu::makeInfo<VkCommandPoolCreateInfo>(VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO);
    pool_info.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool_info.queueFamilyIndex = context.queueFamily();
    VkCommandPool raw_pool = VK_NULL_HANDLE;
    VK_CHECK(vkCreateCommandPool(device, &pool_info, nullptr, &raw_pool));
    pool = gpu::UniqueCommandPool(device, raw_pool);
    auto allocate =
        gpu::makeInfo<VkCommandBufferAllocateInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO);
    allocate.commandPool = raw_pool;
    allocate.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    allocate.commandBufferCount = 1;
    VK_CHECK(vkAllocateCommandBuffers(device, &allocate, &command_buffer));
    auto fence_info = gpu::makeInfo<VkFenceCreateInfo>(VK_STRUCTURE_TYPE_FENCE_CREATE_INFO);
    fence_info.flags = VK_FENCE_CREATE_SIGNALED_BIT;
    VK_CHECK(vkCreateFence(device, &fence_info, nullptr, &fence));
    acquired = semaphore();
  }
  ~FrameObjects() {
    vkDeviceWaitIdle(device);
    for (VkSemaphore s : presentable) vkDestroySemaphore(device, s, nullptr);
    if (acquired) vkDestroySemaphore(device, acquired, nullptr);
    if (fence) vkDestroyFence(device, fence, nullptr);
  }
  FrameObjects(const FrameObjects&) = delete;
  FrameObjects& operator=(const FrameObjects&) = delete;

  VkSemaphore semaphore() const {
    auto info = gpu::makeInfo<VkSemaphoreCreateInfo>(VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO);
    VkSemaphore made = VK_NULL_HANDLE;
    VK_CHECK(vkCreateSemaphore(device, &info, nullptr, &made));
    return made;
  }

  // The overlay pass loads the blitted scene and leaves the image ready to present.
  void createOverlayPass(VkFormat format) {
    VkAttachmentDescription attachment{};
    attachment.format = format;
    attachment.samples = VK_SAMPLE_COUNT_1_BIT;
    attachment.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;
    attachment.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    attachment.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    attachment.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    attachment.initialLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    attachment.finalLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
    const VkAttachmentReference reference{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.colorAttachmentCount = 1;
    subpass.pColorAttachments = &reference;
    VkSubpassDependency dependencies[2]{};
    // In: the blit's writes before the overlay reads and writes the image.
    dependencies[0].srcSubpass = VK_SUBPASS_EXTERNAL;
    dependencies[0].srcStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
    dependencies[0].srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    dependencies[0].dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    dependencies[0].dstAccessMask =
        VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    // Out: the overlay's writes before a screenshot copy (presentation needs none).
    dependencies[1].srcSubpass = 0;
    dependencies[1].dstSubpass = VK_SUBPASS_EXTERNAL;
    dependencies[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    dependencies[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    dependencies[1].dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
    dependencies[1].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
    auto info = gpu::makeInfo<VkRenderPassCreateInfo>(VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO);
    info.attachmentCount = 1;
    info.pAttachments = &attachment;
    info.subpassCount = 1;
    info.pSubpasses = &subpass;
    info.dependencyCount = 2;
    info.pDependencies = dependencies;
    VkRenderPass pass = VK_NULL_HANDLE;
    VK_CHECK(vkCreateRenderPass(device, &info, nullptr, &pass));
    overlay_pass = gpu::UniqueRenderPass(device, pass);
  }

  void attach(gpu::Context& context, const Swapchain& swapchain) {
    framebuffers.clear();
    for (VkSemaphore s : presentable) vkDestroySemaphore(device, s, nullptr);
    presentable.clear();
    for (uint32_t i = 0; i < swapchain.imageCount(); ++i) {
      const VkImageView view = swapchain.view(i);
      auto info = gpu::makeInfo<VkFramebufferCreateInfo>(VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO);
      info.renderPass = overlay_pass.get();
      info.attachmentCount = 1;
      info.pAttachments = &view;
      info.width = swapchain.extent().width;
      info.height = swapchain.extent().height;
      info.layers = 1;
      VkFramebuffer framebuffer = VK_NULL_HANDLE;
      VK_CHECK(vkCreateFramebuffer(device, &info, nullptr, &framebuffer));
      framebuffers.emplace_back(device, framebuffer);
      presentable.push_back(semaphore());
    }
    screenshot =
        gpu::Buffer(context, VkDeviceSize(swapchain.extent().width) * swapchain.extent().height * 4,
                    gpu::MemoryDomain::Readback, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  }
};

#if POLYTILE_HAS_IMGUI
void checkImguiResult(VkResult result) {
  if (result != VK_SUCCESS)
    gpu::throwVulkanError(result, "Dear ImGui's Vulkan backend", __FILE__, __LINE__);
}

// Dear ImGui's context and its GLFW and Vulkan backends, for one window and render pass.
class Overlay {
 public:
  Overlay(gpu::Context& context, GLFWwindow* window, VkRenderPass pass, const Swapchain& swapchain)
      : device_(context.device()) {
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini in the working directory
    ImGui::StyleColorsDark();
    ImGui_ImplGlfw_InitForVulkan(window, true);  // chains the viewer's own callbacks
    const VkDescriptorPoolSize sizes{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 4};
    auto pool_info =
        gpu::makeInfo<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
    pool_info.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    pool_info.maxSets = 4;
    pool_info.poolSizeCount = 1;
    pool_info.pPoolSizes = &sizes;
    VkDescriptorPool pool = VK_NULL_HANDLE;
    VK_CHECK(vkCreateDescriptorPool(device_, &pool_info, nullptr, &pool));
    pool_ = gpu::UniqueDescriptorPool(device_, pool);
    ImGui_ImplVulkan_InitInfo info{};
    info.Instance = context.instance();
    info.PhysicalDevice = context.physicalDevice();
    info.Device = device_;
    info.QueueFamily = context.queueFamily();
    info.Queue = context.queue();
    info.PipelineCache = context.pipelineCache();
    info.DescriptorPool = pool;
    info.Subpass = 0;
    info.MinImageCount = std::max(swapchain.minImageCount(), 2u);
    info.ImageCount = std::max(swapchain.imageCount(), info.MinImageCount);
    info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
    info.CheckVkResultFn = checkImguiResult;
    ImGui_ImplVulkan_Init(&info, pass);
    context.submitAndWait([](VkCommandBuffer command_buffer) {
      ImGui_ImplVulkan_CreateFontsTexture(command_buffer);
    });
    ImGui_ImplVulkan_DestroyFontUploadObjects();
  }
  ~Overlay() {
    vkDeviceWaitIdle(device_);
    ImGui_ImplVulkan_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
  }
  Overlay(const Overlay&) = delete;
  Overlay& operator=(const Overlay&) = delete;

 private:
  VkDevice device_;
  gpu::UniqueDescriptorPool pool_;
};
#endif

// Image files in `path`'s folder (sorted), for the next-texture key.
std::vector<fs::path> imagesBeside(const fs::path& path) {
  std::vector<fs::path> images;
  std::error_code error;
  for (const fs::directory_entry& entry :
       fs::directory_iterator(path.parent_path().empty() ? "." : path.parent_path(), error)) {
    std::string extension = entry.path().extension().string();
    std::transform(extension.begin(), extension.end(), extension.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (entry.is_regular_file() &&
        (extension == ".png" || extension == ".jpg" || extension == ".jpeg" ||
         extension == ".tga" || extension == ".bmp"))
      images.push_back(entry.path());
  }
  std::sort(images.begin(), images.end());
  return images;
}

class Viewer {
 public:
  Viewer(ViewerInput input, const ViewerOptions& options, gpu::ContextOptions context_options);
  void run();

 private:
  void handleInput();
  bool scriptDone() const;
  void takeRebuild();
  void requestRebuild(RebuildKind kind, BuildOptions options, Image texture,
                      std::string texture_name);
  void loadTexture(const fs::path& path);
  void drawPanel(double fps);
  std::string titleText(double fps) const;
  // Draws and presents one frame; returns false when the swapchain had to be rebuilt instead.
  bool drawFrame(bool capture);
  // Writes the frame drawFrame(true) read back; an empty path picks polytile_N.png.
  void writeScreenshot(const std::string& path);
  void writeStats();
  // The render of the current view at the swapchain's size, and the shader drawn now (the
  // chosen one, or polytile while it cannot be drawn).
  RenderOptions viewOptions() const;
  RenderShader drawnShader() const;

  ViewerOptions options_;
  ViewerInput input_;
  gpu::ContextOptions context_options_;
  std::unique_ptr<gpu::Context> context_;
  BuildOptions build_options_;
  std::string texture_name_;
  std::unique_ptr<ViewerScene> scene_;
  std::unique_ptr<Rebuilder> rebuilder_;
  std::vector<std::pair<std::string, double>> build_timings_;
  double build_ms_ = 0.0;
  std::unique_ptr<Window> window_;
  std::unique_ptr<Swapchain> swapchain_;
  std::unique_ptr<FrameObjects> frame_;
#if POLYTILE_HAS_IMGUI
  std::unique_ptr<Overlay> overlay_;
#endif
  Input input_events_;
  OrbitCamera orbit_;
  RenderShader shader_;
  bool lit_ = true, panel_ = true;
  bool naive_wanted_ = false;
  bool naive_failed_ = false;  // not asked again (a script would wait for it forever)
  std::string status_;
  int screenshots_ = 0;
  size_t script_next_ = 0;
  int presented_ = 0;
  bool screenshot_requested_ = false;
  glm::dvec2 cursor_{0.0};
  // Frame times: wall between presents, the scene pass on the GPU.
  std::vector<double> frame_ms_, gpu_ms_;
  bool frame_pending_ = false;
  Clock::time_point last_present_{};
};

Viewer::Viewer(ViewerInput input, const ViewerOptions& options, gpu::ContextOptions context_options)
    : options_(options),
      input_(std::move(input)),
      context_options_(std::move(context_options)),
      shader_(options.shader),
      lit_(options.lit),
      panel_(options.panel) {
  validateMesh(input_.mesh, "view");
  context_options_.device = options.device;
  context_ = std::make_unique<gpu::Context>(context_options_);

  // The first build runs before the window opens, on this thread's device.
  const auto start = Clock::now();
  PolytileAsset asset;
  Mesh mapped_mesh;  // the mesh the asset maps, made once for the scene and the rebuilder
  if (input_.asset) {
    asset = std::move(*input_.asset);
    mapped_mesh = assetMesh(asset, input_.mesh, "view");
    build_options_ = buildOptionsOf(asset);
  } else {
    build_options_ = input_.build;
    const BuildReport report =
        runBuildPipeline(input_.mesh, input_.texture, build_options_, context_.get());
    asset = makeAsset(input_.mesh, report, build_options_);
    build_timings_ = report.polycube.timings_ms;
    build_timings_.emplace_back("coordinates",
                                report.subdivision_ms + report.coordinates.milliseconds);
    build_timings_.emplace_back("tile_synthesis", report.tile_timings.synthesis_ms);
    mapped_mesh = report.mapped_mesh;
  }
  build_ms_ = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  texture_name_ = fs::path(input_.texture_path).filename().string();
  rebuilder_ = std::make_unique<Rebuilder>(input_.mesh, asset, mapped_mesh);
  scene_ = std::make_unique<ViewerScene>(*context_, input_.mesh, input_.texture, std::move(asset),
                                         &mapped_mesh);
  orbit_.camera = options.camera;

  window_ =
      std::make_unique<Window>(options.width, options.height,
                               options.title.empty() ? "polytile" : "polytile - " + options.title);
  glfwSetWindowUserPointer(window_->handle(), &input_events_);
  glfwSetScrollCallback(window_->handle(), onScroll);
  glfwSetKeyCallback(window_->handle(), onKey);
  glfwSetDropCallback(window_->handle(), onDrop);
  swapchain_ = std::make_unique<Swapchain>(*context_, *window_, options.vsync);
  frame_ = std::make_unique<FrameObjects>(*context_);
  frame_->createOverlayPass(swapchain_->valid() ? swapchain_->format() : VK_FORMAT_B8G8R8A8_SRGB);
  if (swapchain_->valid()) frame_->attach(*context_, *swapchain_);
#if POLYTILE_HAS_IMGUI
  overlay_ = std::make_unique<Overlay>(*context_, window_->handle(), frame_->overlay_pass.get(),
                                       *swapchain_);
#endif
}

void Viewer::requestRebuild(RebuildKind kind, BuildOptions options, Image texture,
                            std::string texture_name) {
  if (texture.rgba.empty()) {
    status_ = "rebuilds need the texture (--texture)";
    return;
  }
  if (!rebuilder_->start({kind, std::move(options), std::move(texture), std::move(texture_name)}))
    status_ = "a rebuild is running; try again when it is done";
  else
    status_.clear();
}

void Viewer::loadTexture(const fs::path& path) {
  try {
    Image texture = loadImage(path);
    input_.texture_path = path.string();
    requestRebuild(RebuildKind::Tiles, build_options_, std::move(texture),
                   path.filename().string());
  } catch (const Error& error) {
    status_ = error.what();
  }
}

void Viewer::takeRebuild() {
  std::optional<RebuildResult> result = rebuilder_->take();
  if (!result) return;
  if (!result->error.empty()) {
    status_ = "rebuild failed: " + result->error;
    naive_failed_ = naive_failed_ || result->request.kind == RebuildKind::Naive;
    return;
  }
  if (result->request.kind == RebuildKind::Naive) {
    scene_->setNaiveAsset(std::move(result->asset), &result->tables);
    return;
  }
  build_options_ = result->request.options;
  texture_name_ = result->request.texture_name;
  build_timings_ = result->timings_ms;
  build_ms_ = result->total_ms;
  scene_->setAsset(std::move(result->asset), result->request.texture, &result->tables,
                   &result->mapped_mesh);
  naive_failed_ = false;  // the next naive tiles are of the new asset
  status_ = "rebuilt in " + std::to_string(int(std::lround(result->total_ms))) + " ms";
}

bool Viewer::scriptDone() const {
  return script_next_ >= options_.script.size();
}

void Viewer::handleInput() {
  GLFWwindow* window = window_->handle();
  // One scripted token per frame, each after the previous one's rebuild has landed.
  if (!scriptDone() && !rebuilder_->busy() && !naive_wanted_) {
    const std::string& token = options_.script[script_next_++];
    const VkExtent2D size = scriptResize(token);
    if (size.width > 0)
      glfwSetWindowSize(window, int(size.width), int(size.height));
    else
      input_events_.keys.push_back(scriptKey(token));
  }
  glm::dvec2 cursor;
  glfwGetCursorPos(window, &cursor.x, &cursor.y);
  const glm::dvec2 delta = cursor - cursor_;
  cursor_ = cursor;
  bool mouse_free = true;
#if POLYTILE_HAS_IMGUI
  mouse_free = !ImGui::GetIO().WantCaptureMouse;
#endif
  const VkExtent2D extent = swapchain_->extent();
  RenderOptions base;
  base.width = int(extent.width);
  base.height = int(extent.height);
  const Bounds bounds = meshBounds(scene_->mesh());
  if (mouse_free && glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS)
    orbit_.orbit(delta.x, delta.y);
  if (mouse_free && (glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS ||
                     glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS)) {
    const double distance = orbit_.distance(bounds, base);
    const double pixels_per_unit =
        double(extent.height) /
        (2.0 * distance * std::tan(glm::radians(orbit_.camera.fov_degrees) / 2.0));
    orbit_.movePan(delta.x, delta.y, pixels_per_unit);
  }
  if (input_events_.scroll != 0.0) {
    orbit_.camera.distance = orbit_.distance(bounds, base) * std::pow(0.9, input_events_.scroll);
    input_events_.scroll = 0.0;
  }
  for (const std::string& path : input_events_.dropped) loadTexture(path);
  input_events_.dropped.clear();

  for (int key : input_events_.keys) {
    if (key >= GLFW_KEY_1 && key < GLFW_KEY_1 + int(std::size(kShaderKeys)))
      shader_ = kShaderKeys[key - GLFW_KEY_1];
    switch (key) {
      case GLFW_KEY_ESCAPE:
        glfwSetWindowShouldClose(window, GLFW_TRUE);
        break;
      case GLFW_KEY_F:
        orbit_.pan = glm::dvec3(0.0);
        orbit_.camera.distance = 0.0;
        break;
      case GLFW_KEY_L:
        lit_ = !lit_;
        break;
      case GLFW_KEY_H:
        panel_ = !panel_;
        break;
      case GLFW_KEY_P:
        screenshot_requested_ = true;
        break;
      case GLFW_KEY_R: {
        BuildOptions options = build_options_;
        ++options.tiles.colouring.seed;
        requestRebuild(RebuildKind::Tiles, options, scene_->texture(), texture_name_);
        break;
      }
      case GLFW_KEY_T: {
        BuildOptions options = build_options_;
        const int* next =
            std::upper_bound(std::begin(kTileSizes), std::end(kTileSizes), options.tiles.tile_size);
        options.tiles.tile_size = next == std::end(kTileSizes) ? kTileSizes[0] : *next;
        requestRebuild(RebuildKind::Tiles, options, scene_->texture(), texture_name_);
        break;
      }
      case GLFW_KEY_Q: {
        BuildOptions options = build_options_;
        options.tiles.synthesis.method = options.tiles.synthesis.method == Synthesis::Quilt
                                             ? Synthesis::GraphCut
                                             : Synthesis::Quilt;
        requestRebuild(RebuildKind::Tiles, options, scene_->texture(), texture_name_);
        break;
      }
      case GLFW_KEY_LEFT_BRACKET:
      case GLFW_KEY_RIGHT_BRACKET: {
        BuildOptions options = build_options_;
        const double factor = key == GLFW_KEY_RIGHT_BRACKET ? 1.25 : 0.8;
        if (options.polycube.grid.cube_size > 0)
          options.polycube.grid.cube_size /= factor;
        else
          options.polycube.grid.resolution =
              std::clamp(int(std::lround(options.polycube.grid.resolution * factor)), 2, 256);
        requestRebuild(RebuildKind::Everything, options, scene_->texture(), texture_name_);
        break;
      }
      case GLFW_KEY_N: {
        if (input_.texture_path.empty()) {
          status_ = "no texture file to step from (--texture)";
          break;
        }
        const std::vector<fs::path> images = imagesBeside(input_.texture_path);
        if (images.empty()) break;
        auto at = std::upper_bound(images.begin(), images.end(), fs::path(input_.texture_path));
        loadTexture(at == images.end() ? images.front() : *at);
        break;
      }
      default:
        break;
    }
  }
  input_events_.keys.clear();
  // The naive tiles are built on first use (and again after each rebuild).
  const bool textured = !scene_->texture().rgba.empty();
  naive_wanted_ =
      shader_ == RenderShader::Naive && !scene_->hasNaiveAsset() && textured && !naive_failed_;
  if (naive_wanted_ && !rebuilder_->busy())
    requestRebuild(RebuildKind::Naive, build_options_, scene_->texture(), texture_name_);
  if (renderShaderNeedsTexture(shader_) && !textured)
    status_ = "the " + std::string(renderShaderName(shader_)) +
              " shader needs the texture (--texture); showing polytile";
}

std::string Viewer::titleText(double fps) const {
  const PolytileAsset& asset = scene_->asset();
  std::string title = "polytile";
  if (!options_.title.empty()) title += " - " + options_.title;
  title += " | " + std::string(renderShaderName(shader_)) + " | " +
           std::to_string(scene_->cubes()) + " cubes, " +
           std::to_string(asset.surface.faces.size()) + " faces, " +
           std::to_string(asset.tile_count) + " tiles | " + std::to_string(int(std::lround(fps))) +
           " fps";
  const RebuildProgress progress = rebuilder_->progress();
  if (progress.running) title += " | rebuilding: " + progress.stage;
  return title;
}

void Viewer::drawPanel(double fps) {
#if POLYTILE_HAS_IMGUI
  ImGui_ImplVulkan_NewFrame();
  ImGui_ImplGlfw_NewFrame();
  ImGui::NewFrame();
  if (panel_) {
    const PolytileAsset& asset = scene_->asset();
    ImGui::SetNextWindowPos(ImVec2(8, 8), ImGuiCond_FirstUseEver);
    ImGui::Begin("polytile", nullptr, ImGuiWindowFlags_AlwaysAutoResize);
    ImGui::Text("%s", std::string(context_->deviceName()).c_str());
    ImGui::Text("%.1f fps, %.2f ms / frame", fps, fps > 0 ? 1000.0 / fps : 0.0);
    if (!gpu_ms_.empty()) ImGui::Text("scene pass on the GPU: %.2f ms", gpu_ms_.back());
    ImGui::Separator();
    ImGui::Text("mesh: %zu vertices, %zu triangles", scene_->mesh().positions.size(),
                scene_->mesh().triangles.size());
    ImGui::Text("polycube: %llu cubes, %zu faces, cube %.4g",
                static_cast<unsigned long long>(scene_->cubes()), asset.surface.faces.size(),
                asset.grid.cube_size);
    ImGui::Text("tiles: %u of %d texels, %s, seed %llu", asset.tile_count, asset.tile_size,
                asset.parameters.synthesis.c_str(),
                static_cast<unsigned long long>(asset.parameters.seed));
    ImGui::Text("texture: %s", texture_name_.empty() ? "(none)" : texture_name_.c_str());
    ImGui::Text("coordinates: %s", asset.optimization.c_str());
    ImGui::Text("build: %.0f ms", build_ms_);
    for (const auto& [stage, ms] : build_timings_)
      ImGui::BulletText("%s %.1f ms", stage.c_str(), ms);
    ImGui::Separator();
    for (size_t i = 0; i < std::size(kShaderKeys); ++i) {
      const std::string label =
          std::to_string(i + 1) + " " + std::string(renderShaderName(kShaderKeys[i]));
      if (ImGui::RadioButton(label.c_str(), shader_ == kShaderKeys[i])) shader_ = kShaderKeys[i];
      if (i % 2 == 0 && i + 1 < std::size(kShaderKeys)) ImGui::SameLine(160);
    }
    ImGui::Checkbox("lighting (L)", &lit_);
    ImGui::Separator();
    const RebuildProgress progress = rebuilder_->progress();
    if (progress.running) {
      const float fraction = progress.total ? float(progress.done) / float(progress.total) : 0.0f;
      ImGui::Text("rebuilding: %s", progress.stage.c_str());
      ImGui::ProgressBar(fraction, ImVec2(-1, 0));
    } else {
      if (ImGui::Button("new seed (R)")) input_events_.keys.push_back(GLFW_KEY_R);
      ImGui::SameLine();
      if (ImGui::Button("tile size (T)")) input_events_.keys.push_back(GLFW_KEY_T);
      ImGui::SameLine();
      if (ImGui::Button("quilt/cut (Q)")) input_events_.keys.push_back(GLFW_KEY_Q);
      if (ImGui::Button("coarser ([)")) input_events_.keys.push_back(GLFW_KEY_LEFT_BRACKET);
      ImGui::SameLine();
      if (ImGui::Button("finer (])")) input_events_.keys.push_back(GLFW_KEY_RIGHT_BRACKET);
      ImGui::SameLine();
      if (ImGui::Button("next texture (N)")) input_events_.keys.push_back(GLFW_KEY_N);
    }
    if (naive_wanted_) ImGui::TextWrapped("building the naive tiles...");
    if (!status_.empty()) ImGui::TextWrapped("%s", status_.c_str());
    if (ImGui::CollapsingHeader("controls")) ImGui::TextUnformatted(viewerControls());
    ImGui::End();
  }
  ImGui::Render();
#else
  (void)fps;
#endif
}

bool Viewer::drawFrame(bool capture) {
  VK_CHECK(vkWaitForFences(context_->device(), 1, &frame_->fence, VK_TRUE, UINT64_MAX));
  if (frame_pending_) {
    if (const std::optional<double> ms = scene_->lastGpuFrameMs()) gpu_ms_.push_back(*ms);
    frame_pending_ = false;
  }
  uint32_t index = 0;
  const VkResult acquired =
      vkAcquireNextImageKHR(context_->device(), swapchain_->handle(), UINT64_MAX, frame_->acquired,
                            VK_NULL_HANDLE, &index);
  if (acquired == VK_ERROR_OUT_OF_DATE_KHR) return false;
  if (acquired != VK_SUBOPTIMAL_KHR) VK_CHECK(acquired);
  VK_CHECK(vkResetFences(context_->device(), 1, &frame_->fence));

  const VkExtent2D extent = swapchain_->extent();
  const RenderOptions render = viewOptions();
  const RenderShader shader = drawnShader();

  const VkCommandBuffer command_buffer = frame_->command_buffer;
  VK_CHECK(vkResetCommandBuffer(command_buffer, 0));
  auto begin = gpu::makeInfo<VkCommandBufferBeginInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO);
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(command_buffer, &begin));
  const VkImage scene_image = scene_->record(command_buffer, shader, render);
  const VkImage target = swapchain_->image(index);
  gpu::imageBarrier(command_buffer, target, VK_IMAGE_ASPECT_COLOR_BIT, VK_IMAGE_LAYOUT_UNDEFINED,
                    VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_PIPELINE_STAGE_TRANSFER_BIT, 0,
                    VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT);
  VkImageBlit blit{};
  blit.srcSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
  blit.srcOffsets[1] = {int32_t(extent.width), int32_t(extent.height), 1};
  blit.dstSubresource = blit.srcSubresource;
  blit.dstOffsets[1] = blit.srcOffsets[1];
  vkCmdBlitImage(command_buffer, scene_image, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, target,
                 VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &blit, VK_FILTER_NEAREST);

  auto pass = gpu::makeInfo<VkRenderPassBeginInfo>(VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO);
  pass.renderPass = frame_->overlay_pass.get();
  pass.framebuffer = frame_->framebuffers[index].get();
  pass.renderArea = {{0, 0}, extent};
  vkCmdBeginRenderPass(command_buffer, &pass, VK_SUBPASS_CONTENTS_INLINE);
#if POLYTILE_HAS_IMGUI
  ImGui_ImplVulkan_RenderDrawData(ImGui::GetDrawData(), command_buffer);
#endif
  vkCmdEndRenderPass(command_buffer);
  if (capture) {
    gpu::imageBarrier(command_buffer, target, VK_IMAGE_ASPECT_COLOR_BIT,
                      VK_IMAGE_LAYOUT_PRESENT_SRC_KHR, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                      VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT,
                      VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                      VK_ACCESS_TRANSFER_READ_BIT);
    VkBufferImageCopy copy{};
    copy.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    copy.imageExtent = {extent.width, extent.height, 1};
    vkCmdCopyImageToBuffer(command_buffer, target, VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                           frame_->screenshot.get(), 1, &copy);
    gpu::imageBarrier(command_buffer, target, VK_IMAGE_ASPECT_COLOR_BIT,
                      VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, VK_IMAGE_LAYOUT_PRESENT_SRC_KHR,
                      VK_PIPELINE_STAGE_TRANSFER_BIT, 0, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0);
    gpu::memoryBarrier(command_buffer, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
  }
  VK_CHECK(vkEndCommandBuffer(command_buffer));

  // The blit's layout change waits for the acquire (transfer stage).
  const VkPipelineStageFlags wait_stage = VK_PIPELINE_STAGE_TRANSFER_BIT;
  auto submit = gpu::makeInfo<VkSubmitInfo>(VK_STRUCTURE_TYPE_SUBMIT_INFO);
  submit.waitSemaphoreCount = 1;
  submit.pWaitSemaphores = &frame_->acquired;
  submit.pWaitDstStageMask = &wait_stage;
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &command_buffer;
  submit.signalSemaphoreCount = 1;
  submit.pSignalSemaphores = &frame_->presentable[index];
  VK_CHECK(vkQueueSubmit(context_->queue(), 1, &submit, frame_->fence));
  frame_pending_ = true;

  auto present = gpu::makeInfo<VkPresentInfoKHR>(VK_STRUCTURE_TYPE_PRESENT_INFO_KHR);
  present.waitSemaphoreCount = 1;
  present.pWaitSemaphores = &frame_->presentable[index];
  present.swapchainCount = 1;
  const VkSwapchainKHR swapchain = swapchain_->handle();
  present.pSwapchains = &swapchain;
  present.pImageIndices = &index;
  const VkResult presented = vkQueuePresentKHR(context_->queue(), &present);
  if (capture)
    VK_CHECK(vkWaitForFences(context_->device(), 1, &frame_->fence, VK_TRUE, UINT64_MAX));
  if (presented == VK_ERROR_OUT_OF_DATE_KHR || presented == VK_SUBOPTIMAL_KHR) {
    if (!capture) return false;  // a captured frame still counts: its image is read back
  } else {
    VK_CHECK(presented);
  }
  return true;
}

void Viewer::writeScreenshot(const std::string& path) {
  const VkExtent2D extent = swapchain_->extent();
  Image image{int(extent.width), int(extent.height),
              std::vector<uint8_t>(size_t(extent.width) * extent.height * 4)};
  std::memcpy(image.rgba.data(), frame_->screenshot.mapped(), image.rgba.size());
  if (swapchain_->bgra())
    for (size_t i = 0; i < image.rgba.size(); i += 4) std::swap(image.rgba[i], image.rgba[i + 2]);
  for (size_t i = 3; i < image.rgba.size(); i += 4) image.rgba[i] = 255;  // the window is opaque
  std::string written = path;
  if (written.empty()) {
    do written = "polytile_" + std::to_string(screenshots_++) + ".png";
    while (fs::exists(written));
  }
  writePng(written, image);
  status_ = "screenshot: " + written;
  std::cout << "view: screenshot " << extent.width << "x" << extent.height << " -> " << written
            << "\n";
}

RenderOptions Viewer::viewOptions() const {
  RenderOptions render;
  render.width = int(swapchain_->extent().width);
  render.height = int(swapchain_->extent().height);
  render.msaa = options_.msaa;
  render.lit = lit_;
  return orbit_.apply(render, meshBounds(scene_->mesh()));
}

RenderShader Viewer::drawnShader() const {
  return scene_->canDraw(shader_) ? shader_ : RenderShader::Polytile;
}

void Viewer::writeStats() {
  // The same view rendered headless in this process, for the viewer's frame time beside it.
  const VkExtent2D extent = swapchain_->extent();
  RenderOptions render = viewOptions();
  render.frames = std::clamp(options_.frames, 1, 50);
  const RenderShader shader = drawnShader();
  std::vector<double> headless_wall;
  RenderResult headless;
  for (int round = 0; round < 3; ++round) {
    const auto start = Clock::now();
    headless = scene_->renderHeadless(shader, render);
    headless_wall.push_back(
        std::chrono::duration<double, std::milli>(Clock::now() - start).count() / render.frames);
  }
  // The first presented frames build pipelines: leave them out of the medians.
  const auto settled = [](const std::vector<double>& values) {
    const size_t skip = std::min<size_t>(values.size() / 4, 5);
    return std::vector<double>(values.begin() + long(skip), values.end());
  };
  nlohmann::ordered_json json;
  json["device"] = std::string(context_->deviceName());
  json["shader"] = renderShaderName(shader);
  json["width"] = extent.width;
  json["height"] = extent.height;
  json["frames_presented"] = presented_;
  json["vsync"] = options_.vsync;
  json["viewer_frame_ms_median"] = median(settled(frame_ms_));
  json["viewer_gpu_ms_median"] = median(settled(gpu_ms_));
  // The longest frame after the first few: a rebuild landing (tables, upload) shows here.
  const std::vector<double> later = settled(frame_ms_);
  json["viewer_frame_ms_max"] = later.empty() ? 0.0 : *std::max_element(later.begin(), later.end());
  json["headless_gpu_ms_median"] = median(headless.gpu_frame_ms);
  json["headless_frame_ms_median"] = median(headless_wall);
  json["build_ms"] = build_ms_;
  std::string text = json.dump(2) + "\n";
  writeFileAtomically(options_.stats_path, text);
}

void Viewer::run() {
  auto last_fps_time = Clock::now();
  int fps_frames = 0;
  double fps = 0.0;
  int presented = 0;
  cursor_ = glm::dvec2(0.0);
  glfwGetCursorPos(window_->handle(), &cursor_.x, &cursor_.y);
  while (!window_->shouldClose()) {
    glfwPollEvents();
    const VkExtent2D size = window_->framebufferSize();
    if (size.width == 0 || size.height == 0) {  // minimized: nothing to draw into
      glfwWaitEventsTimeout(0.1);
      takeRebuild();
      continue;
    }
    if (!swapchain_->valid() || size.width != swapchain_->extent().width ||
        size.height != swapchain_->extent().height) {
      if (!swapchain_->recreate()) continue;
      frame_->attach(*context_, *swapchain_);
    }
    takeRebuild();
    handleInput();
    // With a script, the last frame waits for the script and its rebuilds.
    const bool last = options_.frames > 0 && presented + 1 >= options_.frames && scriptDone() &&
                      !rebuilder_->busy() && !naive_wanted_ && !rebuilder_->hasResult();
    if (!panel_ || window_->shouldClose()) {
#if POLYTILE_HAS_IMGUI
      ImGui_ImplVulkan_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      ImGui::Render();
#endif
    } else {
      drawPanel(fps);
    }
    const bool capture = (last && !options_.screenshot_path.empty()) || screenshot_requested_;
    if (!drawFrame(capture)) {
      if (swapchain_->recreate()) frame_->attach(*context_, *swapchain_);
      continue;
    }
    const auto now = Clock::now();
    if (presented > 0)
      frame_ms_.push_back(std::chrono::duration<double, std::milli>(now - last_present_).count());
    last_present_ = now;
    ++presented;
    presented_ = presented;
    ++fps_frames;
    const double since = std::chrono::duration<double>(now - last_fps_time).count();
    if (since >= 0.5) {
      fps = fps_frames / since;
      fps_frames = 0;
      last_fps_time = now;
      window_->setTitle(titleText(fps));
    }
    if (capture) {
      // The frame just presented was read back (drawFrame waited for it).
      writeScreenshot(last && !options_.screenshot_path.empty()
                          ? options_.screenshot_path
                          : (options_.frames > 0 ? "" : options_.screenshot_path));
      screenshot_requested_ = false;
    }
    if (last) {
      break;
    }
  }
  VK_CHECK(vkDeviceWaitIdle(context_->device()));
  if (frame_pending_) {
    if (const std::optional<double> ms = scene_->lastGpuFrameMs()) gpu_ms_.push_back(*ms);
    frame_pending_ = false;
  }
  if (!options_.stats_path.empty()) writeStats();
  std::cout << "view: " << presented << " frames presented at " << swapchain_->extent().width << "x"
            << swapchain_->extent().height << " on " << context_->deviceName() << ", median "
            << median(frame_ms_) << " ms per frame\n";
}

}  // namespace

void checkViewerScript(const std::vector<std::string>& script) {
  for (const std::string& token : script)
    if (scriptKey(token) == GLFW_KEY_UNKNOWN && scriptResize(token).width == 0)
      throw Error("view: script token '" + token +
                  "' is neither a key (1-7 F L H P R T Q N [ ] esc) nor resize:WxH");
}

void runViewer(ViewerInput input, const ViewerOptions& options) {
  checkViewerScript(options.script);
  if (options.frames < 0)
    throw Error("view: frames must be >= 0, not " + std::to_string(options.frames));
  gpu::ContextOptions context_options;
  initWindowSystem(context_options);
  // GLFW is terminated last, after the viewer's windows and Vulkan objects.
  struct WindowSystem {
    ~WindowSystem() { terminateWindowSystem(); }
  } window_system;
  Viewer viewer(std::move(input), options, std::move(context_options));
  viewer.run();
}

}  // namespace polytile
