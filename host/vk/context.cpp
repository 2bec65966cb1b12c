#include "vk/context.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <optional>

#include "core/atomic_file.h"
#include "vk/pipeline.h"

namespace polytile::gpu {
namespace {

constexpr const char* kValidationLayer = "VK_LAYER_KHRONOS_validation";
constexpr const char* kNoDevice =
    "no Vulkan device found; install mesa-vulkan-drivers for lavapipe";
// A pipeline cache file larger than this is not ours (lavapipe's are kilobytes).
constexpr std::uintmax_t kMaxPipelineCacheBytes = 256u << 20;

bool environmentFlag(const char* name) {
  const char* value = std::getenv(name);
  return value != nullptr && value[0] != '\0' && std::strcmp(value, "0") != 0;
}

std::string lowercase(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string versionString(uint32_t version) {
  return std::to_string(VK_API_VERSION_MAJOR(version)) + "." +
         std::to_string(VK_API_VERSION_MINOR(version)) + "." +
         std::to_string(VK_API_VERSION_PATCH(version));
}

bool hasLayer(const char* name) {
  uint32_t count = 0;
  VK_CHECK(vkEnumerateInstanceLayerProperties(&count, nullptr));
  std::vector<VkLayerProperties> layers(count);
  VK_CHECK(vkEnumerateInstanceLayerProperties(&count, layers.data()));
  return std::any_of(layers.begin(), layers.end(), [&](const VkLayerProperties& layer) {
    return std::strcmp(layer.layerName, name) == 0;
  });
}

// Instance extensions of the loader and implicit layers (layer == nullptr) or of one layer.
bool hasInstanceExtension(const char* layer, const char* name) {
  uint32_t count = 0;
  VK_CHECK(vkEnumerateInstanceExtensionProperties(layer, &count, nullptr));
  std::vector<VkExtensionProperties> extensions(count);
  VK_CHECK(vkEnumerateInstanceExtensionProperties(layer, &count, extensions.data()));
  return std::any_of(extensions.begin(), extensions.end(), [&](const VkExtensionProperties& e) {
    return std::strcmp(e.extensionName, name) == 0;
  });
}

// Real GPUs first; among them discrete before integrated before virtual; CPU devices last.
int deviceRank(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return 1;
    default:
      return 0;
  }
}

struct Candidate {
  VkPhysicalDevice device = VK_NULL_HANDLE;
  VkPhysicalDeviceProperties properties{};
  std::optional<uint32_t> queue_family;
  std::string problem;  // empty: usable
};

bool hasDeviceExtension(VkPhysicalDevice device, const std::string& name) {
  uint32_t count = 0;
  VK_CHECK(vkEnumerateDeviceExtensionProperties(device, nullptr, &count, nullptr));
  std::vector<VkExtensionProperties> extensions(count);
  VK_CHECK(vkEnumerateDeviceExtensionProperties(device, nullptr, &count, extensions.data()));
  return std::any_of(extensions.begin(), extensions.end(),
                     [&](const VkExtensionProperties& e) { return name == e.extensionName; });
}

Candidate inspect(VkInstance instance, VkPhysicalDevice device, const ContextOptions& options) {
  Candidate candidate;
  candidate.device = device;
  vkGetPhysicalDeviceProperties(device, &candidate.properties);
  VkPhysicalDeviceFeatures features{};
  vkGetPhysicalDeviceFeatures(device, &features);
  uint32_t family_count = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(device, &family_count, nullptr);
  std::vector<VkQueueFamilyProperties> families(family_count);
  vkGetPhysicalDeviceQueueFamilyProperties(device, &family_count, families.data());
  const auto accepted = [&](uint32_t family) {
    return !options.queue_filter || options.queue_filter(instance, device, family);
  };
  // Prefer a universal queue so later graphics work can share it; else any compute queue.
  for (uint32_t i = 0; i < family_count && !candidate.queue_family; ++i)
    if ((families[i].queueFlags & (VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT)) ==
            (VK_QUEUE_GRAPHICS_BIT | VK_QUEUE_COMPUTE_BIT) &&
        accepted(i))
      candidate.queue_family = i;
  for (uint32_t i = 0; i < family_count && !candidate.queue_family; ++i)
    if ((families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) && accepted(i)) candidate.queue_family = i;
  std::string missing_extension;
  for (const std::string& name : options.device_extensions)
    if (missing_extension.empty() && !hasDeviceExtension(device, name)) missing_extension = name;

  if (candidate.properties.apiVersion < VK_API_VERSION_1_2)
    candidate.problem = "supports Vulkan " + versionString(candidate.properties.apiVersion) +
                        ", polytile needs 1.2";
  else if (!features.shaderInt64)
    candidate.problem =
        "lacks shaderInt64 (64-bit integers in shaders, needed by the exact "
        "voxelizer)";
  else if (!missing_extension.empty())
    candidate.problem = "lacks " + missing_extension;
  else if (!candidate.queue_family)
    candidate.problem = options.queue_filter ? "has no compute queue that can present to the window"
                                             : "has no compute queue";
  return candidate;
}

std::string quotedNames(const std::vector<Candidate>& candidates) {
  std::string names;
  for (const Candidate& candidate : candidates)
    names += (names.empty() ? "'" : ", '") + std::string(candidate.properties.deviceName) + "'";
  return names;
}

// Highest rank among usable candidates, first enumerated on ties.
const Candidate* best(const std::vector<const Candidate*>& candidates) {
  const Candidate* chosen = nullptr;
  for (const Candidate* candidate : candidates)
    if (candidate->problem.empty() && (!chosen || deviceRank(candidate->properties.deviceType) >
                                                      deviceRank(chosen->properties.deviceType)))
      chosen = candidate;
  return chosen;
}

const Candidate& chooseDevice(const std::vector<Candidate>& candidates, const std::string& wanted) {
  if (candidates.empty()) throw Error(kNoDevice);
  std::vector<const Candidate*> matching;
  for (const Candidate& candidate : candidates)
    if (lowercase(candidate.properties.deviceName).find(lowercase(wanted)) != std::string::npos)
      matching.push_back(&candidate);
  if (matching.empty())
    throw Error("no Vulkan device name contains '" + wanted +
                "'; available: " + quotedNames(candidates));
  if (const Candidate* chosen = best(matching)) return *chosen;
  std::string reasons;
  for (const Candidate* candidate : matching)
    reasons += (reasons.empty() ? "" : "; ") + std::string(candidate->properties.deviceName) + " " +
               candidate->problem;
  throw Error("no usable Vulkan device: " + reasons);
}

std::vector<Candidate> enumerateCandidates(VkInstance instance, const ContextOptions& options) {
  uint32_t count = 0;
  VK_CHECK(vkEnumeratePhysicalDevices(instance, &count, nullptr));
  std::vector<VkPhysicalDevice> devices(count);
  if (count > 0) VK_CHECK(vkEnumeratePhysicalDevices(instance, &count, devices.data()));
  std::vector<Candidate> candidates;
  for (VkPhysicalDevice device : devices) candidates.push_back(inspect(instance, device, options));
  return candidates;
}

// $XDG_CACHE_HOME/polytile, else $HOME/.cache/polytile; empty when neither is set.
std::filesystem::path cacheDirectory() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg && xdg[0] != '\0') return std::filesystem::path(xdg) / "polytile";
  const char* home = std::getenv("HOME");
  if (home && home[0] != '\0') return std::filesystem::path(home) / ".cache" / "polytile";
  return {};
}

