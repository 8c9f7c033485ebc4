// Waypoints, feasible shortcuts and fillet paths.

#include "offroad/local_path.hpp"

#include "detail/format.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace offroad {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string point_text(const Vec2& p) { return "(" + detail::num(p.x()) + ", " + detail::num(p.y()) + ")"; }

bool cell_free(const TerrainView& g, Index row, Index col) {
  if (row < 0 || col < 0 || row >= g.rows() || col >= g.cols()) return false;
  return g.is_free(row, col);
}

// Bilinear elevation between cell centres at fractional (row, col); NaN if a
// cell it draws on is missing.
double bilinear(const TerrainView& g, double row, double col) {
  const Index r0 = std::clamp<Index>(static_cast<Index>(std::floor(row)), 0, g.rows() - 1);
  const Index c0 = std::clamp<Index>(static_cast<Index>(std::floor(col)), 0, g.cols() - 1);
  const Index r1 = std::min<Index>(r0 + 1, g.rows() - 1), c1 = std::min<Index>(c0 + 1, g.cols() - 1);
  const double fr = std::clamp(row - static_cast<double>(r0), 0.0, 1.0);
  const double fc = std::clamp(col - static_cast<double>(c0), 0.0, 1.0);
  const auto z = [&](Index r, Index c) { return g.elevation(r, c); };
  const double w00 = (1 - fr) * (1 - fc), w01 = (1 - fr) * fc, w10 = fr * (1 - fc), w11 = fr * fc;
  double sum = 0.0;  // a zero weight must not let a NaN in
  if (w00 > 0) sum += w00 * z(r0, c0);
  if (w01 > 0) sum += w01 * z(r0, c1);
  if (w10 > 0) sum += w10 * z(r1, c0);
  if (w11 > 0) sum += w11 * z(r1, c1);
  return sum;
}

void check_fillet_arguments(std::size_t n, double rho, double sample_step, long max_samples) {
  if (n < 2) throw std::invalid_argument("a path needs at least two waypoints, got " + std::to_string(n));
  if (!(std::isfinite(rho) && rho > 0)) throw std::invalid_argument("rho must be a finite radius > 0 m, got " + detail::num(rho));
  if (!(std::isfinite(sample_step) && sample_step > 0))
    throw std::invalid_argument("sample_step must be a finite length > 0 m, got " + detail::num(sample_step));
  if (!(max_samples > 0)) throw std::invalid_argument("max_samples must be > 0, got " + std::to_string(max_samples));
}

// legs[k]: waypoint k to k + 1 [m]; every waypoint checked (finite, in
// range, apart from the one before) and the path's length finite.
std::vector<double> leg_lengths(const std::vector<Vec2>& waypoints) {
  const std::size_t n = waypoints.size();
  // Coordinates within 1e150 m keep every leg's length (a hypot) and the path's length finite.
  constexpr double kMaxCoordinate = 1e150;
  double total = 0.0;
  std::vector<double> legs(n - 1);
  for (std::size_t k = 0; k < n; ++k) {
    if (!waypoints[k].allFinite())
      throw std::invalid_argument("waypoint " + std::to_string(k) + " " + point_text(waypoints[k]) + " is not finite");
    if (!(waypoints[k].cwiseAbs().maxCoeff() <= kMaxCoordinate))
      throw std::invalid_argument("waypoint " + std::to_string(k) + " " + point_text(waypoints[k]) +
                                  " is out of range: coordinates must be within +-1e150 m");
    if (k == 0) continue;
    const Vec2 d = waypoints[k] - waypoints[k - 1];
    const double leg = legs[k - 1] = std::hypot(d.x(), d.y());
    total += leg;
    if (leg <= 1e-9 * (1.0 + std::hypot(waypoints[k].x(), waypoints[k].y())))
      throw std::invalid_argument("waypoints " + std::to_string(k - 1) + " and " + std::to_string(k) +
                                  " are the same point " + point_text(waypoints[k]) + " (" + point_text(waypoints[k - 1]) +
                                  " is closer than 1e-9 of their distance from the origin)");
  }
  if (!std::isfinite(total)) throw std::invalid_argument("the path's length overflows: " + detail::num(total) + " m");
  return legs;
}

