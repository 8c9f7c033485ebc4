#pragma once
// Pieces shared by the two Bellman solvers, the replanner and the route
// metrics. Every move is evaluated with detail/move.hpp's operations (here
// through evaluate_moves below; the vector kernels of detail/vector_rows.hpp
// lane by lane), so the solvers agree to the last bit wherever they pick the
// same optimal route.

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
/// `general` selects the kernels of asymmetric moves (climb and descent
/// limits or costs that differ, a side-slope limit); the symmetric kernels
/// are the paper's, untouched by the general case.
struct MoveCosts {
  const double* zp;
  Index rows, cols, padded_cols;
  std::array<Index, 8> offset{}, padded_offset{};
  std::array<double, 8> rise_limit{};     // the largest climb (and, symmetric, the largest |dz|)
  std::array<double, 8> slope_cost{};     // alpha_m * climb_factor / d
  std::array<double, 8> distance_cost{};  // alpha_d * d
  bool general{false};
  std::array<double, 8> descent_limit{};  // the largest drop
  std::array<double, 8> descent_cost{};   // alpha_m * descent_factor / d
  const std::uint8_t* side{nullptr};      // per cell, bit k: move k within the side limit; null: no side limit
  // by_up_*[up][k]: the limit and slope cost of a move that climbs (up = 1) or not (0), for the scalar
  // general kernels (an indexed load where the vector loops select)
  double by_up_limit[2][8]{}, by_up_cost[2][8]{};

  MoveCosts(const GridGraph& g, const CostWeights& w)
      : zp(GraphAccess::padded_elevation(g)), rows(g.rows()), cols(g.cols()), padded_cols(GraphAccess::padded_cols(g)) {
    for (int a = 1; a <= 8; ++a) {
      const auto k = static_cast<std::size_t>(a - 1);
      offset[k] = g.offset(a);
      padded_offset[k] = GraphAccess::padded_offset(g, a);
      rise_limit[k] = GraphAccess::rise_limit(g, a);
      descent_limit[k] = GraphAccess::descent_rise_limit(g, a);
      slope_cost[k] = (w.alpha_m * w.climb_factor) / g.length(a);
      descent_cost[k] = (w.alpha_m * w.descent_factor) / g.length(a);
      distance_cost[k] = w.alpha_d * g.length(a);
    }
    for (std::size_t k = 0; k < 8; ++k) {
      by_up_limit[0][k] = descent_limit[k];
      by_up_limit[1][k] = rise_limit[k];
      by_up_cost[0][k] = descent_cost[k];
      by_up_cost[1][k] = slope_cost[k];
    }
    side = GraphAccess::side_mask(g);
    general = g.general() || w.climb_factor != w.descent_factor || force_general_kernel();
  }
  Index padded(Index r, Index c) const { return (r + 1) * padded_cols + c + 1; }
  /// The side-slope bits of cell i (all moves when there is no side limit).
  unsigned side_bits(Index i) const { return side != nullptr ? side[i] : 0xFFu; }
  /// C of symmetric move k (= action - 1) with rise |dz| (move_cost).
  double cost(double rise, int k) const {
    const auto kk = static_cast<std::size_t>(k);
    return move_cost(rise, slope_cost[kk], distance_cost[kk]);
  }
  /// Symmetric move k from a cell at elevation z to a neighbour at zn (evaluate_move).
  MoveEval move(int k, double z, double zn) const {
    const auto kk = static_cast<std::size_t>(k);
    return evaluate_move(z, zn, rise_limit[kk], slope_cost[kk], distance_cost[kk]);
  }
  /// General move k from z to zn, `side_ok` its side-slope test (evaluate_general_move).
  MoveEval general_move(int k, double z, double zn, bool side_ok) const {
    const auto kk = static_cast<std::size_t>(k);
    return evaluate_general_move(z, zn, rise_limit[kk], descent_limit[kk], side_ok, slope_cost[kk], descent_cost[kk],
                                 distance_cost[kk]);
  }
  /// Either kernel's move k from cell i (at z) to its neighbour (at zn).
  MoveEval any_move(int k, Index i, double z, double zn) const {
    return general ? general_move(k, z, zn, (side_bits(i) >> k) & 1u) : move(k, z, zn);
  }
  /// The move of the neighbour (at zn) across move k of cell i (at z) back to i.
  MoveEval reverse_move(int k, Index i, double z, double zn) const {
    return general ? general_move(k, zn, z, (side_bits(i) >> k) & 1u) : move(k, z, zn);
  }
  /// OFFROAD_KERNEL=general: the general kernels on every graph (the tests' check that, with
  /// symmetric limits and costs, they give the symmetric kernels' values bit for bit).
  static bool force_general_kernel();
};

