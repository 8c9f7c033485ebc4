#include "offroad/surface.hpp"

#include "offroad/errors.hpp"

#include "detail/format.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace offroad {

// ---- grid spline ---------------------------------------------------------------------
//
// Along one axis, with the knots at the sample positions k = 0..n-1 (unit
// spacing in index space), the spline is s(t) = sum_k c_k B(t - k) over the
// uniform cubic B-spline B, with coefficients c_{-1}..c_n. It is found through
// its second derivatives M_k = s''(k) (the "moments"):
//   M_{k-1} + 4 M_k + M_{k+1} = 6 (f_{k-1} - 2 f_k + f_{k+1}),  k = 1..n-2,
// closed by not-a-knot: s''' continuous at knots 1 and n-2, i.e. M_0, M_1, M_2
// collinear (and M_{n-3}, M_{n-2}, M_{n-1}). Substituting M_0 = 2 M_1 - M_2
// into the row k = 1 leaves 6 M_1 = 6 d_1: with unit spacing the first two
// intervals are one cubic, whose second difference is exact. So M_1 and
// M_{n-2} are the second differences there, and M_2..M_{n-3} solve the
// diagonally dominant (1, 4, 1) system. Then, from the B-spline's values
// (1, 4, 1) / 6 and second derivatives (1, -2, 1) at a knot,
//   c_k = f_k - M_k / 6,  c_{-1} = M_0 + 2 c_0 - c_1,  c_n = M_{n-1} + 2 c_{n-1} - c_{n-2}.
// n = 3 gives the parabola through the samples (constant M), n = 2 the line.
//
// The tensor-product coefficients are this filter along x (each row) and then
// along y (each column of the result, including the two extra columns).

struct Surface::Grid {
  explicit Grid(const GridFrame& f) : frame(f) {}
  GridFrame frame;                    // the raster's cells in map coordinates
  Index rows{0}, cols{0}, stride{0};  // stride = cols + 2
  double inv_dx{1.0}, inv_dy{1.0}, inv_dx2{1.0}, inv_dy2{1.0}, inv_dxdy{1.0};
  // (rows + 2) x (cols + 2), row-major: entry (j + 1, i + 1) is the coefficient
  // of the knot at row j, column i (j = -1..rows, i = -1..cols).
  std::vector<double> coef;
};

