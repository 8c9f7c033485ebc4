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

/// The Bellman updates, in place, of the n cells (r, c0 + j), j < n, of an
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
/// operations. Returns the cells updated (n).
int update_row(const MoveCosts& mc, double* v, Index r, Index c0, int n, int bit0, std::uint64_t marked,
               RowUpdate& out);
/// update_row of the level in use for the symmetric or the general kernels, to call without the dispatch.
using UpdateRow = int (*)(const MoveCosts&, double*, Index, Index, int, int, std::uint64_t, RowUpdate&);
UpdateRow update_row_kernel(bool general);

/// The policy pass's interior rows: best_move of each cell (r, c), c0 <= c <
/// c1, 0 < r < rows - 1, 0 < c0, c1 < cols; the action as a double.
void interior_row(const MoveCosts& mc, const double* v, Index r, Index c0, Index c1, double* best, double* action);
/// The same with the general kernels.
void interior_row_general(const MoveCosts& mc, const double* v, Index r, Index c0, Index c1, double* best,
                          double* action);

}  // namespace offroad::detail