// Turn angles theta[k] at the inner waypoints and the tangent lengths rho * tan(|theta| / 2).
void turn_angles(const std::vector<Vec2>& waypoints, const std::vector<double>& legs, double rho,
                 std::vector<double>& theta, std::vector<double>& tangent) {
  const std::size_t n = waypoints.size();
  for (std::size_t k = 1; k + 1 < n; ++k) {
    const Vec2 u0 = (waypoints[k] - waypoints[k - 1]) / legs[k - 1];
    const Vec2 u1 = (waypoints[k + 1] - waypoints[k]) / legs[k];
    theta[k] = std::atan2(u0.x() * u1.y() - u0.y() * u1.x(), u0.dot(u1));
    if (std::fabs(theta[k]) > kPi - 1e-9)
      throw std::invalid_argument("the path reverses at waypoint " + std::to_string(k) + " " + point_text(waypoints[k]) +
                                  " (a 180 deg turn has no fillet)");
    if (std::fabs(theta[k]) < 1e-12) theta[k] = 0.0;
    tangent[k] = rho * std::tan(std::fabs(theta[k]) / 2);
  }
}

// Corners too close for rho: scale both tangent lengths of a leg to fit it.
void fit_tangents(const std::vector<double>& legs, std::vector<double>& tangent) {
  const std::size_t n = tangent.size();
  std::vector<double> scale(n, 1.0);
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double need = tangent[k] + tangent[k + 1];
    if (need > legs[k]) {
      const double s = legs[k] / need;
      scale[k] = std::min(scale[k], s);
      scale[k + 1] = std::min(scale[k + 1], s);
    }
  }
  for (std::size_t k = 0; k < n; ++k) tangent[k] *= scale[k];
}

// The samples the first attempt tests on the arcs (halving the radius halves the rest): at most max_samples.
void check_arc_samples(const std::vector<double>& theta, const std::vector<double>& radii, double sample_step,
                       long max_samples) {
  const std::size_t n = theta.size();
  double count = 0.0;
  for (std::size_t k = 1; k + 1 < n; ++k)
    if (theta[k] != 0.0) count += std::max(2.0, std::ceil(radii[k - 1] * std::fabs(theta[k]) / sample_step)) + 1;
  if (!(count <= static_cast<double>(max_samples)))
    throw std::invalid_argument("sample_step " + detail::num(sample_step) + " m gives " + detail::num(count) +
                                " samples on the arcs, above max_samples " + std::to_string(max_samples) +
                                " (Python: offroad.limits.max_samples): give a larger arc_sample_step");
}

// Whether a sample of the arc of radius r and tangent length t at corner k
// (entered along u0, turning by theta) is blocked.
bool arc_blocked(const Vec2& corner, const Vec2& u0, double theta, double r, double t, double sample_step,
                 const FilletPath::BlockedFn& blocked) {
  const Vec2 p0 = corner - u0 * t;
  const double h0 = std::atan2(u0.y(), u0.x()), kappa = (theta > 0 ? 1.0 : -1.0) / r;
  const double len = r * std::fabs(theta);
  const long m = std::max(2L, static_cast<long>(std::ceil(len / sample_step)));
  bool hit = false;
  for (long i = 0; i <= m && !hit; ++i) {
    const double h = h0 + kappa * len * static_cast<double>(i) / static_cast<double>(m);
    const Vec2 p = p0 + Vec2(std::sin(h) - std::sin(h0), std::cos(h0) - std::cos(h)) / kappa;
    hit = blocked(p);
  }
  return hit;
}

