#pragma once
// The one evaluation of a grid move, shared by everything that tests or
// prices a move: the graph's allowed() and edge statistics, both Bellman
// solvers' per-cell updates, the replanner's repair and the route metrics.
// Each function is one expression, inlined into the loops that use it, so
// every caller performs the same floating-point operations in the same order
// and the solvers agree to the last bit wherever they pick the same optimal
// route. The vector kernels (detail/vector_row_kernel.inc) repeat these
// operations lane by lane with intrinsics, in the same order.
//
// Move k (= action - 1) from a cell at elevation z to its neighbour at zn:
//   rise       |dz| = |zn - z|                  (NaN when either cell is blocked or off the grid)
//   allowed    |dz| <= rise_limit               (a NaN rise fails)
//   cost       C = |dz| * (alpha_m / d) + alpha_d * d
//   candidate  C + V(next), +inf for a move that is not allowed
// and the Bellman update of a cell is the smallest candidate of its eight
// moves, its action the lowest one reaching it.

#include "detail/select.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

namespace offroad::detail {

inline constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// |dz| of a move from elevation z to zn.
inline double move_rise(double z, double zn) { return std::abs(zn - z); }

/// The rise test: |dz| <= rise_limit exactly when the rounded |dz| / d <=
/// slope_limit (GridGraph's rise_limit); false for a NaN rise.
inline bool rise_allowed(double rise, double rise_limit) { return rise <= rise_limit; }

/// C = alpha_m * |dz| / d + alpha_d * d, as rise * slope_cost + distance_cost
/// with slope_cost = alpha_m / d and distance_cost = alpha_d * d.
inline double move_cost(double rise, double slope_cost, double distance_cost) {
  return rise * slope_cost + distance_cost;
}

/// One move, evaluated.
struct MoveEval {
  bool ok;      ///< allowed (the rise test)
  double cost;  ///< C when allowed, else 0
};

/// The move from a cell at elevation z to a neighbour at zn. Branch-free, so
/// it vectorises and a move near the slope limit costs no mispredicted branch.
inline MoveEval evaluate_move(double z, double zn, double rise_limit, double slope_cost, double distance_cost) {
  const double rise = move_rise(z, zn);
  const bool ok = rise_allowed(rise, rise_limit);
  return {ok, select(ok, move_cost(rise, slope_cost, distance_cost), 0.0)};
}

/// The general move, for a vehicle whose climb and descent differ or that has
/// a side-slope limit: dz = zn - z is signed along the direction of travel; a
/// climb (dz > 0) must be within climb_limit and costs |dz| * climb_cost, any
/// other move within descent_limit at |dz| * descent_cost (alpha_m times the
/// climb or descent factor, over d), and the move needs side_ok (its side
/// slope within the side limit). |dz| <= l_up for dz > 0 and |dz| <= l_down
/// otherwise is dz <= l_up && -dz <= l_down (l >= 0), NaN failing both. With
/// equal limits and costs every operation is evaluate_move's, bit for bit. The
/// move back from zn to z is evaluate_general_move(zn, z, ...): z - zn is
/// exactly -dz.
inline MoveEval evaluate_general_move(double z, double zn, double climb_limit, double descent_limit, bool side_ok,
                                      double climb_cost, double descent_cost, double distance_cost) {
  const double dz = zn - z, rise = std::abs(dz);
  const bool up = dz > 0.0;
  const bool ok = side_ok & (rise <= select(up, climb_limit, descent_limit));
  return {ok, select(ok, move_cost(rise, select(up, climb_cost, descent_cost), distance_cost), 0.0)};
}

/// V(next) as the Bellman update takes it: vn when the move is allowed, else
/// +inf (vn is then ignored: an off-grid neighbour has none).
inline double next_value(MoveEval m, double vn) { return select(m.ok, vn, kInfinity); }

/// The candidate C + V(next) of a move (cost and next as evaluate_move and
/// next_value give them): +inf for one that is not allowed (0 + inf).
inline double candidate(double cost, double next) { return cost + next; }

/// The Bellman update over eight candidates: their minimum, as a tree (exact,
/// and no serial dependency chain).
inline double min8(const double* x) {
  const double a = std::min(x[0], x[1]), b = std::min(x[2], x[3]), c = std::min(x[4], x[5]), d = std::min(x[6], x[7]);
  return std::min(std::min(a, b), std::min(c, d));
}

/// The action of the update (1..8): the lowest one whose candidate equals
/// `best`, or 0 when best is +inf (no move leads to a finite value). No
/// branches, in the form each use compiles best to (comparisons only, so the
/// two agree exactly): for one cell (an integral Action), a mask of the ties
/// and its lowest bit; for the vector lanes of a row (a double, to fill a lane
/// beside the values), a chain of blends from the highest action down.
template <class Action>
inline Action lowest_action(const double* candidate, double best) {
  if constexpr (std::is_integral_v<Action>) {
    unsigned ties = 0;
    for (int k = 0; k < 8; ++k) ties |= static_cast<unsigned>(candidate[k] == best) << k;
    return best == kInfinity ? Action(0) : static_cast<Action>(__builtin_ctz(ties) + 1);  // best is a candidate
  } else {
    Action action = 0;
    for (int k = 7; k >= 0; --k) action = candidate[k] == best ? static_cast<Action>(k + 1) : action;
    return best == kInfinity ? Action(0) : action;
  }
}

}  // namespace offroad::detail
