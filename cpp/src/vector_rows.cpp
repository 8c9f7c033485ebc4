// The vector kernels (detail/vector_rows.hpp), built three times: for
// AVX-512, for AVX2 and portably, each inside its own namespace and `#pragma
// GCC target`, so that no inline function of one instruction set can stand in
// for another's at link time. x86-64 only for the first two; elsewhere the
// portable kernels are the only ones.

#include "detail/vector_rows.hpp"

#include "offroad/build_info.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define OFFROAD_X86_KERNELS 1
#include <immintrin.h>
#endif

// GCC 12's AVX-512 headers trip -Wmaybe-uninitialized on their own undefined vectors.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

namespace offroad::detail {

namespace {

// The moves' constants of a row, in the order the kernels read them.
struct RowConstants {
  Index offset[8], padded_offset[8];
  double limit[8], slope_cost[8], distance_cost[8], descent_limit[8], descent_cost[8];
  explicit RowConstants(const MoveCosts& mc) {
    for (int k = 0; k < 8; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      offset[k] = mc.offset[kk];
      padded_offset[k] = mc.padded_offset[kk];
      limit[k] = mc.rise_limit[kk];
      slope_cost[k] = mc.slope_cost[kk];
      distance_cost[k] = mc.distance_cost[kk];
      descent_limit[k] = mc.descent_limit[kk];
      descent_cost[k] = mc.descent_cost[kk];
    }
  }
};

// The side-slope bits of a row without a side limit: every move.
alignas(64) constexpr std::uint8_t kAllMoves[64] = {
    0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
    0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
    0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF,
    0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF};

// update_row's working rows (64 cells at most).
struct RowScratch {
  alignas(64) double cost[8][64];  // each move's cost, +inf where it is not allowed
  alignas(64) double old[64];      // the values before
  alignas(64) double base[64];     // step 1: the Bellman update, or the old value if lower
  alignas(64) double left[64], right[64];
  double final[66];                // the values after, with the cells either side of the row
};

// One lane: the portable kernels, and the tail of a row in the others.
struct Single {
  using D = double;
  using M = bool;
  using S = unsigned;  // the cell's side-slope bits
  static constexpr int W = 1;
  static D load(const double* p) { return *p; }
  static void store(double* p, D x) { *p = x; }
  static D set1(double x) { return x; }
  static D sub(D a, D b) { return a - b; }
  static D abs(D a) { return std::abs(a); }
  static D mul(D a, D b) { return a * b; }
  static D add(D a, D b) { return a + b; }
  static M le(D a, D b) { return a <= b; }
  static M lt(D a, D b) { return a < b; }
  static M eq(D a, D b) { return a == b; }
  static D blend(M m, D a, D b) { return select(m, a, b); }
  static D min(D a, D b) { return std::min(a, b); }
  static M both(M a, M b) { return a & b; }
  static bool any(M m) { return m; }
  static unsigned bits(M m) { return m; }
  static double least(D a) { return a; }
  static S side_load(const std::uint8_t* p) { return *p; }
  static M side_bit(S s, int k) { return ((s >> k) & 1u) != 0; }
};

}  // namespace

// ---- portable ----------------------------------------------------------------
namespace kernels_portable {
namespace {
using Lanes = Single;
#include "detail/vector_row_kernel.inc"
}  // namespace
}  // namespace kernels_portable

#ifdef OFFROAD_X86_KERNELS
// ---- AVX2 --------------------------------------------------------------------
#pragma GCC push_options
#pragma GCC target("avx2")
namespace kernels_avx2 {
namespace {
struct Lanes {
  using D = __m256d;
  using M = __m256d;  // all ones in the lanes where true
  using S = __m256i;  // the cells' side-slope bits, one per 64-bit lane
  static constexpr int W = 4;
  static D load(const double* p) { return _mm256_loadu_pd(p); }
  static void store(double* p, D x) { _mm256_storeu_pd(p, x); }
  static D set1(double x) { return _mm256_set1_pd(x); }
  static D sub(D a, D b) { return _mm256_sub_pd(a, b); }
  static D abs(D a) { return _mm256_andnot_pd(_mm256_set1_pd(-0.0), a); }
  static D mul(D a, D b) { return _mm256_mul_pd(a, b); }
  static D add(D a, D b) { return _mm256_add_pd(a, b); }
  static M le(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_LE_OQ); }
  static M lt(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_LT_OQ); }
  static M eq(D a, D b) { return _mm256_cmp_pd(a, b, _CMP_EQ_OQ); }
  static D blend(M m, D a, D b) { return _mm256_blendv_pd(b, a, m); }
  static D min(D a, D b) { return _mm256_min_pd(a, b); }  // no NaN here: min is exact either way
  static M both(M a, M b) { return _mm256_and_pd(a, b); }
  static bool any(M m) { return _mm256_movemask_pd(m) != 0; }
  static unsigned bits(M m) { return static_cast<unsigned>(_mm256_movemask_pd(m)); }
  static double least(D a) {
    const __m128d h = _mm_min_pd(_mm256_castpd256_pd128(a), _mm256_extractf128_pd(a, 1));
    return _mm_cvtsd_f64(_mm_min_sd(h, _mm_unpackhi_pd(h, h)));
  }
  static S side_load(const std::uint8_t* p) {
    int four;
    std::memcpy(&four, p, sizeof four);
    return _mm256_cvtepu8_epi64(_mm_cvtsi32_si128(four));
  }
  static M side_bit(S s, int k) {
    const __m256i bit = _mm256_set1_epi64x(std::int64_t{1} << k);
    return _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(s, bit), bit));
  }
};
#include "detail/vector_row_kernel.inc"
}  // namespace
}  // namespace kernels_avx2
#pragma GCC pop_options

