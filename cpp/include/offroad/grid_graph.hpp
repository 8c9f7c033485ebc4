#pragma once
/// \file grid_graph.hpp
/// The implicit 8-connected grid graph: which moves are allowed, their slope
/// and length. No edge list is stored: the graph keeps the elevations, with
/// blocked cells and a one-cell border set to NaN, and decides each move from
/// the two elevations when it is needed.

#include "offroad/memory.hpp"
#include "offroad/terrain_grid.hpp"

#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace offroad {

namespace detail {
struct GraphAccess;
}

/// tan(6.90 deg): the paper's slope limit in dry weather (a 12.10 % grade).
extern const double kDrySlopeLimit;
/// tan(2.77 deg): the paper's slope limit in wet weather (a 4.84 % grade).
extern const double kWetSlopeLimit;

/// A vehicle's slope limits, as tangents (|dz| / d, +inf for none). The
/// direction is the vehicle's direction of travel: a move from s to s' climbs
/// when z(s') > z(s). The paper's limit is symmetric: climb = descent, no side limit.
struct SlopeLimits {
  double climb{0.0};    ///< largest rise per metre of a move uphill
  double descent{0.0};  ///< largest drop per metre of a move downhill
  /// Largest slope across the direction of travel (the tip-over margin): the
  /// terrain gradient's component normal to the move, from the mean of the
  /// central-difference gradients at its two cells (docs/route_planning.md#side-slope).
  double side{std::numeric_limits<double>::infinity()};

  /// climb = descent = limit and no side limit: the paper's rule.
  static SlopeLimits symmetric(double limit) { return {limit, limit, std::numeric_limits<double>::infinity()}; }
  bool is_symmetric() const { return climb == descent && side == std::numeric_limits<double>::infinity(); }
};

/// Averages over all allowed moves (the paper's mbar and dbar); each move is
/// counted once per direction, "stay" is not counted.
struct EdgeStats {
  std::int64_t count{0};    ///< number of allowed directed moves
  double mean_slope{0.0};   ///< mean |dz| / d over them [-]
  double mean_length{0.0};  ///< mean d over them [m]
};

/// Allowed moves of a terrain grid under a slope limit.
///
/// A move from s to its neighbour s' is allowed when both cells are free
/// (no obstacle, finite elevation) and |z(s') - z(s)| / d(s, s') <= slope_limit.
/// Moves are then symmetric: s -> s' is allowed exactly when s' -> s is.
/// With SlopeLimits, a climb must be within `climb`, a descent within
/// `descent` and the move's side slope within `side`: s -> s' may be allowed
/// while s' -> s is not (general() is then true).
/// The graph copies what it needs; the grid may go away after construction.
class GridGraph {
 public:
  /// Throws std::invalid_argument for an invalid grid (see validate()) or a
  /// slope limit that is negative or NaN (+inf means no limit).
  GridGraph(const TerrainGrid& grid, double slope_limit);
  /// The same from the parts of a grid, without copying them into a
  /// TerrainGrid first; `obstacles` may be an empty (0 x 0) matrix. With
  /// `edge_stats` false the averages are not computed (a pass over every
  /// move): edge_stats_current() is then false until recompute_edge_stats().
  GridGraph(const Eigen::Ref<const RowMatrixXd>& elevation, double dx, double dy,
            const Eigen::Ref<const RowMatrixXu8>& obstacles, double slope_limit, bool edge_stats = true);
  /// The same with separate climb, descent and side-slope limits. Throws
  /// std::invalid_argument for a limit that is negative or NaN.
  GridGraph(const Eigen::Ref<const RowMatrixXd>& elevation, double dx, double dy,
            const Eigen::Ref<const RowMatrixXu8>& obstacles, const SlopeLimits& limits, bool edge_stats = true);

  Index rows() const { return rows_; }
  Index cols() const { return cols_; }
  Index size() const { return rows_ * cols_; }
  double dx() const { return dx_; }
  double dy() const { return dy_; }
  /// The climb limit (the only limit of a symmetric graph).
  double slope_limit() const { return limits_.climb; }
  const SlopeLimits& limits() const { return limits_; }
  /// False for the paper's symmetric moves (climb = descent, no side limit).
  bool general() const { return general_; }
  Cell cell(Index i) const { return Cell{i / cols_, i % cols_}; }
  Index index(const Cell& c) const { return c.row * cols_ + c.col; }
  bool contains(const Cell& c) const { return c.row >= 0 && c.row < rows_ && c.col >= 0 && c.col < cols_; }

