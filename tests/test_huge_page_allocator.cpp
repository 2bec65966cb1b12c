// The working-buffer allocator (host/core/huge_page_allocator.h): buffers from kHugePageBytes up
// start on a huge-page boundary (so that the kernel can back them with huge pages), smaller ones
// come from operator new; both hold what is written and free cleanly (the sanitizer build checks
// the pairing).
#include <cstdint>
#include <numeric>

#include <gtest/gtest.h>

#include "core/huge_page_allocator.h"

namespace polytile {
namespace {

TEST(HugePageAllocator, LargeBuffersStartOnAHugePage) {
  LargeVector<double> large(kHugePageBytes / sizeof(double) + 3);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(large.data()) % kHugePageBytes, 0u);
  std::iota(large.begin(), large.end(), 0.0);
  EXPECT_EQ(large.back(), double(large.size() - 1));
  large.resize(3 * large.size());  // reallocates: frees the first buffer as it was allocated
  EXPECT_EQ(reinterpret_cast<uintptr_t>(large.data()) % kHugePageBytes, 0u);
  EXPECT_EQ(large[5], 5.0);
}

TEST(HugePageAllocator, SmallBuffersKeepTheirAlignment) {
  struct alignas(64) Wide {
    double values[8];
  };
  LargeVector<Wide> small(10);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(small.data()) % alignof(Wide), 0u);
  small[9].values[7] = 1.5;
  EXPECT_EQ(small[9].values[7], 1.5);
  LargeVector<uint8_t> empty;
  EXPECT_TRUE(empty.empty());
}

TEST(HugePageAllocator, AbsurdCountsThrow) {
  HugePageAllocator<double> allocator;
  EXPECT_THROW((void)allocator.allocate(size_t(-1) / 4), std::bad_array_new_length);
}

}  // namespace
}  // namespace polytile