// Arcs that pass blocked points: halve the radius of that corner until clear (at most 30 times).
void clear_blocked_arcs(const std::vector<Vec2>& waypoints, const std::vector<double>& legs,
                        const std::vector<double>& theta, double sample_step, const FilletPath::BlockedFn& blocked,
                        std::vector<double>& radii, std::vector<double>& tangent) {
  const std::size_t n = waypoints.size();
  for (std::size_t k = 1; k + 1 < n; ++k) {
    if (theta[k] == 0.0) continue;
    const Vec2 u0 = (waypoints[k] - waypoints[k - 1]) / legs[k - 1];
    for (int attempt = 0; attempt < 30; ++attempt) {
      if (!arc_blocked(waypoints[k], u0, theta[k], radii[k - 1], tangent[k], sample_step, blocked)) break;
      radii[k - 1] *= 0.5;
      tangent[k] *= 0.5;
    }
  }
}

}  // namespace

Vec2 cell_centre(const TerrainGrid& grid, const Cell& cell) { return grid.metric_frame().centre(cell); }

std::vector<Cell> merge_straight_moves(const std::vector<Cell>& cells) {
  if (cells.empty()) throw std::invalid_argument("the route has no cells");
  for (std::size_t k = 1; k < cells.size(); ++k) {
    const Index dr = cells[k].row - cells[k - 1].row, dc = cells[k].col - cells[k - 1].col;
    if (std::abs(dr) > 1 || std::abs(dc) > 1 || (dr == 0 && dc == 0))
      throw std::invalid_argument("route cells " + to_string(cells[k - 1]) + " and " + to_string(cells[k]) +
                                  " are not 8-neighbours");
  }
  std::vector<Cell> out{cells.front()};
  for (std::size_t k = 1; k + 1 < cells.size(); ++k) {
    const Index dr0 = cells[k].row - cells[k - 1].row, dc0 = cells[k].col - cells[k - 1].col;
    const Index dr1 = cells[k + 1].row - cells[k].row, dc1 = cells[k + 1].col - cells[k].col;
    if (dr0 != dr1 || dc0 != dc1) out.push_back(cells[k]);
  }
  if (cells.size() > 1) out.push_back(cells.back());
  return out;
}

bool segment_feasible(const TerrainView& grid, const Cell& a, const Cell& b, double slope_limit) {
  if (!grid.contains(a) || !grid.contains(b)) return false;
  // Cells touched: a grid walk in (row, col) space where cell centres are at
  // integers and cell edges at half-integers. Crossing times are compared as
  // exact integers: edge k along u is crossed at t = (2k + 1) / (2 |du|).
  const Index du = b.col - a.col, dw = b.row - a.row;
  const Index su = du > 0 ? 1 : -1, sw = dw > 0 ? 1 : -1;
  const Index adu = std::abs(du), adw = std::abs(dw);
  Index u = a.col, w = a.row, ku = 0, kw = 0;  // edges crossed so far along each axis
  if (!cell_free(grid, w, u)) return false;
  while (ku < adu || kw < adw) {
    // next crossing along u at (2 ku + 1) / (2 adu), along w at (2 kw + 1) / (2 adw)
    const bool can_u = ku < adu, can_w = kw < adw;
    long long cmp = 0;  // < 0: u first, > 0: w first, 0: corner
    if (can_u && can_w)
      cmp = static_cast<long long>(2 * ku + 1) * adw - static_cast<long long>(2 * kw + 1) * adu;
    else
      cmp = can_u ? -1 : 1;
    if (cmp < 0) {
      u += su;
      ++ku;
    } else if (cmp > 0) {
      w += sw;
      ++kw;
    } else {  // through a corner: the two cells beside it count as touched
      if (!cell_free(grid, w, u + su) || !cell_free(grid, w + sw, u)) return false;
      u += su;
      w += sw;
      ++ku;
      ++kw;
    }
    if (!cell_free(grid, w, u)) return false;
  }
  // Slope along the segment: samples at most one cell apart (in cell units).
  const double cells_long = std::hypot(static_cast<double>(du), static_cast<double>(dw));
  const int n = std::max(1, static_cast<int>(std::ceil(cells_long - 1e-12)));
  const double step_m = std::hypot(static_cast<double>(du) * grid.dx(), static_cast<double>(dw) * grid.dy()) / n;
  double z_prev = grid.elevation(a.row, a.col);
  for (int k = 1; k <= n; ++k) {
    const double f = static_cast<double>(k) / n;
    const double z = k == n ? grid.elevation(b.row, b.col)
                            : bilinear(grid, static_cast<double>(a.row) + f * static_cast<double>(dw),
                                       static_cast<double>(a.col) + f * static_cast<double>(du));
    if (!std::isfinite(z) || !(std::fabs(z - z_prev) <= slope_limit * step_m)) return false;
    z_prev = z;
  }
  return true;
}