/// The eight moves of one cell, evaluated: for action a = k + 1, cost[k] =
/// C(s, a), next[k] = V(s_a) and candidate[k] = C + V(s_a), with cost 0 and
/// next and candidate +inf for a move that is not allowed; bit k of `allowed`
/// set for each allowed move (none for a blocked cell). In the symmetric
/// kernels moves and costs are symmetric, so candidate(cost[k], V(s)) is the
/// candidate the neighbour's own update forms for its move back to s. The
/// general kernels also keep vn[k] = V(s_a) whether or not s -> s_a is
/// allowed (+inf off the grid), and fill_reverse() adds the moves back:
/// rcost[k] = C(s_a, s), bit k of `rallowed` when that move is allowed (only
/// needed when V(s) drops, so computed then).
struct CellMoves {
  double cost[8], next[8], candidate[8];
  unsigned allowed;
  double rcost[8], vn[8];
  unsigned rallowed;
  double rise[8];  // |dz| of each move (general kernels, for the moves back)
  unsigned up;     // bit k: move k climbs
  unsigned side;   // the cell's side-slope bits
  Index i, p;      // the cell and its padded index (general kernels)
  bool reverse;    // rcost and rallowed filled
};

/// The moves of cell i (padded index p) from the values v, every neighbour
/// on the grid (all eight V are read, with no branch).
template <bool General>
inline void evaluate_inner_moves(const MoveCosts& mc, const double* v, Index i, Index p, CellMoves& m) {
  const double zi = mc.zp[p];
  unsigned allowed = 0, ups = 0;
  const unsigned side = General ? mc.side_bits(i) : 0u;
#pragma GCC unroll 8
  for (int k = 0; k < 8; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const double zn = mc.zp[p + mc.padded_offset[kk]];
    if constexpr (General) {
      // evaluate_general_move, with select(up, a, b) as an indexed load; the
      // rise and direction are kept for the moves back (fill_reverse)
      const double dz = zn - zi, rise = std::abs(dz);
      const unsigned up = dz > 0.0, sok = (side >> k) & 1u;
      const bool ok = sok & (rise <= mc.by_up_limit[up][kk]);
      const double cost = select(ok, move_cost(rise, mc.by_up_cost[up][kk], mc.distance_cost[kk]), 0.0);
      m.rise[k] = rise;
      ups |= up << k;
      m.vn[k] = v[i + mc.offset[kk]];
      m.cost[k] = cost;
      m.next[k] = select(ok, m.vn[k], kInfinity);
      m.candidate[k] = candidate(cost, m.next[k]);
      allowed |= static_cast<unsigned>(ok) << k;
    } else {
      const MoveEval e = mc.move(k, zi, zn);
      m.cost[k] = e.cost;
      m.next[k] = next_value(e, v[i + mc.offset[kk]]);
      m.candidate[k] = candidate(e.cost, m.next[k]);
      allowed |= static_cast<unsigned>(e.ok) << k;
    }
  }
  m.allowed = allowed;
  m.rallowed = allowed;
  m.up = ups;
  m.side = side;
  m.i = i;
  m.p = p;
  m.reverse = !General;  // symmetric: the moves back are the moves
}