// The cache file's bytes when its header was written by this device and driver, else empty.
std::vector<char> readPipelineCache(const std::filesystem::path& path,
                                    const VkPhysicalDeviceProperties& properties) {
  std::error_code error;
  const std::uintmax_t size = std::filesystem::file_size(path, error);
  if (error || size < sizeof(VkPipelineCacheHeaderVersionOne) || size > kMaxPipelineCacheBytes)
    return {};
  std::ifstream file(path, std::ios::binary);
  std::vector<char> bytes(size);
  if (!file.read(bytes.data(), std::streamsize(size))) return {};
  VkPipelineCacheHeaderVersionOne header;
  std::memcpy(&header, bytes.data(), sizeof(header));
  if (header.headerSize < sizeof(header) || header.headerSize > size ||
      header.headerVersion != VK_PIPELINE_CACHE_HEADER_VERSION_ONE ||
      header.vendorID != properties.vendorID || header.deviceID != properties.deviceID ||
      std::memcmp(header.pipelineCacheUUID, properties.pipelineCacheUUID, VK_UUID_SIZE) != 0)
    return {};
  return bytes;
}

const char* severityName(VkDebugUtilsMessageSeverityFlagBitsEXT severity) {
  return severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT ? "error" : "warning";
}

}  // namespace