// ---- AVX-512 -----------------------------------------------------------------
#pragma GCC push_options
#pragma GCC target("avx512f,avx512dq,avx512vl,avx512bw")
namespace kernels_avx512 {
namespace {
struct Lanes {
  using D = __m512d;
  using M = __mmask8;
  using S = __m512i;
  static constexpr int W = 8;
  static D load(const double* p) { return _mm512_loadu_pd(p); }
  static void store(double* p, D x) { _mm512_storeu_pd(p, x); }
  static D set1(double x) { return _mm512_set1_pd(x); }
  static D sub(D a, D b) { return _mm512_sub_pd(a, b); }
  static D abs(D a) { return _mm512_abs_pd(a); }
  static D mul(D a, D b) { return _mm512_mul_pd(a, b); }
  static D add(D a, D b) { return _mm512_add_pd(a, b); }
  static M le(D a, D b) { return _mm512_cmp_pd_mask(a, b, _CMP_LE_OQ); }
  static M lt(D a, D b) { return _mm512_cmp_pd_mask(a, b, _CMP_LT_OQ); }
  static M eq(D a, D b) { return _mm512_cmp_pd_mask(a, b, _CMP_EQ_OQ); }
  static D blend(M m, D a, D b) { return _mm512_mask_blend_pd(m, b, a); }
  static D min(D a, D b) { return _mm512_min_pd(a, b); }
  static M both(M a, M b) { return static_cast<M>(a & b); }
  static bool any(M m) { return m != 0; }
  static unsigned bits(M m) { return m; }
  static double least(D a) { return _mm512_reduce_min_pd(a); }
  static S side_load(const std::uint8_t* p) {
    return _mm512_cvtepu8_epi64(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(p)));
  }
  static M side_bit(S s, int k) { return _mm512_test_epi64_mask(s, _mm512_set1_epi64(std::int64_t{1} << k)); }
};
#include "detail/vector_row_kernel.inc"
}  // namespace
}  // namespace kernels_avx512
#pragma GCC pop_options
#endif

// ---- dispatch ----------------------------------------------------------------
SimdLevel simd_supported() {
  static const SimdLevel level = [] {
#ifdef OFFROAD_X86_KERNELS
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
        __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw"))
      return SimdLevel::avx512;
    if (__builtin_cpu_supports("avx2")) return SimdLevel::avx2;
#endif
    return SimdLevel::portable;
  }();
  return level;
}