namespace {

// Forward-sweep factors of the (1, 4, 1) system of size m: cp_0 = 1/4, cp_i = 1 / (4 - cp_{i-1}).
std::vector<double> thomas_factors(Index m) {
  std::vector<double> cp(static_cast<std::size_t>(std::max<Index>(m, 0)));
  double prev = 0.0;
  for (auto& v : cp) {
    v = 1.0 / (4.0 - prev);
    prev = v;
  }
  return cp;
}

// The not-a-knot prefilter of `lanes` lines of n >= 2 samples at once. Sample
// k of lane l is in[k * in_k + l * in_l]; coefficient c_k (k = -1..n) goes to
// out[(k + 1) * out_k + l * out_l]. `m` is scratch for n * lanes values. The
// samples are all read before any coefficient is written, so `out` may hold
// `in` (out + out_k == in with the same strides). Lanes are the inner loops,
// so lanes adjacent in memory are filtered with contiguous access.
void prefilter(const double* in, Index in_k, Index in_l, double* out, Index out_k, Index out_l, Index n, Index lanes,
               const std::vector<double>& cp, double* m) {
  const auto f = [&](Index k, Index l) { return in[k * in_k + l * in_l]; };
  const auto M = [&](Index k, Index l) -> double& { return m[k * lanes + l]; };
  if (n == 2) {
    for (Index l = 0; l < lanes; ++l) M(0, l) = M(1, l) = 0.0;
  } else if (n == 3) {
    for (Index l = 0; l < lanes; ++l) M(0, l) = M(1, l) = M(2, l) = f(0, l) - 2.0 * f(1, l) + f(2, l);
  } else {
    for (Index k = 1; k <= n - 2; ++k)
      for (Index l = 0; l < lanes; ++l) M(k, l) = f(k - 1, l) - 2.0 * f(k, l) + f(k + 1, l);
    // M_1 = d_1 and M_{n-2} = d_{n-2} are final; solve for M_2..M_{n-3} in place.
    for (Index k = 2; k <= n - 3; ++k) {
      const double c = cp[static_cast<std::size_t>(k - 2)];
      for (Index l = 0; l < lanes; ++l) {
        double r = 6.0 * M(k, l);
        r -= M(k - 1, l);  // the previous forward-swept value (row 1 itself for k = 2)
        if (k == n - 3) r -= M(n - 2, l);
        M(k, l) = r * c;
      }
    }
    for (Index k = n - 4; k >= 2; --k) {
      const double c = cp[static_cast<std::size_t>(k - 2)];
      for (Index l = 0; l < lanes; ++l) M(k, l) -= c * M(k + 1, l);
    }
    for (Index l = 0; l < lanes; ++l) {
      M(0, l) = 2.0 * M(1, l) - M(2, l);
      M(n - 1, l) = 2.0 * M(n - 2, l) - M(n - 3, l);
    }
  }
  for (Index k = 0; k < n; ++k)
    for (Index l = 0; l < lanes; ++l) out[(k + 1) * out_k + l * out_l] = f(k, l) - M(k, l) / 6.0;
  for (Index l = 0; l < lanes; ++l) {
    const double c0 = out[1 * out_k + l * out_l], c1 = out[2 * out_k + l * out_l];
    const double cn1 = out[n * out_k + l * out_l], cn2 = out[(n - 1) * out_k + l * out_l];
    out[l * out_l] = M(0, l) + 2.0 * c0 - c1;
    out[(n + 1) * out_k + l * out_l] = M(n - 1, l) + 2.0 * cn1 - cn2;
  }
}

// Cubic B-spline weights of the four coefficients around a point at t in
// [0, 1] of its interval, and their first and second derivatives in t.
struct Basis {
  double b[4], d[4], dd[4];
  explicit Basis(double t) {
    constexpr double sixth = 1.0 / 6.0;  // multiplications, not divisions, on the hot path
    const double s = 1.0 - t, t2 = t * t, s2 = s * s;
    b[0] = s2 * s * sixth;
    b[1] = (4.0 - 6.0 * t2 + 3.0 * t2 * t) * sixth;
    b[2] = (4.0 - 6.0 * s2 + 3.0 * s2 * s) * sixth;
    b[3] = t2 * t * sixth;
    d[0] = -0.5 * s2;
    d[1] = -2.0 * t + 1.5 * t2;
    d[2] = 2.0 * s - 1.5 * s2;
    d[3] = 0.5 * t2;
    dd[0] = s;
    dd[1] = 3.0 * t - 2.0;
    dd[2] = 3.0 * s - 2.0;
    dd[3] = t;
  }
};

// Numbers in messages about points: enough digits to tell a point just past
// an edge from the edge.
std::string coord(double v) {
  std::ostringstream os;
  os.precision(15);
  os << v;
  return os.str();
}

void require_finite(double v, const char* what) {
  if (!std::isfinite(v)) throw std::invalid_argument(std::string(what) + " must be a finite number, got " + detail::num(v));
}

void require_positive(double v, const char* what) {
  if (!(std::isfinite(v) && v > 0.0)) {
    throw std::invalid_argument(std::string(what) + " must be a finite number > 0, got " + detail::num(v));
  }
}

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTwoPi = 6.283185307179586476925286766559;

// What a grid may hold: elevations and cell sizes far beyond any terrain's (so
// the spline's coefficients and its second derivatives, z / dx^2, stay far
// from overflow), and coordinates that still resolve a cell (|x| / dx at most
// 1e12: a cell is thousands of units in the last place of its coordinate).
constexpr double kMaxElevation = 1e12;
constexpr double kMinCell = 1e-6, kMaxCell = 1e9;
constexpr double kMaxCoordinateInCells = 1e12;

void require_finite_product(double v, const char* what, const std::string& detail_text) {
  if (!std::isfinite(v))
    throw std::invalid_argument(std::string(what) + " overflows (" + detail_text + "): use parameters of a real terrain");
}

// The checks of a grid surface's shape, cell size and origin.
void check_grid_geometry(Index rows, Index cols, double dx, double dy, double origin_x, double origin_y) {
  using detail::num;
  if (rows < 2 || cols < 2) {
    throw std::invalid_argument("elevation must have at least 2 rows and 2 columns for a surface (got shape (" +
                                std::to_string(rows) + ", " + std::to_string(cols) +
                                ")): a spline needs two cell centres along each axis; a 2 x 2 grid is the "
                                "bilinear patch through its four cells");
  }
  if (!(std::isfinite(dx) && dx > 0.0)) {
    throw std::invalid_argument("cell_size dx (east-west) must be a finite number > 0 m (got " + num(dx) + ")");
  }
  if (!(std::isfinite(dy) && dy > 0.0)) {
    throw std::invalid_argument("cell_size dy (north-south) must be a finite number > 0 m (got " + num(dy) + ")");
  }
  if (!(dx >= kMinCell && dx <= kMaxCell)) {
    throw std::invalid_argument("cell_size dx (east-west) must be within [" + num(kMinCell) + ", " + num(kMaxCell) +
                                "] m (got " + num(dx) + "): the spline's derivatives scale with 1 / dx^2");
  }
  if (!(dy >= kMinCell && dy <= kMaxCell)) {
    throw std::invalid_argument("cell_size dy (north-south) must be within [" + num(kMinCell) + ", " + num(kMaxCell) +
                                "] m (got " + num(dy) + "): the spline's derivatives scale with 1 / dy^2");
  }
  if (!std::isfinite(origin_x) || !std::isfinite(origin_y)) {
    throw std::invalid_argument("origin must be a finite map point (x0, y0), got (" + num(origin_x) + ", " +
                                num(origin_y) + ")");
  }
}

// Every elevation is finite and within +-kMaxElevation (the first offender named, the others counted).
void check_grid_elevations(const Eigen::Ref<const RowMatrixXd>& elevation) {
  using detail::num;
  const Index rows = elevation.rows(), cols = elevation.cols();
  Index bad_count = 0, big_count = 0;
  Cell bad{-1, -1}, big{-1, -1};
  for (Index r = 0; r < rows; ++r)
    for (Index c = 0; c < cols; ++c) {
      const double v = elevation(r, c);
      if (!std::isfinite(v)) {
        if (bad_count++ == 0) bad = Cell{r, c};
      } else if (!(std::fabs(v) <= kMaxElevation) && big_count++ == 0) {
        big = Cell{r, c};
      }
    }
  if (bad_count > 0) {
    throw std::invalid_argument("elevation is " + num(elevation(bad.row, bad.col)) + " at cell " + to_string(bad) +
                                " (" + std::to_string(bad_count) +
                                " non-finite cells in all); a surface needs a finite elevation at every cell: "
                                "fill the holes or crop the grid first");
  }
  if (big_count > 0) {
    throw std::invalid_argument("elevation is " + num(elevation(big.row, big.col)) + " m at cell " + to_string(big) +
                                " (" + std::to_string(big_count) + " cells beyond +-" + num(kMaxElevation) +
                                " m in all): no terrain is that high, and the spline would overflow; check the units "
                                "and the nodata value");
  }
}

// The grid's map frame, checked: its extent finite and every coordinate
// within kMaxCoordinateInCells cells of 0 (each axis against its own cell
// size: x resolves columns, y rows).
GridFrame checked_grid_frame(Index rows, Index cols, double dx, double dy, double origin_x, double origin_y) {
  using detail::num;
  const GridFrame frame = GridFrame::map(rows, cols, dx, dy, origin_x, origin_y);
  const double x_max = frame.x_max(), y_min = frame.y_min();
  if (!std::isfinite(x_max) || !std::isfinite(y_min)) {
    throw std::invalid_argument("the grid's extent overflows: origin (" + num(origin_x) + ", " + num(origin_y) +
                                "), cell_size (" + num(dx) + ", " + num(dy) + ")");
  }
  const auto check_reach = [&](double reach, double cell, const char* axis) {
    if (!(reach <= kMaxCoordinateInCells * cell)) {
      throw std::invalid_argument("the grid's " + std::string(axis) + " coordinates reach " + num(reach) +
                                  " m, more than " + num(kMaxCoordinateInCells) + " cells of " + num(cell) + " m (d" +
                                  axis + ") from 0: a cell would be lost in the rounding of its coordinates; give the "
                                  "origin in a local frame (origin (" + num(origin_x) + ", " + num(origin_y) + "))");
    }
  };
  check_reach(std::max(std::fabs(origin_x), std::fabs(x_max)), dx, "x");
  check_reach(std::max(std::fabs(origin_y), std::fabs(y_min)), dy, "y");
  return frame;
}

// The tensor-product spline coefficients C ((rows + 2) x W, W = cols + 2,
// zero on entry) of the elevation: the filter along x (each row) and then
// along y (each column of the result). Lines are filtered in blocks of lanes,
// so the scratch stays small and the strided row pass stays in cache.
void spline_coefficients(const Eigen::Ref<const RowMatrixXd>& elevation, double* C, Index W) {
  const Index rows = elevation.rows(), cols = elevation.cols();
  constexpr Index kBlock = 64, kColumnBlock = 256;
  const std::vector<double> cp_x = thomas_factors(cols - 4), cp_y = thomas_factors(rows - 4);
  std::vector<double> scratch(static_cast<std::size_t>(std::max(cols * kBlock, rows * kColumnBlock)));
  // Along x: row r of the elevation -> row r + 1 of C (all W columns).
  const double* z = elevation.data();
  const Index zs = elevation.outerStride();
  for (Index r0 = 0; r0 < rows; r0 += kBlock) {
    const Index lanes = std::min(kBlock, rows - r0);
    prefilter(z + r0 * zs, 1, zs, C + (r0 + 1) * W, 1, W, cols, lanes, cp_x, scratch.data());
  }
  // Along y, in place: rows 1..rows of C -> rows 0..rows + 1, a block of columns at a time.
  for (Index c0 = 0; c0 < W; c0 += kColumnBlock) {
    const Index lanes = std::min(kColumnBlock, W - c0);
    prefilter(C + W + c0, W, 1, C + c0, W, 1, rows, lanes, cp_y, scratch.data());
  }
}

}  // namespace