std::vector<std::string> listDeviceNames() {
  auto app = makeInfo<VkApplicationInfo>(VK_STRUCTURE_TYPE_APPLICATION_INFO);
  app.apiVersion = VK_API_VERSION_1_2;
  auto info = makeInfo<VkInstanceCreateInfo>(VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO);
  info.pApplicationInfo = &app;
  VkInstance raw = VK_NULL_HANDLE;
  if (vkCreateInstance(&info, nullptr, &raw) != VK_SUCCESS) return {};
  const UniqueInstance instance(raw);
  std::vector<std::string> names;
  for (const Candidate& candidate : enumerateCandidates(instance.get(), {}))
    names.emplace_back(candidate.properties.deviceName);
  return names;
}

Context::DebugMessenger::DebugMessenger(VkInstance instance,
                                        const VkDebugUtilsMessengerCreateInfoEXT& info)
    : instance_(instance) {
  const auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
      vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT"));
  destroy_ = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
      vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
  if (!create || !destroy_) throw Error("VK_EXT_debug_utils is enabled but has no entry points");
  VK_CHECK(create(instance, &info, nullptr, &messenger_));
}

Context::DebugMessenger::DebugMessenger(DebugMessenger&& other) noexcept
    : instance_(other.instance_),
      messenger_(std::exchange(other.messenger_, VK_NULL_HANDLE)),
      destroy_(other.destroy_) {}

Context::DebugMessenger& Context::DebugMessenger::operator=(DebugMessenger&& other) noexcept {
  if (this != &other) {
    if (messenger_ != VK_NULL_HANDLE) destroy_(instance_, messenger_, nullptr);
    instance_ = other.instance_;
    messenger_ = std::exchange(other.messenger_, VK_NULL_HANDLE);
    destroy_ = other.destroy_;
  }
  return *this;
}

Context::DebugMessenger::~DebugMessenger() {
  if (messenger_ != VK_NULL_HANDLE) destroy_(instance_, messenger_, nullptr);
}

VKAPI_ATTR VkBool32 VKAPI_CALL Context::onMessage(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                  VkDebugUtilsMessageTypeFlagsEXT /*types*/,
                                                  const VkDebugUtilsMessengerCallbackDataEXT* data,
                                                  void* user_data) {
  auto* counts = static_cast<MessageCounts*>(user_data);
  if (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT)
    ++counts->errors;
  else
    ++counts->warnings;
  std::fprintf(stderr, "polytile: Vulkan validation %s: %s\n", severityName(severity),
               data && data->pMessage ? data->pMessage : "(no message)");
  return VK_FALSE;  // never abort the call: the count fails tests, the program carries on
}

