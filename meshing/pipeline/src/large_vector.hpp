// Internal to the pipeline (meshing/pipeline/src): a std::vector allocator for big arrays.
#pragma once

#include <cstddef>
#include <cstdint>
#include <limits>
#include <new>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace ta::meshing {

// Allocates big arrays that are read at scattered places (from one huge
// page up) in transparent huge pages where Linux offers them on request
// (madvise mode): the decimator's per-vertex and per-corner arrays, the
// shadow filter's directions. Past ~100k points, with 4 KiB pages nearly
// every such read also misses the TLB; 2 MiB pages cover these arrays with
// a few dozen entries (about 90 MB at 500k points). Smaller arrays, other
// systems and sanitizer builds use the ordinary heap. The mapping is exactly
// the array's pages (no huge page is rounded up past its end), so the
// resident size is what the array touches, as with the heap.
template <class T>
struct LargeAllocator {
  using value_type = T;
  LargeAllocator() = default;
  template <class U>
  explicit LargeAllocator(const LargeAllocator<U>&) {}

  static constexpr std::size_t kHugePage = std::size_t{2} << 20;
  static constexpr std::size_t kPage = 4096;
#if defined(__linux__) && !defined(__SANITIZE_ADDRESS__)
  static constexpr bool kMapped = true;
#else
  static constexpr bool kMapped = false;
#endif
  static bool mapped(std::size_t bytes) {
    return kMapped && bytes >= kHugePage;
  }
  static std::size_t pages(std::size_t bytes) {
    return (bytes + kPage - 1) / kPage * kPage;
  }

  T* allocate(std::size_t n) {
    if (n > std::numeric_limits<std::size_t>::max() / sizeof(T)) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    if (!mapped(bytes))
      return static_cast<T*>(::operator new (bytes, std::align_val_t{alignof(T)}));
#if defined(__linux__)
    // Map a huge page more than asked, keep a 2 MiB-aligned run of the
    // array's own pages, give the rest back.
    const std::size_t len = pages(bytes);
    void* raw =
        mmap(nullptr, len + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    auto* base = static_cast<char*>(raw);
    const auto addr = reinterpret_cast<std::uintptr_t>(base);
    char* start = base + ((kHugePage - addr % kHugePage) % kHugePage);
    if (start > base) munmap(base, static_cast<std::size_t>(start - base));
    char* end = start + len;
    char* map_end = base + len + kHugePage;
    if (map_end > end) munmap(end, static_cast<std::size_t>(map_end - end));
    // Advice only: without it (or with THP off) the pages are ordinary ones.
    (void)madvise(start, len, MADV_HUGEPAGE);
    return reinterpret_cast<T*>(start);
#else
    return nullptr;
#endif
  }
  void deallocate(T* p, std::size_t n) noexcept {
    const std::size_t bytes = n * sizeof(T);
    if (!mapped(bytes)) {
      ::operator delete (p, std::align_val_t{alignof(T)});
      return;
    }
#if defined(__linux__)
    munmap(p, pages(bytes));
#endif
  }
  friend bool operator==(const LargeAllocator&, const LargeAllocator&) {
    return true;
  }
};
template <class T>
using LargeVector = std::vector<T, LargeAllocator<T>>;

}  // namespace ta::meshing