  /// A cell the vehicle may occupy: not an obstacle, finite elevation.
  bool is_free(Index i) const { return !std::isnan(z_[static_cast<std::size_t>(padded(i))]); }
  /// The obstacle code of cell i (0 = none).
  std::uint8_t obstacle(Index i) const { return obstacle_.empty() ? 0 : obstacle_[static_cast<std::size_t>(i)]; }
  /// Elevation of cell i [m]; NaN where the cell is not free.
  double elevation(Index i) const { return z_[static_cast<std::size_t>(padded(i))]; }

  /// Whether move `action` (1..8) is allowed from cell i.
  bool allowed(Index i, int action) const;
  /// Bit (action - 1) set for each allowed move of cell i.
  std::uint8_t moves(Index i) const;
  /// Linear index offset (unpadded) of move `action` (1..8).
  Index offset(int action) const { return offset_[static_cast<std::size_t>(action - 1)]; }
  /// Length of move `action` (1..8) [m].
  double length(int action) const { return length_[static_cast<std::size_t>(action - 1)]; }
  /// Slope |dz| / d of an allowed move `action` from cell i.
  double slope(Index i, int action) const;
  /// Side slope of move `action` from free cell i to a free neighbour: the
  /// gradient's component across the move (a tangent, >= 0; the same both ways).
  double side_slope(Index i, int action) const;

  /// The paper's averages over all allowed moves, as of construction or the
  /// last recompute_edge_stats() (set_cell does not update them; see edge_stats_current()).
  const EdgeStats& edge_stats() const { return stats_; }
  /// False once set_cell has changed a cell after the statistics were computed.
  bool edge_stats_current() const { return stats_current_; }
  /// Recomputes edge_stats() over the graph's current cells.
  void recompute_edge_stats();

  /// Changes cell i: blocks it with obstacle code `code` (> 0), or frees it
  /// (code 0) at `elevation` [m]. The moves of the cell and of its neighbours
  /// change with it, exactly as if the graph had been built with the new cell.
  /// The edge statistics are left as they are (edge_stats_current() turns
  /// false): replanning keeps the cost weights of its first solve. Throws
  /// std::invalid_argument for a cell off the grid or a free cell whose
  /// elevation is not finite.
  void set_cell(Index i, std::uint8_t code, double elevation);

 private:
  friend struct detail::GraphAccess;  // the solvers' hot loops (cpp/src/detail/graph_access.hpp)

  Index padded(Index i) const { return (i / cols_ + 1) * (cols_ + 2) + i % cols_ + 1; }

  void build_side_mask();                                         // the whole grid
  void build_side_mask(Index r0, Index r1, Index c0, Index c1);  // a window, after set_cell

  Index rows_{0}, cols_{0};
  double dx_{1.0}, dy_{1.0};
  SlopeLimits limits_{};
  bool general_{false};
  std::vector<double, HugePageAllocator<double>> z_;  // (rows + 2) x (cols + 2), NaN on the border and on blocked cells
  std::vector<std::uint8_t> obstacle_;
  std::array<Index, 8> offset_{}, padded_offset_{};  // per action - 1, in the grid and in z_
  // per action - 1: the move's length, and the largest |dz| it allows (|dz| <= rise_limit
  // exactly when the rounded |dz| / d <= slope_limit)
  std::array<double, 8> length_{}, rise_limit_{};
  std::array<double, 8> descent_rise_limit_{};  // the largest drop of a move (= rise_limit_ when symmetric)
  std::vector<std::uint8_t, HugePageAllocator<std::uint8_t>> side_ok_;  // per cell, bit k: move k within the side limit (empty: no side limit)
  std::vector<std::uint8_t> side_rows_;  // per row, bit k: some cell's move k may be side-blocked (conservative)
  EdgeStats stats_;
  bool stats_current_{true};
};

}  // namespace offroad