const char* to_string(SurfaceKind kind) {
  switch (kind) {
    case SurfaceKind::Plane: return "plane";
    case SurfaceKind::Quadric: return "quadric";
    case SurfaceKind::Hills: return "hills";
    case SurfaceKind::Gaussian: return "gaussian";
    case SurfaceKind::Grid: return "grid";
  }
  return "unknown";
}

// ---- constructors ---------------------------------------------------------------------

Surface Surface::plane(double z0, double slope_x, double slope_y) {
  require_finite(z0, "plane z0");
  require_finite(slope_x, "plane slope_x");
  require_finite(slope_y, "plane slope_y");
  Surface s;
  s.kind_ = SurfaceKind::Plane;
  s.p_ = {z0, slope_x, slope_y, 0.0, 0.0, 0.0};
  s.bounds_ = {-kInf, -kInf, kInf, kInf};
  return s;
}

Surface Surface::quadric(double z0, double a, double b, double c, double d, double e) {
  require_finite(z0, "quadric z0");
  require_finite(a, "quadric a");
  require_finite(b, "quadric b");
  require_finite(c, "quadric c");
  require_finite(d, "quadric d");
  require_finite(e, "quadric e");
  Surface s;
  s.kind_ = SurfaceKind::Quadric;
  s.p_ = {z0, a, b, c, d, e};
  s.bounds_ = {-kInf, -kInf, kInf, kInf};
  return s;
}

