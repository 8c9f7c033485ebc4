#include "offroad/memory.hpp"

#include <doctest/doctest.h>

#include <cstdint>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace {
// The transparent huge page setting ("always", "madvise" or "never"; "" when the file is missing).
std::string thp_setting() {
  std::ifstream f("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string line;
  std::getline(f, line);
  const auto open = line.find('['), close = line.find(']');
  return open == std::string::npos || close == std::string::npos ? "" : line.substr(open + 1, close - open - 1);
}

// AnonHugePages (kB) of the mapping of /proc/self/smaps that holds address p.
long huge_kib_at(const void* p) {
  std::ifstream f("/proc/self/smaps");
  const auto a = reinterpret_cast<std::uintptr_t>(p);
  std::string line;
  bool inside = false;
  while (std::getline(f, line)) {
    std::uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream head(line);
    if (head >> std::hex >> lo >> dash >> hi && dash == '-') {
      inside = lo <= a && a < hi;
      continue;
    }
    if (inside && line.rfind("AnonHugePages:", 0) == 0) return std::stol(line.substr(14));
  }
  return -1;
}
}  // namespace

TEST_CASE("grid-sized arrays ask for huge pages before they are written") {
  std::vector<double, offroad::HugePageAllocator<double>> big(std::size_t{16} << 20, 1.5);  // 128 MiB
  double sum = 0.0;
  for (std::size_t i = 0; i < big.size(); i += 4096) sum += big[i];
  CHECK(sum == doctest::Approx(1.5 * double(big.size() / 4096)));
  // small arrays are left alone, and other element types work
  std::vector<std::uint8_t, offroad::HugePageAllocator<std::uint8_t>> small(100, 7);
  CHECK(small[99] == 7);
  const std::string setting = thp_setting();
  if (setting == "madvise" || setting == "always") {
    // the kernel may decline (fragmented memory), so this is a warning, not a failure
    WARN(huge_kib_at(big.data() + big.size() / 2) > 0);
  }
}