Context::Context(const ContextOptions& options)
    : validation_(options.validation || environmentFlag("POLYTILE_VALIDATION")),
      submit_timeout_(options.submit_timeout) {
  uint32_t loader_version = VK_API_VERSION_1_0;
  VK_CHECK(vkEnumerateInstanceVersion(&loader_version));
  if (loader_version < VK_API_VERSION_1_2)
    throw Error("the Vulkan loader supports " + versionString(loader_version) +
                "; polytile needs Vulkan 1.2 (update libvulkan1)");

  std::vector<const char*> layers, extensions;
  auto messenger_info = makeInfo<VkDebugUtilsMessengerCreateInfoEXT>(
      VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT);
  messenger_info.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT |
                                   VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger_info.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  messenger_info.pfnUserCallback = &Context::onMessage;
  messenger_info.pUserData = &messages_;
  // Synchronization validation catches missing barriers that lavapipe (which runs each
  // command to completion) forgives and real GPUs do not.
  const VkValidationFeatureEnableEXT enabled_features[] = {
      VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT};
  auto validation_features =
      makeInfo<VkValidationFeaturesEXT>(VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT);
  validation_features.enabledValidationFeatureCount = 1;
  validation_features.pEnabledValidationFeatures = enabled_features;

  auto instance_info = makeInfo<VkInstanceCreateInfo>(VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO);
  if (validation_) {
    if (!hasLayer(kValidationLayer))
      throw Error(std::string("Vulkan validation was requested (POLYTILE_VALIDATION or "
                              "--validation) but ") +
                  kValidationLayer + " is not installed; install vulkan-validationlayers");
    layers.push_back(kValidationLayer);
    if (!hasInstanceExtension(nullptr, VK_EXT_DEBUG_UTILS_EXTENSION_NAME) &&
        !hasInstanceExtension(kValidationLayer, VK_EXT_DEBUG_UTILS_EXTENSION_NAME))
      throw Error("Vulkan validation needs VK_EXT_debug_utils, which this loader lacks");
    extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    // Messages during vkCreateInstance / vkDestroyInstance reach this chained messenger.
    instance_info.pNext = &messenger_info;
    if (hasInstanceExtension(kValidationLayer, VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME)) {
      extensions.push_back(VK_EXT_VALIDATION_FEATURES_EXTENSION_NAME);
      messenger_info.pNext = &validation_features;
    }
  }

  for (const std::string& name : options.instance_extensions) {
    if (!hasInstanceExtension(nullptr, name.c_str()))
      throw Error("the Vulkan loader lacks the instance extension " + name +
                  " (needed to present to a window)");
    extensions.push_back(name.c_str());
  }

  auto app = makeInfo<VkApplicationInfo>(VK_STRUCTURE_TYPE_APPLICATION_INFO);
  app.pApplicationName = "polytile";
  app.pEngineName = "polytile";
  app.apiVersion = VK_API_VERSION_1_2;
  instance_info.pApplicationInfo = &app;
  instance_info.enabledLayerCount = uint32_t(layers.size());
  instance_info.ppEnabledLayerNames = layers.data();
  instance_info.enabledExtensionCount = uint32_t(extensions.size());
  instance_info.ppEnabledExtensionNames = extensions.data();
  VkInstance instance = VK_NULL_HANDLE;
  const VkResult created = vkCreateInstance(&instance_info, nullptr, &instance);
  if (created == VK_ERROR_INCOMPATIBLE_DRIVER) throw Error(kNoDevice);  // no ICD at all
  if (created != VK_SUCCESS) throwVulkanError(created, "vkCreateInstance", __FILE__, __LINE__);
  instance_ = UniqueInstance(instance);
  if (validation_) {
    messenger_info.pNext = nullptr;
    messenger_ = DebugMessenger(instance, messenger_info);
  }

  const std::vector<Candidate> candidates = enumerateCandidates(instance, options);
  const Candidate& chosen = chooseDevice(candidates, options.device);
  physical_device_ = chosen.device;
  properties_ = chosen.properties;
  queue_family_ = *chosen.queue_family;
  vkGetPhysicalDeviceMemoryProperties(physical_device_, &memory_properties_);
  auto maintenance3 = makeInfo<VkPhysicalDeviceMaintenance3Properties>(
      VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_MAINTENANCE_3_PROPERTIES);
  auto properties2 =
      makeInfo<VkPhysicalDeviceProperties2>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2);
  properties2.pNext = &maintenance3;
  vkGetPhysicalDeviceProperties2(physical_device_, &properties2);
  max_allocation_size_ = maintenance3.maxMemoryAllocationSize;

  const float priority = 1.0f;
  auto queue_info = makeInfo<VkDeviceQueueCreateInfo>(VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO);
  queue_info.queueFamilyIndex = queue_family_;
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;
  VkPhysicalDeviceFeatures features{};
  features.shaderInt64 = VK_TRUE;  // the voxelizer's exact predicates
  auto device_info = makeInfo<VkDeviceCreateInfo>(VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO);
  device_info.queueCreateInfoCount = 1;
  device_info.pQueueCreateInfos = &queue_info;
  device_info.pEnabledFeatures = &features;
  std::vector<const char*> device_extensions;
  for (const std::string& name : options.device_extensions) device_extensions.push_back(name.c_str());
  device_info.enabledExtensionCount = uint32_t(device_extensions.size());
  device_info.ppEnabledExtensionNames = device_extensions.data();
  VkDevice device = VK_NULL_HANDLE;
  VK_CHECK(vkCreateDevice(physical_device_, &device_info, nullptr, &device));
  device_ = UniqueDevice(device);
  vkGetDeviceQueue(device, queue_family_, 0, &queue_);

  auto pool_info = makeInfo<VkCommandPoolCreateInfo>(VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO);
  pool_info.flags = VK_COMMAND_POOL_CREATE_TRANSIENT_BIT;
  pool_info.queueFamilyIndex = queue_family_;
  VkCommandPool pool = VK_NULL_HANDLE;
  VK_CHECK(vkCreateCommandPool(device, &pool_info, nullptr, &pool));
  command_pool_ = UniqueCommandPool(device, pool);

  createPipelineCache();
}

