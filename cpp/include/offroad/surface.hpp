#pragma once
/// \file surface.hpp
/// Terrain surfaces z = f(x, y) with first and second derivatives, for the
/// vehicle model (a kinematic car driven on the surface) and the normal-force
/// checks of the trajectory planner.
///
/// Frame: x east, y north, z up, all in metres. A surface is either analytic
/// (plane, quadric, sinusoidal hills, Gaussian hill; exact derivatives, defined
/// everywhere) or an interpolating bicubic spline through the cells of an
/// elevation raster (defined on the rectangle spanned by the cell centres).
/// Every kind is C2: f and its first and second derivatives are continuous.

#include "offroad/terrain_grid.hpp"

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <memory>
#include <string>

namespace offroad {

/// The height of a surface and its derivatives at one point (x, y).
struct SurfacePoint {
  double z{0.0};    ///< f [m]
  double fx{0.0};   ///< df/dx [-]
  double fy{0.0};   ///< df/dy [-]
  double fxx{0.0};  ///< d2f/dx2 [1/m]
  double fxy{0.0};  ///< d2f/dxdy [1/m]
  double fyy{0.0};  ///< d2f/dy2 [1/m]
};

/// Whether the height and all five derivatives are finite.
inline bool all_finite(const SurfacePoint& p) noexcept {
  return std::isfinite(p.z) && std::isfinite(p.fx) && std::isfinite(p.fy) && std::isfinite(p.fxx) &&
         std::isfinite(p.fxy) && std::isfinite(p.fyy);
}

enum class SurfaceKind {
  Plane,     ///< z0 + sx x + sy y
  Quadric,   ///< z0 + a x^2 + b y^2 + c x y + d x + e y
  Hills,     ///< z0 + A sin(2 pi x / Lx + px) sin(2 pi y / Ly + py)
  Gaussian,  ///< z0 + h exp(-((x - x0)^2 + (y - y0)^2) / (2 s^2))
  Grid,      ///< bicubic not-a-knot spline through a raster's cell centres
};

/// "plane", "quadric", "hills", "gaussian" or "grid".
const char* to_string(SurfaceKind kind);

/// The rectangle a surface is defined on, edges included; +-inf for analytic surfaces.
struct SurfaceBounds {
  double x_min{0.0}, y_min{0.0}, x_max{0.0}, y_max{0.0};
};

/// Six output arrays of n values each for Surface::eval_many; a null pointer
/// skips that output.
struct SurfaceOutputs {
  double* z{nullptr};
  double* fx{nullptr};
  double* fy{nullptr};
  double* fxx{nullptr};
  double* fxy{nullptr};
  double* fyy{nullptr};
};

/// Values and derivatives at many points (the Eigen form of Surface::eval_many).
struct SurfaceSamples {
  Eigen::ArrayXd z, fx, fy, fxx, fxy, fyy;
};

/// A terrain surface z = f(x, y). A small value type: copies are cheap (a
/// grid's spline coefficients are shared, immutable, between copies) and safe
/// to use from several threads at once.
///
/// One concrete class with a kind tag rather than a virtual hierarchy: the set
/// of kinds is closed, the tag is the same on every call of an ODE right-hand
/// side (so the switch is predicted perfectly), analytic surfaces need no heap
/// allocation, and the vehicle model can hold a Surface by value with no null
/// state.
///
/// Grid surfaces: the elevation of cell (row, col) is the value at its centre
/// in the map frame of terrain_grid.hpp (GridFrame::map) with (x0, y0) =
/// (origin_x, origin_y), the centre of the north-west cell. The
/// interpolant is the tensor-product cubic spline with knots at the cell
/// centres and not-a-knot end conditions along each axis: it passes through
/// every cell value, is C2 everywhere, reproduces any polynomial of degree <= 3
/// in x times degree <= 3 in y exactly (planes and quadrics included, up to the
/// edges), and is O(h^4) accurate up to the edges for smooth terrain. Natural
/// end conditions would force f_xx = 0 on the west and east edges (and f_yy on
/// the others), and mirror conditions f_x = 0 there; both are wrong for the
/// curvature the planner and the controller read. It is the spline that
/// FITPACK (SciPy's RectBivariateSpline with s = 0) interpolates with. Axes of
/// 2 or 3 cells use the line or the parabola through them.
///
/// A grid surface is defined on the rectangle spanned by the cell centres
/// (edges included), not on the outer half cell of the raster. eval() refuses a
/// point outside it with offroad::Error naming the point and the extent rather
/// than extrapolating silently: in the vehicle simulation leaving the map is an
/// event to report, not terrain to invent. contains() and try_eval() let the
/// caller ask first.
class Surface {
 public:
  /// z = z0 + slope_x x + slope_y y. Throws std::invalid_argument unless all are finite.
  static Surface plane(double z0, double slope_x, double slope_y);
  /// z = z0 + a x^2 + b y^2 + c x y + d x + e y (a hill or crest for a, b < 0,
  /// a bowl for a, b > 0, a saddle for a b < 0). Throws std::invalid_argument
  /// unless all are finite.
  static Surface quadric(double z0, double a, double b, double c, double d, double e);
  /// z = z0 + amplitude sin(2 pi x / wavelength_x + phase_x) sin(2 pi y / wavelength_y + phase_y),
  /// phases in radians. Throws std::invalid_argument unless all are finite and
  /// both wavelengths > 0, and the curvature amplitude (2 pi / wavelength)^2
  /// and |z0| + |amplitude| are finite.
  static Surface hills(double z0, double amplitude, double wavelength_x, double wavelength_y, double phase_x,
                       double phase_y);
  /// z = z0 + height exp(-((x - x0)^2 + (y - y0)^2) / (2 sigma^2)). Throws
  /// std::invalid_argument unless all are finite, sigma > 0, and the curvature
  /// height / sigma^2 (times 1e4) and |z0| + |height| are finite.
  static Surface gaussian(double z0, double height, double x0, double y0, double sigma);
  /// The C2 interpolating spline through a raster (see the class comment).
  /// `elevation` is rows x cols, row 0 = north, in metres; (origin_x, origin_y)
  /// is the map position of the centre of the north-west cell. A 2 x 2 grid is
  /// the bilinear patch through its four cells. Throws std::invalid_argument
  /// for fewer than 2 rows or 2 columns (1 x 1, 1 x N), cell sizes outside
  /// [1e-6, 1e9] m, a non-finite origin, coordinates beyond 1e12 cells from 0
  /// (each axis in its own cells: |x| up to 1e12 dx, |y| up to 1e12 dy),
  /// or an elevation that is not finite or beyond +-1e12 m (naming the first
  /// such cell and the count: fill or crop first). Within these the spline and
  /// its derivatives are finite everywhere on bounds().
  /// Keeps one double per cell (the spline coefficients, plus a one-cell border).
  static Surface from_grid(const Eigen::Ref<const RowMatrixXd>& elevation, double dx, double dy, double origin_x,
                           double origin_y);

