#pragma once
// The vector kernels of value iteration: the Bellman updates of a row of
// cells at once, several cells per instruction, built for three instruction
// sets (AVX-512, AVX2 and a portable one, one cell at a time) and chosen when
// first used: the widest the CPU has, or the one OFFROAD_SIMD names. Every
// move is evaluated with evaluate_move's operations in its order (IEEE
// subtraction, absolute value, comparison, multiplication and addition, no
// fused multiply-add), and minima are exact, so every kernel gives every
// value bit for bit.

#include "detail/bellman.hpp"

#include <cstdint>

namespace offroad::detail {

/// The instruction sets the vector kernels are built for.
enum class SimdLevel : int { portable = 0, avx2 = 1, avx512 = 2 };

/// The widest level this CPU runs.
SimdLevel simd_supported();
/// The level in use: simd_supported(), or the one OFFROAD_SIMD names
/// ("portable", "avx2" or "avx512"; a level wider than the CPU runs is
/// lowered to what it runs). Throws std::invalid_argument for another value.
SimdLevel simd_level();
/// "portable", "avx2" or "avx512".
const char* simd_name(SimdLevel level);
/// How many marked cells make a tile row be updated whole by update_row: set
/// by set_kernels() or OFFROAD_DENSE_ROWS (1 to 65, 65: never), else measured
/// per level on the reference problem (bench/bench_route.py).
int dense_rows();

/// What update_row did.
struct RowUpdate {
  std::uint64_t changed{0};     ///< bit b: the cell at bit b dropped
  std::uint64_t lowered[8]{};   ///< bit b of [k]: the update of that cell's neighbour across move k is lowered
  double least{kInfinity};      ///< the lowest value a cell dropped to
};

/// update_row: the Bellman updates, in place, of the n cells (r, c0 + j), j < n, of an
/// interior row (0 < r < rows - 1) whose cells are all interior (0 < c0,
/// c0 + n < cols), with the kernels mc.general names. Cell c0 + j is bit bit0 + j
/// of `marked` and of `out` (bit0 + n <= 64); `out` is added to.
///  1. Each group of the vector width with a cell set in `marked` takes its
///     Bellman update from the values as they are (a group without one keeps
///     its values: no neighbour of theirs changed since they were last
///     updated);
///  2. then every cell takes the cheapest of that and the routes along the
///     row by east and west moves (two scans);
///  3. the cells that dropped are written, and the neighbours whose update
///     that lowers are marked as update_cell marks them: the cost of the
///     neighbour's move back + V below the neighbour's value, for an allowed
///     move back.
/// Every step forms a candidate cost + V with the Bellman update's
/// operations. Returns the cells updated (n). Called as
/// update_row(mc, v, r, c0, n, bit0, marked, out).
using UpdateRow = int (*)(const MoveCosts&, double*, Index, Index, int, int, std::uint64_t, RowUpdate&);
/// The row update of the level in use, with the symmetric or the general kernels.
UpdateRow update_row_kernel(bool general);

/// The policy pass's interior rows: best_move of each cell (r, c), c0 <= c <
/// c1, 0 < r < rows - 1, 0 < c0, c1 < cols, written to best[c - c0] and, the
/// action as a double, action[c - c0]. Called as
/// policy_row(mc, v, r, c0, c1, best, action).
using PolicyRow = void (*)(const MoveCosts&, const double*, Index, Index, Index, double*, double*);
/// The policy row of the level in use, with the symmetric or the general kernels.
PolicyRow policy_row_kernel(bool general);

}  // namespace offroad::detail
