#pragma once
// A branch-free select for hot loops.

#include <cstdint>
#include <cstring>

namespace offroad::detail {

/// `take ? a : b` by bit masks: a data-dependent branch here would be
/// mispredicted on every other move of a terrain near the slope limit.
inline double select(bool take, double a, double b) {
  std::uint64_t ua, ub;
  std::memcpy(&ua, &a, sizeof a);
  std::memcpy(&ub, &b, sizeof b);
  const std::uint64_t mask = std::uint64_t{0} - static_cast<std::uint64_t>(take);
  const std::uint64_t r = (ua & mask) | (ub & ~mask);
  double out;
  std::memcpy(&out, &r, sizeof out);
  return out;
}

}  // namespace offroad::detail
