#include "offroad/grid_graph.hpp"
#include "offroad/threads.hpp"

#include "detail/compensated_sum.hpp"
#include "detail/format.hpp"
#include "detail/move.hpp"
#include "detail/select.hpp"

#include <functional>
#include <limits>
#include <thread>
#include <stdexcept>

namespace offroad {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using detail::CompensatedSum;

// The largest x >= 0 with fl(x / d) <= limit. Division is monotonic in x, so
// |dz| <= rise_limit(d) decides |dz| / d <= limit exactly, without a division.
double rise_limit(double d, double limit) {
  constexpr double inf = std::numeric_limits<double>::infinity();
  // No limit: any finite rise (a rise that overflows to inf is never allowed).
  if (std::isinf(limit)) return std::numeric_limits<double>::max();
  double x = limit * d;
  while (x > 0.0 && x / d > limit) x = std::nextafter(x, 0.0);
  for (double up = std::nextafter(x, inf); up / d <= limit; up = std::nextafter(x, inf)) x = up;
  return x;
}
// Adds the allowed rises of one row's moves (offset `off` in the padded grid)
// to per-column sums and counts.
OFFROAD_VECTOR_CLONES
void column_sums(const double* __restrict row, Index off, double limit, Index cols, double* __restrict sum,
                 std::int64_t* __restrict count) {
  for (Index c = 0; c < cols; ++c) {
    const double dz = detail::move_rise(row[c], row[c + off]);
    const bool ok = detail::rise_allowed(dz, limit);  // false for NaN: blocked or off the grid
    sum[c] += ok ? dz : 0.0;
    count[c] += ok;
  }
}
}  // namespace

const double kDrySlopeLimit = std::tan(6.90 * kPi / 180.0);
const double kWetSlopeLimit = std::tan(2.77 * kPi / 180.0);

GridGraph::GridGraph(const TerrainGrid& grid, double slope_limit)
    : GridGraph(grid.elevation, grid.dx, grid.dy, grid.obstacles, slope_limit) {}

GridGraph::GridGraph(const Eigen::Ref<const RowMatrixXd>& elevation, double dx, double dy,
                     const Eigen::Ref<const RowMatrixXu8>& obstacles, double slope_limit, bool edge_stats)
    : rows_(elevation.rows()), cols_(elevation.cols()), dx_(dx), dy_(dy), slope_limit_(slope_limit) {
  validate(elevation, dx, dy, obstacles);
  if (std::isnan(slope_limit) || slope_limit < 0.0) {
    throw std::invalid_argument("slope_limit must be a number >= 0 (a tangent, |dz| / d; +inf for none), got " +
                                detail::num(slope_limit));
  }
  const Index pc = cols_ + 2;
  for (int a = 1; a <= 8; ++a) {
    const auto k = static_cast<std::size_t>(a - 1);
    offset_[k] = kMoveRow[k] * cols_ + kMoveCol[k];
    padded_offset_[k] = kMoveRow[k] * pc + kMoveCol[k];
    length_[k] = move_length(a, dx, dy);
    rise_limit_[k] = offroad::rise_limit(length_[k], slope_limit);
  }
  z_.assign(static_cast<std::size_t>((rows_ + 2) * pc), kNaN);
  const bool has_obstacles = obstacles.size() != 0;
  if (has_obstacles) obstacle_.assign(obstacles.data(), obstacles.data() + obstacles.size());
  for (Index r = 0; r < rows_; ++r) {
    double* out = z_.data() + (r + 1) * pc + 1;
    for (Index c = 0; c < cols_; ++c) {
      const double v = elevation(r, c);
      out[c] = (has_obstacles && obstacles(r, c) != 0) || !std::isfinite(v) ? kNaN : v;
    }
  }

  if (edge_stats) {
    recompute_edge_stats();
  } else {
    stats_current_ = false;
  }
}

