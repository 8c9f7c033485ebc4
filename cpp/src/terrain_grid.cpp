#include "offroad/terrain_grid.hpp"

#include "detail/format.hpp"

#include <stdexcept>

namespace offroad {

std::string to_string(const Cell& cell) {
  return "(" + std::to_string(cell.row) + ", " + std::to_string(cell.col) + ")";
}

double move_length(int action, double dx, double dy) {
  const auto k = static_cast<std::size_t>(action - 1);
  if (kMoveRow[k] == 0) return dx;
  if (kMoveCol[k] == 0) return dy;
  return std::hypot(dx, dy);
}

double TerrainGrid::move_length(int action) const { return offroad::move_length(action, dx, dy); }

GridFrame::GridFrame(Index rows, Index cols, double dx, double dy, double x0, double y0, double y_min)
    : rows_(rows), cols_(cols), dx_(dx), dy_(dy), x0_(x0), y0_(y0),
      x_max_(x0 + static_cast<double>(cols - 1) * dx), y_min_(y_min), inv_dx_(1.0 / dx), inv_dy_(1.0 / dy) {}

GridFrame GridFrame::map(Index rows, Index cols, double dx, double dy, double x0, double y0) {
  return GridFrame(rows, cols, dx, dy, x0, y0, y0 - static_cast<double>(rows - 1) * dy);
}

GridFrame GridFrame::metric(Index rows, Index cols, double dx, double dy) {
  return GridFrame(rows, cols, dx, dy, 0.0, static_cast<double>(rows - 1) * dy, 0.0);
}

TerrainView::TerrainView(const TerrainGrid& grid)
    : TerrainView(Elevation(grid.elevation.data(), grid.elevation.rows(), grid.elevation.cols(),
                            Eigen::OuterStride<>(grid.elevation.cols())),
                  grid.dx, grid.dy,
                  grid.obstacles.size() == 0
                      ? no_obstacles()
                      : Obstacles(grid.obstacles.data(), grid.obstacles.rows(), grid.obstacles.cols(),
                                  Eigen::OuterStride<>(grid.obstacles.cols()))) {}

void validate(const TerrainGrid& grid) { validate(grid.elevation, grid.dx, grid.dy, grid.obstacles); }

void validate(const TerrainView& grid) {
  validate(grid.elevation_map(), grid.dx(), grid.dy(), grid.obstacle_map());
}

void validate(const Eigen::Ref<const RowMatrixXd>& elevation, double dx, double dy,
              const Eigen::Ref<const RowMatrixXu8>& obstacles) {
  using detail::num;
  const Index rows = elevation.rows(), cols = elevation.cols();
  if (rows < 1 || cols < 1) {
    throw std::invalid_argument("elevation must have at least one row and one column (got shape (" +
                                std::to_string(rows) + ", " + std::to_string(cols) + "))");
  }
  if (!(std::isfinite(dx) && dx > 0.0)) {
    throw std::invalid_argument("cell_size dx (east-west) must be a finite number > 0 m (got " + num(dx) + ")");
  }
  if (!(std::isfinite(dy) && dy > 0.0)) {
    throw std::invalid_argument("cell_size dy (north-south) must be a finite number > 0 m (got " + num(dy) + ")");
  }
  const bool has_obstacles = obstacles.size() != 0;
  if (has_obstacles && (obstacles.rows() != rows || obstacles.cols() != cols)) {
    throw std::invalid_argument("obstacles must have the shape of elevation (" + std::to_string(rows) + ", " +
                                std::to_string(cols) + "), got (" + std::to_string(obstacles.rows()) + ", " +
                                std::to_string(obstacles.cols()) + ")");
  }
  Index count = 0;
  Cell bad{-1, -1};
  for (Index r = 0; r < rows; ++r)
    for (Index c = 0; c < cols; ++c)
      if (!std::isfinite(elevation(r, c)) && !(has_obstacles && obstacles(r, c) != 0)) {
        if (count++ == 0) bad = Cell{r, c};
      }
  if (count > 0) {
    throw std::invalid_argument("elevation is " + num(elevation(bad.row, bad.col)) + " at cell " + to_string(bad) +
                                " (" + std::to_string(count) +
                                " unmasked non-finite cells in all); every elevation must be finite "
                                "or its cell marked in obstacles");
  }
}

void validate_cell(const TerrainGrid& grid, const Cell& cell, const char* name) {
  validate_cell(grid.rows(), grid.cols(), cell, name);
}

void validate_cell(Index rows, Index cols, const Cell& cell, const char* name) {
  if (cell.row < 0 || cell.row >= rows || cell.col < 0 || cell.col >= cols) {
    throw std::invalid_argument(std::string(name) + " " + to_string(cell) + " is off the grid: rows 0.." +
                                std::to_string(rows - 1) + ", cols 0.." + std::to_string(cols - 1));
  }
}

}  // namespace offroad