Surface Surface::hills(double z0, double amplitude, double wavelength_x, double wavelength_y, double phase_x,
                       double phase_y) {
  require_finite(z0, "hills z0");
  require_finite(amplitude, "hills amplitude");
  require_positive(wavelength_x, "hills wavelength_x");
  require_positive(wavelength_y, "hills wavelength_y");
  require_finite(phase_x, "hills phase_x");
  require_finite(phase_y, "hills phase_y");
  {
    using detail::num;
    const double kx = kTwoPi / wavelength_x, ky = kTwoPi / wavelength_y;
    const std::string args = "amplitude " + num(amplitude) + ", wavelength_x " + num(wavelength_x) +
                             ", wavelength_y " + num(wavelength_y);
    require_finite_product(std::fabs(amplitude) * kx * kx, "hills curvature amplitude (2 pi / wavelength_x)^2", args);
    require_finite_product(std::fabs(amplitude) * ky * ky, "hills curvature amplitude (2 pi / wavelength_y)^2", args);
    require_finite_product(std::fabs(z0) + std::fabs(amplitude), "hills height |z0| + |amplitude|",
                           "z0 " + num(z0) + ", amplitude " + num(amplitude));
  }
  Surface s;
  s.kind_ = SurfaceKind::Hills;
  s.p_ = {z0, amplitude, wavelength_x, wavelength_y, phase_x, phase_y};
  s.q_ = {kTwoPi / wavelength_x, kTwoPi / wavelength_y, 0.0, 0.0};
  s.bounds_ = {-kInf, -kInf, kInf, kInf};
  return s;
}