void Context::createPipelineCache() {
  const std::filesystem::path dir = cacheDirectory();
  if (!dir.empty()) {
    std::string uuid;
    for (uint8_t byte : properties_.pipelineCacheUUID) {
      const char kHex[] = "0123456789abcdef";
      uuid += kHex[byte >> 4];
      uuid += kHex[byte & 15];
    }
    pipeline_cache_path_ = dir / ("pipelines-" + uuid + ".bin");
  }
  std::vector<char> initial;
  if (!pipeline_cache_path_.empty()) initial = readPipelineCache(pipeline_cache_path_, properties_);
  auto info = makeInfo<VkPipelineCacheCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO);
  info.initialDataSize = initial.size();
  info.pInitialData = initial.data();
  VkPipelineCache cache = VK_NULL_HANDLE;
  if (!initial.empty() && vkCreatePipelineCache(device(), &info, nullptr, &cache) == VK_SUCCESS) {
    pipeline_cache_loaded_bytes_ = initial.size();
  } else {
    // The driver rejected the data (or there was none): start empty rather than fail.
    info.initialDataSize = 0;
    info.pInitialData = nullptr;
    VK_CHECK(vkCreatePipelineCache(device(), &info, nullptr, &cache));
  }
  pipeline_cache_ = UniquePipelineCache(device(), cache);
}

bool Context::savePipelineCache() const {
  if (pipeline_cache_path_.empty() || !pipeline_cache_) return false;
  try {
    size_t size = 0;
    VK_CHECK(vkGetPipelineCacheData(device(), pipeline_cache_.get(), &size, nullptr));
    std::string bytes(size, '\0');
    // VK_INCOMPLETE would mean the cache grew in between: nothing else uses it here.
    VK_CHECK(vkGetPipelineCacheData(device(), pipeline_cache_.get(), &size, bytes.data()));
    bytes.resize(size);
    std::error_code error;
    std::filesystem::create_directories(pipeline_cache_path_.parent_path(), error);
    if (error) return false;
    writeFileAtomically(pipeline_cache_path_, bytes);
    return true;
  } catch (const std::exception&) {
    return false;  // an unwritable cache only costs start-up time next run
  }
}