  /// f and its derivatives at (x, y). Throws std::invalid_argument for a
  /// non-finite coordinate and offroad::Error for a point outside bounds(),
  /// naming the point and the extent, or where a value overflows (only an
  /// analytic surface far out can: a grid's are bounded). No allocation on
  /// success.
  SurfacePoint eval(double x, double y) const {
    SurfacePoint p;
    if (!try_eval(x, y, p)) throw_outside(x, y);
    return p;
  }
  /// The same without exceptions (for ODE right-hand sides, which must not
  /// throw through C code): false, and `out` untouched, when the point is not
  /// finite, outside bounds() or a value there is not finite.
  bool try_eval(double x, double y, SurfacePoint& out) const noexcept {
    if (!contains(x, y)) return false;
    if (kind_ == SurfaceKind::Grid) {  // finite everywhere on bounds(): from_grid bounds the values and cells
      out = eval_grid(x, y);
      return true;
    }
    const SurfacePoint p = eval_analytic(x, y);
    if (!all_finite(p)) return false;  // an analytic surface far out (a slope of 1e300 at x = 10): no value to give
    out = p;
    return true;
  }
  /// True when (x, y) is finite and inside bounds() (edges included).
  bool contains(double x, double y) const noexcept {
    return std::isfinite(x) && std::isfinite(y) && x >= bounds_.x_min && x <= bounds_.x_max && y >= bounds_.y_min &&
           y <= bounds_.y_max;
  }

  /// Evaluates at n points (x[k], y[k]), writing the outputs that are not null.
  /// Every point is checked before anything is written: throws
  /// std::invalid_argument naming x[k] or y[k] if one is not finite, and
  /// offroad::Error naming the first point outside bounds() and the extent.
  /// A value that overflows (an analytic surface far out) throws offroad::Error
  /// naming the point; the outputs before it are written then.
  void eval_many(const double* x, const double* y, Index n, const SurfaceOutputs& out) const;
  /// The same for Eigen arrays of equal length (std::invalid_argument if they differ).
  SurfaceSamples eval(const Eigen::Ref<const Eigen::ArrayXd>& x, const Eigen::Ref<const Eigen::ArrayXd>& y) const;

  SurfaceKind kind() const { return kind_; }
  const SurfaceBounds& bounds() const { return bounds_; }
  /// The parameters of an analytic surface, in the order of its constructor's
  /// arguments (unused entries 0); for a grid: dx, dy, origin_x, origin_y.
  const std::array<double, 6>& params() const { return p_; }
  /// Grid size; 0 for analytic surfaces.
  Index rows() const;
  Index cols() const;
  /// "<kind> ..." with the parameters or the grid's shape, cell size and extent.
  std::string describe() const;

 private:
  struct Grid;  // spline coefficients of a grid surface

  Surface() = default;
  SurfacePoint eval_analytic(double x, double y) const noexcept;
  SurfacePoint eval_grid(double x, double y) const noexcept;
  [[noreturn]] void throw_outside(double x, double y) const;
  [[noreturn]] void throw_overflow(double x, double y, const std::string& at) const;
  std::string extent() const;
  std::string where() const;

  SurfaceKind kind_{SurfaceKind::Plane};
  std::array<double, 6> p_{};  // constructor parameters (see params())
  std::array<double, 4> q_{};  // derived constants: wavenumbers, 1 / (2 sigma^2), ...
  SurfaceBounds bounds_{};
  std::shared_ptr<const Grid> grid_;
};

}  // namespace offroad