/// The same on the grid's edge: off the grid the elevation is NaN, so those
/// moves fail, but their V does not exist and is not read. The same
/// operations with branches in place of the selects (edge cells are few; the
/// compiler would merge two identical forms, and the inner cells would then
/// wait for the rise test before reading V).
template <bool General>
inline void evaluate_edge_moves(const MoveCosts& mc, const double* v, Index i, Index p, CellMoves& m) {
  const double zi = mc.zp[p];
  unsigned allowed = 0, rallowed = 0;
  const unsigned side = General ? mc.side_bits(i) : 0u;
  for (int k = 0; k < 8; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const double zn = mc.zp[p + mc.padded_offset[kk]];
    if constexpr (General) {
      // off the grid zn is NaN: neither way is allowed, and V is not read
      const bool sok = (side >> k) & 1u;
      const MoveEval e = mc.general_move(k, zi, zn, sok), r = mc.general_move(k, zn, zi, sok);
      m.vn[k] = e.ok || r.ok ? v[i + mc.offset[kk]] : kInfinity;
      m.cost[k] = e.cost;
      m.next[k] = e.ok ? m.vn[k] : kInfinity;
      m.candidate[k] = candidate(m.cost[k], m.next[k]);
      m.rcost[k] = r.cost;
      allowed |= static_cast<unsigned>(e.ok) << k;
      rallowed |= static_cast<unsigned>(r.ok) << k;
    } else {
      const double rise = move_rise(zi, zn);
      const bool ok = rise_allowed(rise, mc.rise_limit[kk]);
      m.cost[k] = ok ? mc.cost(rise, k) : 0.0;
      m.next[k] = ok ? v[i + mc.offset[kk]] : kInfinity;
      m.candidate[k] = candidate(m.cost[k], m.next[k]);
      allowed |= static_cast<unsigned>(ok) << k;
    }
  }
  m.allowed = allowed;
  m.rallowed = General ? rallowed : allowed;
  m.i = i;
  m.p = p;
  m.reverse = true;
}

/// The moves back of a cell the general kernels evaluated (a no-op once done).
/// The move back has the move's rise, climbs where it descends (at dz = 0
/// both cost alpha_d d and pass either limit, so either side of the select
/// gives its value) and has its side slope: evaluate_general_move(zn, z)'s
/// result, from the kept rise and direction.
inline void fill_reverse(const MoveCosts& mc, CellMoves& m) {
  if (m.reverse) return;
  unsigned rallowed = 0;
#pragma GCC unroll 8
  for (int k = 0; k < 8; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const unsigned back = 1u - ((m.up >> k) & 1u), sok = (m.side >> k) & 1u;
    const bool rok = sok & (m.rise[k] <= mc.by_up_limit[back][kk]);
    m.rcost[k] = select(rok, move_cost(m.rise[k], mc.by_up_cost[back][kk], mc.distance_cost[kk]), 0.0);
    rallowed |= static_cast<unsigned>(rok) << k;
  }
  m.rallowed = rallowed;
  m.reverse = true;
}

/// The moves of cell (r, c) from the values v.
template <bool General>
inline void evaluate_moves(const MoveCosts& mc, const double* v, Index r, Index c, CellMoves& m) {
  const Index i = r * mc.cols + c, p = mc.padded(r, c);
  if (r > 0 && c > 0 && r + 1 < mc.rows && c + 1 < mc.cols)
    evaluate_inner_moves<General>(mc, v, i, p, m);
  else
    evaluate_edge_moves<General>(mc, v, i, p, m);
}

/// Either kernel, chosen by mc.general (for code off the hot loops).
inline void evaluate_moves(const MoveCosts& mc, const double* v, Index r, Index c, CellMoves& m) {
  if (mc.general)
    evaluate_moves<true>(mc, v, r, c, m);
  else
    evaluate_moves<false>(mc, v, r, c, m);
}

/// Whether the update of the neighbour across move k, lowered to best + its
/// move back, improves on the value it has (the candidate its own update
/// forms): the neighbours to update again after V(s) dropped to `best`.
template <bool General>
inline unsigned lowered_neighbours(const MoveCosts& mc, CellMoves& m, double best) {
  unsigned lowered = 0;
  if constexpr (General) {
    fill_reverse(mc, m);
    for (int k = 0; k < 8; ++k) lowered |= static_cast<unsigned>(candidate(m.rcost[k], best) < m.vn[k]) << k;
    return lowered & m.rallowed;
  } else {
    for (int k = 0; k < 8; ++k) lowered |= static_cast<unsigned>(candidate(m.cost[k], best) < m.next[k]) << k;
    return lowered & m.allowed;
  }
}

/// The Bellman update of cell (r, c), min_a C(s, a) + V(s_a), and its action:
/// 1..8, the lowest on ties; +inf and 0 when no move leads to a finite value.
template <bool General>
inline double best_move(const MoveCosts& mc, const double* v, Index r, Index c, std::uint8_t& action) {
  CellMoves m;
  evaluate_moves<General>(mc, v, r, c, m);
  const double best = min8(m.candidate);
  action = static_cast<std::uint8_t>(lowest_action<int>(m.candidate, best));
  return best;
}
inline double best_move(const MoveCosts& mc, const double* v, Index r, Index c, std::uint8_t& action) {
  return mc.general ? best_move<true>(mc, v, r, c, action) : best_move<false>(mc, v, r, c, action);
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