Surface Surface::gaussian(double z0, double height, double x0, double y0, double sigma) {
  require_finite(z0, "gaussian z0");
  require_finite(height, "gaussian height");
  require_finite(x0, "gaussian x0");
  require_finite(y0, "gaussian y0");
  require_positive(sigma, "gaussian sigma");
  {
    using detail::num;
    const double inv_s2 = 1.0 / (sigma * sigma);
    // The largest second derivative is below 1e4 |height| / sigma^2 (at most 38 sigma from the top, where exp > 0).
    require_finite_product(1e4 * std::fabs(height) * inv_s2, "gaussian curvature height / sigma^2",
                           "height " + num(height) + ", sigma " + num(sigma));
    require_finite_product(std::fabs(z0) + std::fabs(height), "gaussian height |z0| + |height|",
                           "z0 " + num(z0) + ", height " + num(height));
  }
  Surface s;
  s.kind_ = SurfaceKind::Gaussian;
  s.p_ = {z0, height, x0, y0, sigma, 0.0};
  s.q_ = {1.0 / (sigma * sigma), 0.0, 0.0, 0.0};
  s.bounds_ = {-kInf, -kInf, kInf, kInf};
  return s;
}

Surface Surface::from_grid(const Eigen::Ref<const RowMatrixXd>& elevation, double dx, double dy, double origin_x,
                           double origin_y) {
  const Index rows = elevation.rows(), cols = elevation.cols();
  check_grid_geometry(rows, cols, dx, dy, origin_x, origin_y);
  check_grid_elevations(elevation);
  const GridFrame frame = checked_grid_frame(rows, cols, dx, dy, origin_x, origin_y);

  auto g = std::make_shared<Grid>(frame);
  g->rows = rows;
  g->cols = cols;
  g->stride = cols + 2;
  g->inv_dx = frame.inv_dx();
  g->inv_dy = frame.inv_dy();
  g->inv_dx2 = g->inv_dx * g->inv_dx;
  g->inv_dy2 = g->inv_dy * g->inv_dy;
  g->inv_dxdy = g->inv_dx * g->inv_dy;
  g->coef.assign(static_cast<std::size_t>((rows + 2) * g->stride), 0.0);
  spline_coefficients(elevation, g->coef.data(), g->stride);

  Surface s;
  s.kind_ = SurfaceKind::Grid;
  s.p_ = {dx, dy, origin_x, origin_y, 0.0, 0.0};
  s.bounds_ = {frame.x_min(), frame.y_min(), frame.x_max(), frame.y_max()};
  s.grid_ = std::move(g);
  return s;
}

// ---- evaluation -----------------------------------------------------------------------

SurfacePoint Surface::eval_analytic(double x, double y) const noexcept {
  SurfacePoint p;
  switch (kind_) {
    case SurfaceKind::Plane:
      p.z = p_[0] + p_[1] * x + p_[2] * y;
      p.fx = p_[1];
      p.fy = p_[2];
      break;
    case SurfaceKind::Quadric: {
      const double a = p_[1], b = p_[2], c = p_[3], d = p_[4], e = p_[5];
      p.z = p_[0] + (a * x + c * y + d) * x + (b * y + e) * y;
      p.fx = 2.0 * a * x + c * y + d;
      p.fy = 2.0 * b * y + c * x + e;
      p.fxx = 2.0 * a;
      p.fxy = c;
      p.fyy = 2.0 * b;
      break;
    }
    case SurfaceKind::Hills: {
      const double A = p_[1], kx = q_[0], ky = q_[1];
      const double u = kx * x + p_[4], v = ky * y + p_[5];
      const double su = std::sin(u), cu = std::cos(u), sv = std::sin(v), cv = std::cos(v);
      p.z = p_[0] + A * su * sv;
      p.fx = A * kx * cu * sv;
      p.fy = A * ky * su * cv;
      p.fxx = -A * kx * kx * su * sv;
      p.fxy = A * kx * ky * cu * cv;
      p.fyy = -A * ky * ky * su * sv;
      break;
    }
    case SurfaceKind::Gaussian: {
      const double inv_s2 = q_[0];
      const double rx = x - p_[2], ry = y - p_[3];
      const double g = p_[1] * std::exp(-0.5 * (rx * rx + ry * ry) * inv_s2);
      p.z = p_[0] + g;
      if (g == 0.0) break;  // far from the top: flat (and ex^2 below could overflow: 0 * inf)
      const double ex = rx * inv_s2, ey = ry * inv_s2;
      p.fx = -g * ex;
      p.fy = -g * ey;
      p.fxx = g * (ex * ex - inv_s2);
      p.fxy = g * ex * ey;
      p.fyy = g * (ey * ey - inv_s2);
      break;
    }
    case SurfaceKind::Grid:
      break;  // not analytic; eval_grid serves it
  }
  return p;
}

