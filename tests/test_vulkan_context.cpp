// The Vulkan context on lavapipe: creation with validation, device choice, the on-disk
// pipeline cache, VK_CHECK's message, the validation messenger, and the buffer helpers.
#include <cstdlib>
#include <fstream>
#include <numeric>
#include <optional>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/test_support.h"
#include "vk/buffer.h"
#include "vk/check.h"
#include "vk/context.h"
#include "vk/pipeline.h"
#include "voxelize_layout.h"

namespace polytile {
namespace {

bool contains(std::string_view text, std::string_view part) {
  return text.find(part) != std::string_view::npos;
}

// Sets an environment variable for one scope, restoring the previous value after.
class ScopedEnvironment {
 public:
  ScopedEnvironment(const char* name, const std::string& value) : name_(name) {
    if (const char* old = std::getenv(name)) old_ = old;
    setenv(name, value.c_str(), 1);
  }
  ~ScopedEnvironment() {
    if (old_)
      setenv(name_, old_->c_str(), 1);
    else
      unsetenv(name_);
  }

 private:
  const char* name_;
  std::optional<std::string> old_;
};

TEST(VulkanContext, CreatesOnLavapipeWithValidation) {
  gpu::Context context({.validation = true});
  EXPECT_TRUE(context.validationEnabled());
  EXPECT_TRUE(contains(context.deviceName(), "llvmpipe")) << context.deviceName();
  EXPECT_GE(context.properties().apiVersion, VK_API_VERSION_1_2);
  EXPECT_GE(context.limits().maxStorageBufferRange, 1u << 27);
  EXPECT_GE(context.limits().maxComputeWorkGroupCount[0], 65535u);
  EXPECT_GE(context.limits().maxImageArrayLayers, 256u);
  EXPECT_GT(context.maxAllocationSize(), 0u);
  EXPECT_EQ(context.validationErrorCount(), 0u);
}

TEST(VulkanContext, SharedTestContextHasValidationOn) {
  EXPECT_TRUE(test::sharedContext().validationEnabled());
  EXPECT_EQ(test::sharedContext().validationErrorCount(), 0u);
}

TEST(VulkanContext, CtestEnvironmentReachesTheTests) {
  // tests/CMakeLists.txt sets these for every test; a list-valued ENVIRONMENT property given
  // to gtest_discover_tests is flattened, so only its first variable would arrive.
  for (const char* name : {"VK_DRIVER_FILES", "POLYTILE_VALIDATION", "XDG_CACHE_HOME"})
    EXPECT_NE(std::getenv(name), nullptr) << name << " is not set (run through ctest)";
}

TEST(VulkanContext, EnvironmentForcesValidationOn) {
  const ScopedEnvironment validation("POLYTILE_VALIDATION", "1");
  gpu::Context context({.validation = false});
  EXPECT_TRUE(context.validationEnabled());
}

TEST(VulkanContext, ListsDeviceNames) {
  const std::vector<std::string> names = gpu::listDeviceNames();
  ASSERT_FALSE(names.empty());
  EXPECT_TRUE(contains(names.front(), "llvmpipe")) << names.front();
}

TEST(VulkanContext, SelectsDeviceByCaseInsensitiveSubstring) {
  gpu::Context context({.device = "LLVMpipe"});
  EXPECT_TRUE(contains(context.deviceName(), "llvmpipe"));
}

TEST(VulkanContext, UnknownDeviceNameIsAnErrorListingTheDevices) {
  try {
    gpu::Context context({.device = "no-such-gpu"});
    FAIL() << "expected polytile::Error";
  } catch (const Error& error) {
    EXPECT_TRUE(contains(error.what(), "no-such-gpu")) << error.what();
    EXPECT_TRUE(contains(error.what(), "llvmpipe")) << error.what();
  }
}

TEST(VulkanContext, MissingValidationLayerIsAnError) {
  // An empty layer search path hides the installed validation layer from the loader.
  const ScopedEnvironment layers("VK_LAYER_PATH", test::scratchDir("no-layers").string());
  const ScopedEnvironment validation("POLYTILE_VALIDATION", "0");
  try {
    gpu::Context context({.validation = true});
    FAIL() << "expected polytile::Error";
  } catch (const Error& error) {
    EXPECT_TRUE(contains(error.what(), "VK_LAYER_KHRONOS_validation")) << error.what();
  }
  gpu::Context without({.validation = false});  // no layer needed when not asked for
  EXPECT_FALSE(without.validationEnabled());
}

TEST(VulkanContext, PipelineCacheIsWrittenAndLoadedBySecondContext) {
  const std::filesystem::path dir = test::scratchDir("pipeline-cache");
  const ScopedEnvironment cache_home("XDG_CACHE_HOME", dir.string());
  std::filesystem::path path;
  {
    gpu::Context first;
    path = first.pipelineCachePath();
    EXPECT_EQ(path.parent_path(), dir / "polytile");
    EXPECT_EQ(first.pipelineCacheLoadedBytes(), 0u);
    first.computePipeline("voxelize.comp", gpu::kVoxelizeBindingCount, sizeof(gpu::VoxelizePush));
  }
  ASSERT_TRUE(std::filesystem::exists(path));
  EXPECT_GE(std::filesystem::file_size(path), sizeof(VkPipelineCacheHeaderVersionOne));
  {
    gpu::Context second;
    EXPECT_EQ(second.pipelineCachePath(), path);
    EXPECT_EQ(second.pipelineCacheLoadedBytes(), std::filesystem::file_size(path));
  }
  // A corrupt file is ignored, and replaced at exit.
  std::ofstream(path, std::ios::binary | std::ios::trunc) << "not a pipeline cache";
  {
    gpu::Context third;
    EXPECT_EQ(third.pipelineCacheLoadedBytes(), 0u);
  }
  EXPECT_GE(std::filesystem::file_size(path), sizeof(VkPipelineCacheHeaderVersionOne));
}

TEST(VulkanContext, UnwritableCacheDirectoryDoesNotFail) {
  const std::filesystem::path file = test::scratchDir("cache-blocked") / "a-file";
  std::ofstream(file) << "x";
  const ScopedEnvironment cache_home("XDG_CACHE_HOME", (file / "below").string());
  gpu::Context context;
  EXPECT_FALSE(context.savePipelineCache());
}  // the destructor's save fails quietly too

VkResult fakeAllocation() {
  return VK_ERROR_OUT_OF_DEVICE_MEMORY;
}
VkResult fakeLoss() {
  return VK_ERROR_DEVICE_LOST;
}

TEST(VulkanCheck, ThrowsWithCallTextLocationAndResultName) {
  try {
    VK_CHECK(fakeAllocation());
    FAIL() << "expected VulkanError";
  } catch (const VulkanError& error) {
    EXPECT_EQ(error.result(), VK_ERROR_OUT_OF_DEVICE_MEMORY);
    EXPECT_TRUE(contains(error.what(), "fakeAllocation()")) << error.what();
    EXPECT_TRUE(contains(error.what(), "VK_ERROR_OUT_OF_DEVICE_MEMORY")) << error.what();
    EXPECT_TRUE(contains(error.what(), "test_vulkan_context.cpp:")) << error.what();
  }
  // A polytile::Error, so the CLI reports it as one line.
  EXPECT_THROW(VK_CHECK(fakeAllocation()), Error);
}

TEST(VulkanCheck, DeviceLostIsExplained) {
  try {
    VK_CHECK(fakeLoss());
    FAIL() << "expected VulkanError";
  } catch (const VulkanError& error) {
    EXPECT_TRUE(contains(error.what(), "VK_ERROR_DEVICE_LOST")) << error.what();
    EXPECT_TRUE(contains(error.what(), "GPU driver reset or crashed")) << error.what();
  }
}

TEST(VulkanCheck, SuccessPassesAndEvaluatesOnce) {
  int calls = 0;
  VK_CHECK((++calls, VK_SUCCESS));
  EXPECT_EQ(calls, 1);
}

TEST(VulkanValidation, MessengerCountsErrorsOfItsOwnContextOnly) {
  // The shared context exists during this test, so the global check is active and must stay
  // quiet: the deliberate error goes to a separate context.
  const uint64_t shared_before = test::sharedContext().validationErrorCount();
  gpu::Context context({.validation = true});
  ASSERT_EQ(context.validationErrorCount(), 0u);
  auto info = gpu::makeInfo<VkBufferCreateInfo>(VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO);
  info.size = 0;  // VUID-VkBufferCreateInfo-size-00912: size must be greater than 0
  info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  VkBuffer buffer = VK_NULL_HANDLE;
  std::fprintf(stderr, "(the next validation error is deliberate)\n");
  if (vkCreateBuffer(context.device(), &info, nullptr, &buffer) == VK_SUCCESS && buffer)
    vkDestroyBuffer(context.device(), buffer, nullptr);
  EXPECT_GE(context.validationErrorCount(), 1u);
  EXPECT_EQ(test::sharedContext().validationErrorCount(), shared_before);
}

TEST(VulkanValidation, SynchronizationValidationCatchesAMissingBarrier) {
  // lavapipe runs commands one after another and forgives missing barriers; real GPUs do
  // not. The context turns on synchronization validation so tests catch them.
  gpu::Context context({.validation = true});
  const gpu::Buffer first(context, 256, gpu::MemoryDomain::Device);
  const gpu::Buffer second(context, 256, gpu::MemoryDomain::Device);
  std::fprintf(stderr, "(the next validation error is deliberate)\n");
  context.submitAndWait([&](VkCommandBuffer cmd) {
    vkCmdFillBuffer(cmd, first.get(), 0, VK_WHOLE_SIZE, 1u);
    const VkBufferCopy region{0, 0, 256};
    vkCmdCopyBuffer(cmd, first.get(), second.get(), 1, &region);  // read after write, no barrier
  });
  EXPECT_GE(context.validationErrorCount(), 1u);
}

TEST(VulkanBuffer, UploadAndReadBackRoundTrip) {
  gpu::Context& context = test::sharedContext();
  std::vector<uint32_t> values(10000);
  std::iota(values.begin(), values.end(), 7u);
  const gpu::Buffer buffer = gpu::uploadBuffer(context, std::span<const uint32_t>(values));
  EXPECT_EQ(buffer.domain(), gpu::MemoryDomain::Device);
  EXPECT_EQ(buffer.mapped(), nullptr);
  EXPECT_EQ(gpu::readBuffer<uint32_t>(context, buffer), values);
  std::vector<uint32_t> middle(100);
  gpu::readBuffer(context, buffer, 400, std::as_writable_bytes(std::span(middle)));
  EXPECT_EQ(middle.front(), 107u);
  EXPECT_EQ(middle.back(), 206u);
}

TEST(VulkanBuffer, SubmitAndWaitRunsRecordedCommands) {
  gpu::Context& context = test::sharedContext();
  const gpu::Buffer target(context, 4096, gpu::MemoryDomain::Device);
  const gpu::Buffer readback(context, 4096, gpu::MemoryDomain::Readback);
  ASSERT_NE(readback.mapped(), nullptr);
  context.submitAndWait([&](VkCommandBuffer cmd) {
    vkCmdFillBuffer(cmd, target.get(), 0, VK_WHOLE_SIZE, 0xdeadbeefu);
    gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_READ_BIT);
    const VkBufferCopy region{0, 0, 4096};
    vkCmdCopyBuffer(cmd, target.get(), readback.get(), 1, &region);
    gpu::memoryBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_ACCESS_TRANSFER_WRITE_BIT,
                       VK_PIPELINE_STAGE_HOST_BIT, VK_ACCESS_HOST_READ_BIT);
  });
  const auto* words = reinterpret_cast<const uint32_t*>(readback.mapped());
  EXPECT_EQ(words[0], 0xdeadbeefu);
  EXPECT_EQ(words[1023], 0xdeadbeefu);
}

TEST(VulkanBuffer, OversizedBufferIsAnErrorWithNumbers) {
  gpu::Context& context = test::sharedContext();
  try {
    const gpu::Buffer huge(context, context.maxAllocationSize() + 1, gpu::MemoryDomain::Device);
    FAIL() << "expected polytile::Error";
  } catch (const Error& error) {
    EXPECT_TRUE(contains(error.what(), std::to_string(context.maxAllocationSize())))
        << error.what();
  }
}

TEST(VulkanPipeline, IsBuiltOncePerContext) {
  gpu::Context& context = test::sharedContext();
  const gpu::ComputePipeline& first = context.computePipeline(
      "voxelize.comp", gpu::kVoxelizeBindingCount, sizeof(gpu::VoxelizePush));
  const gpu::ComputePipeline& again = context.computePipeline(
      "voxelize.comp", gpu::kVoxelizeBindingCount, sizeof(gpu::VoxelizePush));
  EXPECT_EQ(&first, &again);
  EXPECT_NE(first.pipeline(), VkPipeline(VK_NULL_HANDLE));
  EXPECT_EQ(first.storageBufferCount(), gpu::kVoxelizeBindingCount);
}

}  // namespace
}  // namespace polytile
