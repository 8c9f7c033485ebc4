#pragma once
/// \file terrain_grid.hpp
/// The elevation raster the planner works on, and the eight grid moves.

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <cstdint>
#include <string>

namespace offroad {

using Index = Eigen::Index;
/// Row-major matrices, so NumPy C-order arrays map onto them without reordering.
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMatrixXu8 = Eigen::Matrix<std::uint8_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

/// A grid cell; row 0 is the northern edge, columns run east.
struct Cell {
  Index row{0};
  Index col{0};
  friend bool operator==(const Cell& a, const Cell& b) { return a.row == b.row && a.col == b.col; }
  friend bool operator!=(const Cell& a, const Cell& b) { return !(a == b); }
};

/// "(row, col)" for messages.
std::string to_string(const Cell& cell);

/// The paper's actions: 1..8 move E, NE, N, NW, W, SW, S, SE; 9 stays (at the goal).
/// 0 marks a cell with no action (blocked, or the goal cannot be reached from it).
enum Action : std::uint8_t {
  kNoAction = 0,
  kEast = 1,
  kNorthEast = 2,
  kNorth = 3,
  kNorthWest = 4,
  kWest = 5,
  kSouthWest = 6,
  kSouth = 7,
  kSouthEast = 8,
  kStay = 9,
};

/// Row and column steps of moves 1..8, indexed by action - 1 (row 0 = north, so north is -1).
inline constexpr std::array<int, 8> kMoveRow{0, -1, -1, -1, 0, 1, 1, 1};
inline constexpr std::array<int, 8> kMoveCol{1, 1, 0, -1, -1, -1, 0, 1};

/// Length of move `action` (1..8) on a grid with cell sizes dx (east-west) and dy (north-south) [m].
double move_length(int action, double dx, double dy);

/// A digital elevation model on a regular grid.
///
/// Cell (row, col) has its centre at map x = x0 + col * dx, y = y0 - row * dy.
/// dx and dy differ on geographic grids, so every length uses both.
struct TerrainGrid {
  RowMatrixXd elevation;   ///< [m], rows x cols, row 0 = north
  double dx{1.0};          ///< spacing between column centres (east-west) [m]
  double dy{1.0};          ///< spacing between row centres (north-south) [m]
  RowMatrixXu8 obstacles;  ///< nonzero = blocked; an empty matrix means no obstacles

  Index rows() const { return elevation.rows(); }
  Index cols() const { return elevation.cols(); }
  Index size() const { return elevation.size(); }
  Index index(const Cell& c) const { return c.row * cols() + c.col; }
  Cell cell(Index i) const { return Cell{i / cols(), i % cols()}; }
  bool contains(const Cell& c) const { return c.row >= 0 && c.row < rows() && c.col >= 0 && c.col < cols(); }
  bool is_obstacle(Index i) const { return obstacles.size() != 0 && obstacles.data()[i] != 0; }
  /// A cell the vehicle may occupy: not an obstacle and with a finite elevation.
  bool is_free(Index i) const { return !is_obstacle(i) && std::isfinite(elevation.data()[i]); }
  /// Length of move `action` (1..8) [m].
  double move_length(int action) const;
};

/// Checks the grid: non-empty, cell sizes finite and > 0, obstacle mask of the
/// same shape (or empty), and every non-finite elevation masked as an obstacle.
/// Throws std::invalid_argument naming the field, the cell and the value.
void validate(const TerrainGrid& grid);
/// The same checks on the parts of a grid; `obstacles` may be empty (0 x 0).
void validate(const Eigen::Ref<const RowMatrixXd>& elevation, double dx, double dy,
              const Eigen::Ref<const RowMatrixXu8>& obstacles);

/// Throws std::invalid_argument if `cell` is off the grid; `name` is the
/// argument's name in the message ("start", "goal").
void validate_cell(const TerrainGrid& grid, const Cell& cell, const char* name);
/// The same on a grid of `rows` x `cols` cells.
void validate_cell(Index rows, Index cols, const Cell& cell, const char* name);

}  // namespace offroad