SurfacePoint Surface::eval_grid(double x, double y) const noexcept {
  const Grid& g = *grid_;
  // Grid coordinates: u along columns (east), v along rows (south).
  const double u = g.frame.u_by_reciprocal(x), v = g.frame.v_by_reciprocal(y);
  // The caller checked the bounds, so u, v >= 0 up to rounding; the last knot
  // belongs to the last interval.
  const Index i = std::min(static_cast<Index>(std::max(u, 0.0)), g.cols - 2);
  const Index j = std::min(static_cast<Index>(std::max(v, 0.0)), g.rows - 2);
  const Basis bu(u - static_cast<double>(i)), bv(v - static_cast<double>(j));
  // Coefficients i-1..i+2 of rows j-1..j+2 sit at padded (j..j+3, i..i+3).
  const double* row = g.coef.data() + j * g.stride + i;
  double s0 = 0.0, su = 0.0, suu = 0.0, sv = 0.0, suv = 0.0, svv = 0.0;
  for (int r = 0; r < 4; ++r, row += g.stride) {
    const double r0 = bu.b[0] * row[0] + bu.b[1] * row[1] + bu.b[2] * row[2] + bu.b[3] * row[3];
    const double r1 = bu.d[0] * row[0] + bu.d[1] * row[1] + bu.d[2] * row[2] + bu.d[3] * row[3];
    const double r2 = bu.dd[0] * row[0] + bu.dd[1] * row[1] + bu.dd[2] * row[2] + bu.dd[3] * row[3];
    s0 += bv.b[r] * r0;
    su += bv.b[r] * r1;
    suu += bv.b[r] * r2;
    sv += bv.d[r] * r0;
    suv += bv.d[r] * r1;
    svv += bv.dd[r] * r0;
  }
  SurfacePoint p;
  p.z = s0;
  p.fx = su * g.inv_dx;
  p.fy = -sv * g.inv_dy;  // v grows southwards
  p.fxx = suu * g.inv_dx2;
  p.fxy = -suv * g.inv_dxdy;
  p.fyy = svv * g.inv_dy2;
  return p;
}

void Surface::throw_overflow(double x, double y, const std::string& at) const {
  const SurfacePoint p = kind_ == SurfaceKind::Grid ? eval_grid(x, y) : eval_analytic(x, y);
  throw Error("the surface's value overflows at point " + at + "(" + coord(x) + ", " + coord(y) + "): z = " +
              coord(p.z) + ", fx = " + coord(p.fx) + ", fy = " + coord(p.fy) + ", fxx = " + coord(p.fxx) +
              ", fxy = " + coord(p.fxy) + ", fyy = " + coord(p.fyy) + " (" + describe() + ")");
}

std::string Surface::extent() const {
  return "x " + coord(bounds_.x_min) + ".." + coord(bounds_.x_max) + ", y " + coord(bounds_.y_min) + ".." +
         coord(bounds_.y_max);
}

std::string Surface::where() const {
  if (!grid_) return "";
  return " (the cell centres of its " + std::to_string(rows()) + " x " + std::to_string(cols()) + " grid)";
}

void Surface::throw_outside(double x, double y) const {
  if (!std::isfinite(x)) throw std::invalid_argument("x = " + coord(x) + " is not a finite coordinate");
  if (!std::isfinite(y)) throw std::invalid_argument("y = " + coord(y) + " is not a finite coordinate");
  if (contains(x, y)) throw_overflow(x, y, "");
  throw Error("point (" + coord(x) + ", " + coord(y) + ") is outside the surface: " + extent() + where() +
              "; check contains(x, y) first");
}