void GridGraph::recompute_edge_stats() {
  const Index pc = cols_ + 2;
  // The paper's averages: each move tested once, towards E, SW, S and SE.
  // Per column and direction, the allowed rises |dz| are summed down the rows
  // (a loop over columns that vectorises), then the column sums are added with
  // compensation. The rows are split in two halves, summed on two threads for
  // large grids and then added: the same sums whatever the thread count.
  constexpr std::array<int, 4> forward{kEast, kSouthWest, kSouth, kSouthEast};
  struct Sums {
    std::vector<double> rise;          // [f * cols + c]
    std::vector<std::int64_t> count;  // [f * cols + c]
  };
  auto sum_rows = [&](Index r0, Index r1, Sums& out) {
    out.rise.assign(static_cast<std::size_t>(4 * cols_), 0.0);
    out.count.assign(static_cast<std::size_t>(4 * cols_), 0);
    for (Index r = r0; r < r1; ++r)
      for (int f = 0; f < 4; ++f) {
        const auto k = static_cast<std::size_t>(forward[static_cast<std::size_t>(f)] - 1);
        column_sums(z_.data() + (r + 1) * pc + 1, padded_offset_[k], rise_limit_[k], cols_,
                    out.rise.data() + f * cols_, out.count.data() + f * cols_);
      }
  };
  Sums halves[2];
  const Index mid = rows_ / 2;
  if (size() >= (Index{1} << 18) && max_threads() > 1) {
    std::thread other(sum_rows, Index{0}, mid, std::ref(halves[0]));
    sum_rows(mid, rows_, halves[1]);
    other.join();
  } else {
    sum_rows(0, mid, halves[0]);
    sum_rows(mid, rows_, halves[1]);
  }
  CompensatedSum rise[4];
  std::int64_t count[4] = {0, 0, 0, 0};
  for (const Sums& h : halves)
    for (int f = 0; f < 4; ++f)
      for (Index c = 0; c < cols_; ++c) {
        rise[f].add(h.rise[static_cast<std::size_t>(f * cols_ + c)]);
        count[f] += h.count[static_cast<std::size_t>(f * cols_ + c)];
      }
  CompensatedSum slope_sum, length_sum;
  std::int64_t total = 0;
  for (int f = 0; f < 4; ++f) {
    const double d = length(forward[static_cast<std::size_t>(f)]);
    slope_sum.add(rise[f].value() / d);
    length_sum.add(static_cast<double>(count[f]) * d);
    total += count[f];
  }
  stats_ = EdgeStats{};
  stats_.count = 2 * total;  // each allowed move is allowed both ways
  if (total > 0) {
    stats_.mean_slope = slope_sum.value() / static_cast<double>(total);
    stats_.mean_length = length_sum.value() / static_cast<double>(total);
  }
  stats_current_ = true;
}

void GridGraph::set_cell(Index i, std::uint8_t code, double elevation) {
  if (!(i >= 0 && i < size())) {
    throw std::invalid_argument("cell index " + std::to_string(i) + " is off the grid of " + std::to_string(rows_) +
                                " x " + std::to_string(cols_) + " cells");
  }
  if (code == 0 && !std::isfinite(elevation)) {
    throw std::invalid_argument("cannot free cell " + to_string(cell(i)) + ": its elevation is " +
                                detail::num(elevation) + ", not a finite number");
  }
  if (code != 0 && obstacle_.empty()) obstacle_.assign(static_cast<std::size_t>(size()), 0);
  if (!obstacle_.empty()) obstacle_[static_cast<std::size_t>(i)] = code;
  z_[static_cast<std::size_t>(padded(i))] = code != 0 ? kNaN : elevation;
  stats_current_ = false;
}

bool GridGraph::allowed(Index i, int action) const {
  const Index p = padded(i);
  const auto k = static_cast<std::size_t>(action - 1);
  return detail::rise_allowed(detail::move_rise(z_[static_cast<std::size_t>(p)], z_[static_cast<std::size_t>(p + padded_offset_[k])]),
                              rise_limit_[k]);
}

double GridGraph::slope(Index i, int action) const {
  return detail::move_rise(elevation(i), elevation(i + offset(action))) / length(action);
}

std::uint8_t GridGraph::moves(Index i) const {
  unsigned bits = 0;
  for (int a = 1; a <= 8; ++a)
    if (allowed(i, a)) bits |= 1u << (a - 1);
  return static_cast<std::uint8_t>(bits);
}

}  // namespace offroad
