#pragma once
/// \file memory.hpp
/// Memory for grid-sized arrays.

#include <cstddef>
#include <new>

namespace offroad {

/// Asks Linux to back the 2 MiB pages inside [p, p + bytes) with transparent
/// huge pages (the "madvise" setting of /sys/kernel/mm/transparent_hugepage),
/// for memory not yet touched: a solve's random reads of a grid of millions of
/// cells then miss the TLB far less (one entry per 2 MiB, not per 4 KiB).
/// Arrays under 32 MiB (4 million doubles; at 1000 x 1000 the advice showed
/// no gain) are left alone, and OFFROAD_HUGE_PAGES=0 (read once)
/// turns the advice off; elsewhere, or if the kernel declines, nothing changes.
void advise_huge_pages(void* p, std::size_t bytes) noexcept;

/// A std::allocator that advises huge pages for large arrays (advise_huge_pages)
/// before their elements are first written.
template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() noexcept = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}  // NOLINT(google-explicit-constructor)
  T* allocate(std::size_t n) {
    void* p = ::operator new(n * sizeof(T));
    advise_huge_pages(p, n * sizeof(T));
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { ::operator delete(p); }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept { return true; }
  template <class U>
  bool operator!=(const HugePageAllocator<U>&) const noexcept { return false; }
};

}  // namespace offroad
