#include "offroad/memory.hpp"

#include <cstdint>
#include <cstdlib>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace offroad {

void advise_huge_pages(void* p, std::size_t bytes) noexcept {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  static const bool off = [] {
    const char* e = std::getenv("OFFROAD_HUGE_PAGES");
    return e != nullptr && e[0] == '0' && e[1] == '\0';
  }();
  if (off || p == nullptr || bytes < 16 * kHuge) return;
  const auto start = reinterpret_cast<std::uintptr_t>(p);
  const std::uintptr_t b = (start + kHuge - 1) & ~(kHuge - 1), e = (start + bytes) & ~(kHuge - 1);
  if (e > b) (void)madvise(reinterpret_cast<void*>(b), e - b, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

}  // namespace offroad