std::vector<Cell> shortcut_route(const TerrainView& grid, const std::vector<Cell>& cells, double slope_limit) {
  if (cells.empty()) throw std::invalid_argument("the route has no cells");
  if (!(slope_limit >= 0)) throw std::invalid_argument("slope_limit must be >= 0, got " + detail::num(slope_limit));
  std::vector<Cell> out{cells.front()};
  std::size_t i = 0;
  while (i + 1 < cells.size()) {
    std::size_t j = i + 1;  // the route's own move is always kept possible
    while (j + 1 < cells.size() && segment_feasible(grid, cells[i], cells[j + 1], slope_limit)) ++j;
    out.push_back(cells[j]);
    i = j;
  }
  return out;
}

FilletPath::FilletPath(std::vector<Vec2> waypoints, double rho, const BlockedFn& blocked, double sample_step,
                       long max_samples)
    : waypoints_(std::move(waypoints)), rho_(rho) {
  const std::size_t n = waypoints_.size();
  check_fillet_arguments(n, rho, sample_step, max_samples);
  const std::vector<double> legs = leg_lengths(waypoints_);
  std::vector<double> theta(n, 0.0), tangent(n, 0.0);
  turn_angles(waypoints_, legs, rho, theta, tangent);
  fit_tangents(legs, tangent);
  radii_.assign(n >= 2 ? n - 2 : 0, 0.0);
  for (std::size_t k = 1; k + 1 < n; ++k)
    radii_[k - 1] = theta[k] == 0.0 ? 0.0 : tangent[k] / std::tan(std::fabs(theta[k]) / 2);
  if (blocked) {
    check_arc_samples(theta, radii_, sample_step, max_samples);
    clear_blocked_arcs(waypoints_, legs, theta, sample_step, blocked, radii_, tangent);
  }
  build(tangent, legs, theta);
}

void FilletPath::build(const std::vector<double>& tangent, const std::vector<double>& legs,
                       const std::vector<double>& theta) {
  const std::size_t n = waypoints_.size();
  pieces_.clear();
  double s = 0.0;
  for (std::size_t k = 0; k + 1 < n; ++k) {
    const double leg = legs[k];
    const Vec2 u = (waypoints_[k + 1] - waypoints_[k]) / leg;
    const double heading = std::atan2(u.y(), u.x());
    const double line = leg - tangent[k] - tangent[k + 1];
    if (line > 1e-12 * (1.0 + leg)) {
      PathPiece p;
      p.kind = PathPiece::Kind::Line;
      p.s0 = s;
      p.length = line;
      p.p0 = waypoints_[k] + u * tangent[k];
      p.heading0 = heading;
      pieces_.push_back(p);
      s += line;
    }
    if (k + 2 < n && tangent[k + 1] > 0.0) {  // the fillet at waypoint k + 1 (a turn: theta != 0)
      const double r = radii_[k];
      PathPiece p;
      p.kind = PathPiece::Kind::Arc;
      p.s0 = s;
      p.length = r * std::fabs(theta[k + 1]);
      p.p0 = waypoints_[k + 1] - u * tangent[k + 1];
      p.heading0 = heading;
      p.curvature = (theta[k + 1] > 0 ? 1.0 : -1.0) / r;
      p.corner = static_cast<int>(k + 1);
      pieces_.push_back(p);
      s += p.length;
    }
  }
  length_ = s;
}

std::vector<double> FilletPath::breakpoints() const {
  std::vector<double> out;
  out.reserve(pieces_.size());
  for (const PathPiece& p : pieces_) out.push_back(p.s0 + p.length);
  return out;
}

