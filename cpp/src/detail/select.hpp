#pragma once
// Helpers for hot loops: a branch-free select, and per-CPU clones of loops
// that vectorise.

#include <cstdint>
#include <cstring>

// OFFROAD_VECTOR_CLONES before a function: an AVX2 clone beside the baseline
// one, picked when the library loads (GCC on x86-64). Left out under the
// sanitizers, whose runtimes are not ready when the clones are resolved.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__) && !defined(__SANITIZE_THREAD__) && \
    !defined(__SANITIZE_ADDRESS__)
#define OFFROAD_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
// The same with an AVX-512 clone too, for loops only the general kernels run (the side-slope mask, the
// general edge statistics): the paper's symmetric kernels keep their clones.
#define OFFROAD_WIDE_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#else
#define OFFROAD_VECTOR_CLONES
#define OFFROAD_WIDE_CLONES
#endif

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

/// The set bits of x, inline (the baseline x86-64 has no popcnt instruction, and
/// __builtin_popcountll would call into libgcc).
inline int popcount64(std::uint64_t x) {
  x = x - ((x >> 1) & 0x5555555555555555ull);
  x = (x & 0x3333333333333333ull) + ((x >> 2) & 0x3333333333333333ull);
  x = (x + (x >> 4)) & 0x0F0F0F0F0F0F0F0Full;
  return static_cast<int>((x * 0x0101010101010101ull) >> 56);
}

}  // namespace offroad::detail