const char* simd_name(SimdLevel level) {
  switch (level) {
    case SimdLevel::avx512: return "avx512";
    case SimdLevel::avx2: return "avx2";
    default: return "portable";
  }
}

namespace {
std::atomic<int> g_simd_set{-1};   // set_kernels(): a level, or -1 for the environment's
std::atomic<int> g_dense_set{0};   // set_kernels(): a threshold, or 0 for the default

SimdLevel parse_level(const std::string& s, const char* what) {
  if (s == "portable") return SimdLevel::portable;
  if (s == "avx2") return SimdLevel::avx2;
  if (s == "avx512") return SimdLevel::avx512;
  throw std::invalid_argument(std::string(what) + "'" + s + "': expected portable, avx2 or avx512");
}

int parse_dense(long n, const std::string& text, const char* what) {
  if (n < 1 || n > 65)
    throw std::invalid_argument(std::string(what) + "'" + text + "': expected a whole number from 1 to 65");
  return static_cast<int>(n);
}
}  // namespace

SimdLevel simd_level() {
  const int set = g_simd_set.load(std::memory_order_relaxed);
  if (set >= 0) return std::min(static_cast<SimdLevel>(set), simd_supported());
  static const SimdLevel level = [] {
    const char* env = std::getenv("OFFROAD_SIMD");
    if (env == nullptr || *env == '\0') return simd_supported();
    return std::min(parse_level(env, "OFFROAD_SIMD="), simd_supported());
  }();
  return level;
}

int dense_rows() {
  const int set = g_dense_set.load(std::memory_order_relaxed);
  if (set > 0) return set;
  static const int from_env = [] {
    const char* env = std::getenv("OFFROAD_DENSE_ROWS");
    if (env == nullptr || *env == '\0') return 0;
    char* end = nullptr;
    const long n = std::strtol(env, &end, 10);
    return parse_dense(*end == '\0' ? n : 0, env, "OFFROAD_DENSE_ROWS=");
  }();
  if (from_env > 0) return from_env;
  // measured on the reference problem (bench/bench_route.py --kernels)
  return simd_level() == SimdLevel::portable ? 16 : 8;
}

namespace {
// Each level's kernels, [0] symmetric and [1] general.
struct RowKernels {
  UpdateRow update[2];
  PolicyRow policy[2];
};
const RowKernels& row_kernels() {
#ifdef OFFROAD_X86_KERNELS
  static const RowKernels avx512{
      {&kernels_avx512::update_row_symmetric, &kernels_avx512::update_row_general},
      {&kernels_avx512::interior_row_lanes, &kernels_avx512::interior_row_general_lanes}};
  static const RowKernels avx2{{&kernels_avx2::update_row_symmetric, &kernels_avx2::update_row_general},
                               {&kernels_avx2::interior_row_lanes, &kernels_avx2::interior_row_general_lanes}};
  switch (simd_level()) {
    case SimdLevel::avx512: return avx512;
    case SimdLevel::avx2: return avx2;
    default: break;
  }
#endif
  static const RowKernels portable{
      {&kernels_portable::update_row_symmetric, &kernels_portable::update_row_general},
      {&kernels_portable::interior_row_lanes, &kernels_portable::interior_row_general_lanes}};
  return portable;
}
}  // namespace

UpdateRow update_row_kernel(bool general) { return row_kernels().update[general ? 1 : 0]; }
PolicyRow policy_row_kernel(bool general) { return row_kernels().policy[general ? 1 : 0]; }

}  // namespace offroad::detail

namespace offroad {

std::string simd_level() { return detail::simd_name(detail::simd_level()); }
std::string simd_supported() { return detail::simd_name(detail::simd_supported()); }

void set_kernels(const std::string& simd, int dense_rows) {
  const int level = simd.empty() ? -1 : static_cast<int>(detail::parse_level(simd, "simd="));
  const int dense = dense_rows == 0 ? 0 : detail::parse_dense(dense_rows, std::to_string(dense_rows), "dense_rows=");
  detail::g_simd_set.store(level, std::memory_order_relaxed);
  detail::g_dense_set.store(dense, std::memory_order_relaxed);
}

}  // namespace offroad