std::size_t FilletPath::piece_at(double s) const {
  const auto it = std::upper_bound(pieces_.begin(), pieces_.end(), s,
                                   [](double v, const PathPiece& p) { return v < p.s0; });
  return it == pieces_.begin() ? 0 : static_cast<std::size_t>(it - pieces_.begin() - 1);
}

namespace {

// Position and heading of a piece at sigma from its start (as FilletPath::at).
PathPoint piece_point(const PathPiece& p, double sigma) {
  PathPoint out;
  out.curvature = p.curvature;
  if (p.kind == PathPiece::Kind::Line) {
    out.heading = p.heading0;
    out.tangent = Vec2(std::cos(p.heading0), std::sin(p.heading0));
    out.position = p.p0 + sigma * out.tangent;
  } else {
    const double h = p.heading0 + p.curvature * sigma;
    out.heading = h;
    out.tangent = Vec2(std::cos(h), std::sin(h));
    out.position = p.p0 + Vec2(std::sin(h) - std::sin(p.heading0), std::cos(p.heading0) - std::cos(h)) / p.curvature;
  }
  return out;
}

}  // namespace

PathPoint FilletPath::at(double s) const {
  s = std::clamp(s, 0.0, length_);
  const PathPiece& p = pieces_[piece_at(s)];
  return piece_point(p, std::clamp(s - p.s0, 0.0, p.length));
}

FilletPath::FilletPath(std::vector<Vec2> waypoints, double rho, std::vector<double> radii, std::vector<PathPiece> pieces)
    : waypoints_(std::move(waypoints)), rho_(rho), radii_(std::move(radii)), pieces_(std::move(pieces)) {
  length_ = pieces_.empty() ? 0.0 : pieces_.back().s0 + pieces_.back().length;
}


FilletPath FilletPath::slice(double s0, double s1) const {
  const double tol = 1e-12 * (1.0 + length_);
  if (!(std::isfinite(s0) && std::isfinite(s1) && s0 >= 0 && s1 <= length_ + tol && s1 - s0 > tol))
    throw std::invalid_argument("slice(s0, s1) needs 0 <= s0 < s1 <= the path's length " + detail::num(length_) +
                                " m (finite, s1 - s0 > " + detail::num(tol) + " m), got s0 = " + detail::num(s0) +
                                ", s1 = " + detail::num(s1));
  s1 = std::min(s1, length_);
  std::vector<PathPiece> out;
  std::vector<Vec2> waypoints;
  std::vector<double> radii;
  for (const PathPiece& p : pieces_) {
    const double a = std::max(s0, p.s0), b = std::min(s1, p.s0 + p.length);
    if (b - a <= 1e-12 * (1.0 + std::fabs(b))) continue;
    const PathPoint start = piece_point(p, a - p.s0);
    PathPiece q = p;
    q.s0 = out.empty() ? 0.0 : out.back().s0 + out.back().length;
    q.length = b - a;
    q.p0 = start.position;
    q.heading0 = start.heading;
    if (waypoints.empty()) waypoints.push_back(start.position);
    if (q.kind == PathPiece::Kind::Arc) {  // the corner it rounds: its start plus the tangent length along its tangent
      const double r = 1.0 / std::fabs(q.curvature), turn = std::fabs(q.curvature) * q.length;
      waypoints.push_back(q.p0 + start.tangent * (r * std::tan(turn / 2)));
      radii.push_back(r);
      q.corner = static_cast<int>(waypoints.size() - 1);
    }
    out.push_back(q);
  }
  if (out.empty()) {  // cannot happen for s1 - s0 > tol, but never hand out an empty path
    throw std::invalid_argument("slice(" + detail::num(s0) + ", " + detail::num(s1) + ") holds no piece");
  }
  waypoints.push_back(piece_point(out.back(), out.back().length).position);
  return FilletPath(std::move(waypoints), rho_, std::move(radii), std::move(out));
}

}  // namespace offroad