Context::~Context() {
  if (device_) {
    vkDeviceWaitIdle(device_.get());  // a failure here changes nothing about what follows
    savePipelineCache();
  }
  // Members go in reverse declaration order: pipelines, cache, pool, device, messenger,
  // instance, then the message counts.
}

uint32_t Context::findMemoryType(uint32_t type_bits, VkMemoryPropertyFlags required,
                                 VkMemoryPropertyFlags preferred) const {
  std::optional<uint32_t> fallback;
  for (uint32_t i = 0; i < memory_properties_.memoryTypeCount; ++i) {
    if (!(type_bits & (1u << i))) continue;
    const VkMemoryPropertyFlags flags = memory_properties_.memoryTypes[i].propertyFlags;
    if ((flags & required) != required) continue;
    if ((flags & preferred) == preferred) return i;
    if (!fallback) fallback = i;
  }
  if (fallback) return *fallback;
  throw Error(std::string(deviceName()) + " has no memory type with property flags " +
              std::to_string(required) + " for this resource");
}

void Context::submitAndWait(const std::function<void(VkCommandBuffer)>& record) {
  auto allocate =
      makeInfo<VkCommandBufferAllocateInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO);
  allocate.commandPool = command_pool_.get();
  allocate.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  allocate.commandBufferCount = 1;
  VkCommandBuffer command_buffer = VK_NULL_HANDLE;
  VK_CHECK(vkAllocateCommandBuffers(device(), &allocate, &command_buffer));
  // Freed on every path except a timeout, when the GPU may still be reading it.
  bool in_flight = false;
  struct FreeCommandBuffer {
    Context& context;
    VkCommandBuffer buffer;
    const bool& in_flight;
    ~FreeCommandBuffer() {
      if (!in_flight)
        vkFreeCommandBuffers(context.device(), context.command_pool_.get(), 1, &buffer);
    }
  } free_command_buffer{*this, command_buffer, in_flight};

  auto begin = makeInfo<VkCommandBufferBeginInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO);
  begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  VK_CHECK(vkBeginCommandBuffer(command_buffer, &begin));
  record(command_buffer);
  VK_CHECK(vkEndCommandBuffer(command_buffer));

  auto fence_info = makeInfo<VkFenceCreateInfo>(VK_STRUCTURE_TYPE_FENCE_CREATE_INFO);
  VkFence raw_fence = VK_NULL_HANDLE;
  VK_CHECK(vkCreateFence(device(), &fence_info, nullptr, &raw_fence));
  UniqueFence fence(device(), raw_fence);
  auto submit = makeInfo<VkSubmitInfo>(VK_STRUCTURE_TYPE_SUBMIT_INFO);
  submit.commandBufferCount = 1;
  submit.pCommandBuffers = &command_buffer;
  VK_CHECK(vkQueueSubmit(queue_, 1, &submit, fence.get()));
  const uint64_t timeout_ns =
      uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(submit_timeout_).count());
  const VkResult waited = vkWaitForFences(device(), 1, &raw_fence, VK_TRUE, timeout_ns);
  if (waited == VK_TIMEOUT) {
    in_flight = true;
    fence.release();
    throw Error("GPU work on " + std::string(deviceName()) + " did not finish within " +
                std::to_string(submit_timeout_.count()) +
                " s; the device may be hung (try a smaller resolution or another --device)");
  }
  if (waited != VK_SUCCESS)
    throwVulkanError(waited, "vkWaitForFences(submitAndWait)", __FILE__, __LINE__);
}

const ComputePipeline& Context::computePipeline(std::string_view shader_id,
                                                uint32_t storage_buffers,
                                                uint32_t push_constant_bytes) {
  const std::string key = std::string(shader_id) + "/" + std::to_string(storage_buffers) + "/" +
                          std::to_string(push_constant_bytes);
  auto found = pipelines_.find(key);
  if (found == pipelines_.end())
    found = pipelines_
                .emplace(key, std::make_unique<ComputePipeline>(*this, shader_id, storage_buffers,
                                                                push_constant_bytes))
                .first;
  return *found->second;
}

}  // namespace polytile::gpu
