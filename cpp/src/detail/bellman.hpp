#pragma once
// Pieces shared by the two Bellman solvers, the replanner and the route
// metrics. Every move is evaluated with detail/move.hpp's evaluate_move (the
// interior rows of the closing pass call it per lane, everything else through
// evaluate_moves below), so the solvers agree to the last bit wherever they
// pick the same optimal route.

#include "offroad/route_planner.hpp"

#include "detail/graph_access.hpp"
#include "detail/move.hpp"

#include <array>
#include <cstdint>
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
      : zp(GraphAccess::padded_elevation(g)), rows(g.rows()), cols(g.cols()), padded_cols(GraphAccess::padded_cols(g)) {
    for (int a = 1; a <= 8; ++a) {
      const auto k = static_cast<std::size_t>(a - 1);
      offset[k] = g.offset(a);
      padded_offset[k] = GraphAccess::padded_offset(g, a);
      rise_limit[k] = GraphAccess::rise_limit(g, a);
      slope_cost[k] = w.alpha_m / g.length(a);
      distance_cost[k] = w.alpha_d * g.length(a);
    }
  }
  Index padded(Index r, Index c) const { return (r + 1) * padded_cols + c + 1; }
  /// C of move k (= action - 1) with rise |dz| (move_cost).
  double cost(double rise, int k) const {
    const auto kk = static_cast<std::size_t>(k);
    return move_cost(rise, slope_cost[kk], distance_cost[kk]);
  }
  /// Move k from a cell at elevation z to a neighbour at zn (evaluate_move).
  MoveEval move(int k, double z, double zn) const {
    const auto kk = static_cast<std::size_t>(k);
    return evaluate_move(z, zn, rise_limit[kk], slope_cost[kk], distance_cost[kk]);
  }
};

/// The eight moves of one cell, evaluated: for action a = k + 1, cost[k] =
/// C(s, a), next[k] = V(s_a) and candidate[k] = C + V(s_a), with cost 0 and
/// next and candidate +inf for a move that is not allowed; bit k of `allowed`
/// set for each allowed move (none for a blocked cell). Moves and costs are
/// symmetric, so candidate(cost[k], V(s)) is the candidate the neighbour's own
/// update forms for its move back to s.
struct CellMoves {
  double cost[8], next[8], candidate[8];
  unsigned allowed;
};

/// The moves of cell i (padded index p) from the values v, every neighbour
/// on the grid (all eight V are read, with no branch).
inline void evaluate_inner_moves(const MoveCosts& mc, const double* v, Index i, Index p, CellMoves& m) {
  const double zi = mc.zp[p];
  unsigned allowed = 0;
  for (int k = 0; k < 8; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const MoveEval e = mc.move(k, zi, mc.zp[p + mc.padded_offset[kk]]);
    m.cost[k] = e.cost;
    m.next[k] = next_value(e, v[i + mc.offset[kk]]);
    m.candidate[k] = candidate(e.cost, m.next[k]);
    allowed |= static_cast<unsigned>(e.ok) << k;
  }
  m.allowed = allowed;
}

/// The same on the grid's edge: off the grid the elevation is NaN, so those
/// moves fail, but their V does not exist and is not read. The same
/// operations with branches in place of the selects (edge cells are few; the
/// compiler would merge two identical forms, and the inner cells would then
/// wait for the rise test before reading V).
inline void evaluate_edge_moves(const MoveCosts& mc, const double* v, Index i, Index p, CellMoves& m) {
  const double zi = mc.zp[p];
  unsigned allowed = 0;
  for (int k = 0; k < 8; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const double rise = move_rise(zi, mc.zp[p + mc.padded_offset[kk]]);
    const bool ok = rise_allowed(rise, mc.rise_limit[kk]);
    m.cost[k] = ok ? mc.cost(rise, k) : 0.0;
    m.next[k] = ok ? v[i + mc.offset[kk]] : kInfinity;
    m.candidate[k] = candidate(m.cost[k], m.next[k]);
    allowed |= static_cast<unsigned>(ok) << k;
  }
  m.allowed = allowed;
}

/// The moves of cell (r, c) from the values v.
inline void evaluate_moves(const MoveCosts& mc, const double* v, Index r, Index c, CellMoves& m) {
  const Index i = r * mc.cols + c, p = mc.padded(r, c);
  if (r > 0 && c > 0 && r + 1 < mc.rows && c + 1 < mc.cols)
    evaluate_inner_moves(mc, v, i, p, m);
  else
    evaluate_edge_moves(mc, v, i, p, m);
}

/// The Bellman update of cell (r, c), min_a C(s, a) + V(s_a), and its action:
/// 1..8, the lowest on ties; +inf and 0 when no move leads to a finite value.
inline double best_move(const MoveCosts& mc, const double* v, Index r, Index c, std::uint8_t& action) {
  CellMoves m;
  evaluate_moves(mc, v, r, c, m);
  const double best = min8(m.candidate);
  action = static_cast<std::uint8_t>(lowest_action<int>(m.candidate, best));
  return best;
}

/// One full pass over the grid: the greedy policy of V, and whether V already
/// satisfies the Bellman equation everywhere. Cells where a move improves V are
/// lowered and listed in `improved` (empty at the fixed point).
void policy_pass(const MoveCosts& mc, const std::vector<Index>& goals, double* values, std::uint8_t* policy,
                 std::vector<Index>& improved);

/// The solvers; `values` comes in as +inf everywhere but 0 at the goals.
void value_iteration(const MoveCosts& mc, const std::vector<Index>& goals, double* values, std::uint8_t* policy, std::int64_t& iterations,
                     std::int64_t& cell_updates, std::int64_t& full_passes);
/// The same from any upper bounds `values` (each the cost of a real path, or
/// +inf), with the updates started around the `seeds`: the cells whose value
/// the caller set or changed (the goals, a tile's halo). The closing full pass
/// catches any cell the seeds miss.
void value_iteration(const MoveCosts& mc, const std::vector<Index>& goals, const std::vector<Index>& seeds,
                     double* values, std::uint8_t* policy, std::int64_t& iterations, std::int64_t& cell_updates,
                     std::int64_t& full_passes);
/// Only the marked sweeps of value_iteration, from the seeds, without the
/// closing pass and the policy; returns the updates evaluated. For a tile
/// solved again, whose other cells are at the fixed point already.
std::int64_t tile_sweeps(const MoveCosts& mc, const std::vector<Index>& seeds, double* values);
void dijkstra(const MoveCosts& mc, const std::vector<Index>& goals, double* values, std::int64_t& settled,
              std::int64_t& relaxed);

}  // namespace offroad::detail
