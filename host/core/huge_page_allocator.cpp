#include "core/huge_page_allocator.h"

#include <cstdlib>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace polytile {

void* allocateLargeBuffer(size_t bytes, size_t alignment) {
  if (bytes < kHugePageBytes) return ::operator new(bytes, std::align_val_t(alignment));
  // A whole number of huge pages, so that the last one is not shared with other allocations
  // (and aligned_alloc's size is a multiple of its alignment, as C requires).
  const size_t rounded = (bytes + kHugePageBytes - 1) / kHugePageBytes * kHugePageBytes;
  if (rounded < bytes) throw std::bad_alloc();
  void* pointer = std::aligned_alloc(kHugePageBytes, rounded);
  if (pointer == nullptr) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  // Advice only: where the kernel has no transparent huge pages the buffer works as it is.
  madvise(pointer, rounded, MADV_HUGEPAGE);
#endif
  return pointer;
}

void freeLargeBuffer(void* pointer, size_t bytes, size_t alignment) noexcept {
  if (pointer == nullptr) return;
  if (bytes < kHugePageBytes) {
    ::operator delete(pointer, std::align_val_t(alignment));
    return;
  }
  std::free(pointer);
}

}  // namespace polytile
