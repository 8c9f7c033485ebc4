#pragma once
// Large work arrays. A solve on a 1000 x 1000 grid writes tens of megabytes of
// fresh memory, and with 4 KiB pages the page faults are a visible part of it
// (measured here: 3.4 ms to fill a fresh 8 MiB array, 0.7 ms with huge pages).
// Linux gives transparent huge pages (2 MiB) to memory that asks for them.

#include <cstddef>
#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace offroad::detail {

inline constexpr std::size_t kHugePage = std::size_t{2} << 20;

/// Asks for huge pages on the whole 2 MiB pages inside [p, p + bytes), before
/// they are first touched. A hint: nothing changes where it is not supported.
inline void prefer_huge_pages(void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const auto begin = (reinterpret_cast<std::uintptr_t>(p) + kHugePage - 1) & ~(kHugePage - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(kHugePage - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

}  // namespace offroad::detail
