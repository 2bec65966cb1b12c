#pragma once
// An allocator for large working buffers: from kHugePageBytes up, a buffer is aligned to huge
// pages and asks the kernel for transparent huge pages (madvise MADV_HUGEPAGE on Linux, where
// the default "madvise" mode gives them only to who asks), so that its first touch faults once
// per 2 MiB rather than once per 4 KiB page. Smaller buffers come from operator new as usual.
//
// On a virtual machine a page fault is expensive: on the project's 2-core reference machine the
// first touch of a 4 KiB page costs about 9 us (64 MiB: 146 ms), and with huge pages 0.35 us a
// 4 KiB page (6 ms). A stage that makes its working buffers afresh for each call (the polycube
// coordinates) spends a quarter of its time there otherwise.
#include <cstddef>
#include <new>
#include <vector>

namespace polytile {

inline constexpr size_t kHugePageBytes = size_t(2) << 20;

// `bytes` aligned to `alignment`: huge-page aligned and advised from kHugePageBytes up. Throws
// std::bad_alloc.
void* allocateLargeBuffer(size_t bytes, size_t alignment);
// Frees what allocateLargeBuffer returned for the same `bytes` and `alignment`.
void freeLargeBuffer(void* pointer, size_t bytes, size_t alignment) noexcept;

template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}
  T* allocate(size_t count) {
    if (count > size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(allocateLargeBuffer(count * sizeof(T), alignof(T)));
  }
  void deallocate(T* pointer, size_t count) noexcept {
    freeLargeBuffer(pointer, count * sizeof(T), alignof(T));
  }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept {
    return true;
  }
};

// A std::vector for per-vertex and per-triangle working arrays.
template <class T>
using LargeVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace polytile