void Surface::eval_many(const double* x, const double* y, Index n, const SurfaceOutputs& out) const {
  for (Index k = 0; k < n; ++k) {
    if (contains(x[k], y[k])) continue;
    const std::string at = "[" + std::to_string(k) + "]";
    if (!std::isfinite(x[k])) throw std::invalid_argument("x" + at + " = " + coord(x[k]) + " is not a finite coordinate");
    if (!std::isfinite(y[k])) throw std::invalid_argument("y" + at + " = " + coord(y[k]) + " is not a finite coordinate");
    throw Error("point (x" + at + ", y" + at + ") = (" + coord(x[k]) + ", " + coord(y[k]) +
                ") is outside the surface: " + extent() + where() + "; check contains(x, y) first");
  }
  const auto store = [&out](Index k, const SurfacePoint& p) {
    if (out.z) out.z[k] = p.z;
    if (out.fx) out.fx[k] = p.fx;
    if (out.fy) out.fy[k] = p.fy;
    if (out.fxx) out.fxx[k] = p.fxx;
    if (out.fxy) out.fxy[k] = p.fxy;
    if (out.fyy) out.fyy[k] = p.fyy;
  };
  if (kind_ == SurfaceKind::Grid) {  // finite everywhere on its rectangle (from_grid bounds the values and cells)
    for (Index k = 0; k < n; ++k) store(k, eval_grid(x[k], y[k]));
  } else {
    for (Index k = 0; k < n; ++k) {
      const SurfacePoint p = eval_analytic(x[k], y[k]);
      if (!all_finite(p)) throw_overflow(x[k], y[k], "(x[" + std::to_string(k) + "], y[" + std::to_string(k) + "]) = ");
      store(k, p);
    }
  }
}

SurfaceSamples Surface::eval(const Eigen::Ref<const Eigen::ArrayXd>& x, const Eigen::Ref<const Eigen::ArrayXd>& y) const {
  if (x.size() != y.size()) {
    throw std::invalid_argument("x and y must have the same length, got " + std::to_string(x.size()) + " and " +
                                std::to_string(y.size()));
  }
  const Index n = x.size();
  SurfaceSamples s;
  for (Eigen::ArrayXd* a : {&s.z, &s.fx, &s.fy, &s.fxx, &s.fxy, &s.fyy}) a->resize(n);
  // Ref<const ArrayXd> may be strided only by an inner stride of 1 (its default), so data() is contiguous.
  eval_many(x.data(), y.data(), n, {s.z.data(), s.fx.data(), s.fy.data(), s.fxx.data(), s.fxy.data(), s.fyy.data()});
  return s;
}

// ---- description ----------------------------------------------------------------------

Index Surface::rows() const { return grid_ ? grid_->rows : 0; }
Index Surface::cols() const { return grid_ ? grid_->cols : 0; }

std::string Surface::describe() const {
  using detail::num;
  const auto& p = p_;
  switch (kind_) {
    case SurfaceKind::Plane:
      return "plane z0=" + num(p[0]) + " slope_x=" + num(p[1]) + " slope_y=" + num(p[2]);
    case SurfaceKind::Quadric:
      return "quadric z0=" + num(p[0]) + " a=" + num(p[1]) + " b=" + num(p[2]) + " c=" + num(p[3]) + " d=" +
             num(p[4]) + " e=" + num(p[5]);
    case SurfaceKind::Hills:
      return "hills z0=" + num(p[0]) + " amplitude=" + num(p[1]) + " wavelength_x=" + num(p[2]) +
             " wavelength_y=" + num(p[3]) + " phase_x=" + num(p[4]) + " phase_y=" + num(p[5]);
    case SurfaceKind::Gaussian:
      return "gaussian z0=" + num(p[0]) + " height=" + num(p[1]) + " x0=" + num(p[2]) + " y0=" + num(p[3]) +
             " sigma=" + num(p[4]);
    case SurfaceKind::Grid:
      return "grid " + std::to_string(rows()) + " x " + std::to_string(cols()) + " cells of " + num(p[0]) + " x " +
             num(p[1]) + " m, " + extent();
  }
  return "unknown";
}

}  // namespace offroad
