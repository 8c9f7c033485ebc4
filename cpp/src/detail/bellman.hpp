#pragma once
// Pieces shared by the two Bellman solvers and the route metrics. All of them
// evaluate a move's cost with the one expression in MoveCosts::cost, so the
// solvers agree to the last bit wherever they pick the same optimal route.

#include "offroad/route_planner.hpp"

#include "detail/select.hpp"

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

namespace offroad::detail {

/// The moves and their costs for one graph and one pair of weights, laid out
/// for the hot loops. Elevations are the graph's padded copy: NaN on blocked
/// cells and around the grid, so a move towards them fails the rise test.
struct MoveCosts {
  const double* zp;
  Index rows, cols, padded_cols;
  std::array<Index, 8> offset{}, padded_offset{};
  std::array<double, 8> rise_limit{};
  std::array<double, 8> slope_cost{};     // alpha_m / d
  std::array<double, 8> distance_cost{};  // alpha_d * d

  MoveCosts(const GridGraph& g, const CostWeights& w)
      : zp(g.padded_elevation()), rows(g.rows()), cols(g.cols()), padded_cols(g.cols() + 2) {
    for (int a = 1; a <= 8; ++a) {
      const auto k = static_cast<std::size_t>(a - 1);
      offset[k] = g.offset(a);
      padded_offset[k] = g.padded_offset(a);
      rise_limit[k] = g.rise_limit(a);
      slope_cost[k] = w.alpha_m / g.length(a);
      distance_cost[k] = w.alpha_d * g.length(a);
    }
  }
  Index padded(Index r, Index c) const { return (r + 1) * padded_cols + c + 1; }
  /// C = alpha_m * |dz| / d + alpha_d * d of move k (= action - 1) with rise |dz|.
  double cost(double rise, int k) const {
    return rise * slope_cost[static_cast<std::size_t>(k)] + distance_cost[static_cast<std::size_t>(k)];
  }
};

/// The eight moves of cell (r, c): cost[k] = C(s, a) and next[k] = V(s_a)
/// for action a = k + 1, with next = +inf and cost = 0 for a move that is not
/// allowed. Returns the allowed moves (bit k for action k + 1); 0 for a
/// blocked cell.
inline unsigned gather_moves(const MoveCosts& mc, const double* v, Index r, Index c, double* cost, double* next) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  const Index i = r * mc.cols + c, p = mc.padded(r, c);
  const double zi = mc.zp[p];
  unsigned allowed = 0;
  if (zi != zi) {  // NaN: a blocked cell
    for (int k = 0; k < 8; ++k) cost[k] = 0.0, next[k] = inf;
    return 0;
  }
  if (r > 0 && c > 0 && r + 1 < mc.rows && c + 1 < mc.cols) {
    // Every neighbour exists: all eight without branches (a data-dependent
    // branch here is mispredicted on every other move near the slope limit).
    for (int k = 0; k < 8; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const double rise = std::abs(mc.zp[p + mc.padded_offset[kk]] - zi);
      const bool ok = rise <= mc.rise_limit[kk];  // NaN rise (blocked neighbour) fails
      cost[k] = select(ok, mc.cost(rise, k), 0.0);
      next[k] = select(ok, v[i + mc.offset[kk]], inf);
      allowed |= static_cast<unsigned>(ok) << k;
    }
  } else {
    for (int k = 0; k < 8; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const double rise = std::abs(mc.zp[p + mc.padded_offset[kk]] - zi);
      const bool ok = rise <= mc.rise_limit[kk];  // off the grid: NaN, and V is not read
      cost[k] = ok ? mc.cost(rise, k) : 0.0;
      next[k] = ok ? v[i + mc.offset[kk]] : inf;
      allowed |= static_cast<unsigned>(ok) << k;
    }
  }
  return allowed;
}

/// The smallest of eight values, as a tree (no serial dependency chain).
inline double min8(const double* x) {
  const double a = std::min(x[0], x[1]), b = std::min(x[2], x[3]), c = std::min(x[4], x[5]), d = std::min(x[6], x[7]);
  return std::min(std::min(a, b), std::min(c, d));
}

/// The Bellman update of cell (r, c), min_a C(s, a) + V(s_a), and its action:
/// 1..8, the lowest on ties; +inf and 0 when no move leads to a finite value.
inline double best_move(const MoveCosts& mc, const double* v, Index r, Index c, std::uint8_t& action) {
  double cost[8], next[8], candidate[8];
  gather_moves(mc, v, r, c, cost, next);
  for (int k = 0; k < 8; ++k) candidate[k] = cost[k] + next[k];
  const double best = min8(candidate);
  action = 0;
  if (best == std::numeric_limits<double>::infinity()) return best;
  unsigned ties = 0;
  for (int k = 0; k < 8; ++k) ties |= static_cast<unsigned>(candidate[k] == best) << k;
  action = static_cast<std::uint8_t>(__builtin_ctz(ties) + 1);  // best is one of the candidates
  return best;
}

/// One full pass over the grid: the greedy policy of V, and whether V already
/// satisfies the Bellman equation everywhere. Cells where a move improves V are
/// lowered and listed in `improved` (empty at the fixed point).
void policy_pass(const MoveCosts& mc, Index goal, double* values, std::uint8_t* policy, std::vector<Index>& improved);

/// The solvers; `values` comes in as +inf everywhere but 0 at the goal.
void value_iteration(const MoveCosts& mc, Index goal, double* values, std::uint8_t* policy, std::int64_t& iterations,
                     std::int64_t& cell_updates, std::int64_t& full_passes);
void dijkstra(const MoveCosts& mc, Index goal, double* values, std::int64_t& settled, std::int64_t& relaxed);

}  // namespace offroad::detail
