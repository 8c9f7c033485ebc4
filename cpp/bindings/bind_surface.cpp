// Bindings of the terrain surfaces: offroad.Surface.

#include "bindings.hpp"
#include "route_common.hpp"

#include "offroad/errors.hpp"
#include "offroad/surface.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <array>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace offroad::python {

namespace {

// Arrays of at least this many points are evaluated with the GIL released.
constexpr py::ssize_t kReleaseGil = 4096;

std::string num(double v) {
  std::ostringstream os;
  os.precision(15);
  os << v;
  return os.str();
}

// A real number from Python (int, float, NumPy scalar or 0-d array; not bool,
// not str): false for anything else. A real number beyond the range of a float
// (an int of 10**400) throws std::invalid_argument naming `name` and the value.
bool as_real(py::handle v, double& out, const std::string& name) {
  if (is_bool(v) || py::isinstance<py::str>(v) || py::isinstance<py::bytes>(v)) return false;
  py::object number;
  if (py::isinstance<py::array>(v)) {
    const auto a = py::reinterpret_borrow<py::array>(v);
    const char k = a.dtype().kind();
    if (a.ndim() != 0 || (k != 'i' && k != 'u' && k != 'f')) return false;
    number = a.attr("item")();
  } else {
    if (!py::isinstance(v, py::module_::import("numbers").attr("Real"))) return false;
    number = py::reinterpret_borrow<py::object>(v);
  }
  try {
    out = number.cast<double>();
  } catch (const py::cast_error&) {
    throw std::invalid_argument(name + " must be a finite number, got " + repr_of(v) +
                                ", beyond the range of a float (about +-1.8e308)");
  }
  return true;
}

// cell_size: a number or a pair (dx, dy) [m]; the positive-finite check is from_grid's.
std::pair<double, double> parse_cell_size(const py::object& v) {
  const auto fail = [&]() {
    return std::invalid_argument("cell_size must be a number or a pair (dx, dy) in metres, got " + repr_of(v));
  };
  double d = 0.0;
  if (as_real(v, d, "cell_size")) return {d, d};
  if (py::isinstance<py::str>(v) || py::isinstance<py::bytes>(v) || !py::hasattr(v, "__len__")) throw fail();
  if (py::len(v) != 2) throw fail();
  double dx = 0.0, dy = 0.0;
  if (!as_real(v[py::int_(0)], dx, "cell_size dx") || !as_real(v[py::int_(1)], dy, "cell_size dy")) throw fail();
  return {dx, dy};
}

// A parameter of an analytic surface: a real number (the finite / positive checks are the constructor's).
double real(const py::object& v, const char* kind, const char* name) {
  double d = 0.0;
  if (!as_real(v, d, std::string(kind) + " " + name)) {
    throw std::invalid_argument(std::string(kind) + " " + name + " must be a real number, got " + repr_of(v));
  }
  return d;
}

std::pair<double, double> parse_origin(const py::object& v) {
  const auto fail = [&]() {
    return std::invalid_argument("origin must be a pair (x0, y0): the map position of the centre of the north-west "
                                 "cell in metres, got " + repr_of(v));
  };
  if (py::isinstance<py::str>(v) || py::isinstance<py::bytes>(v) || !py::hasattr(v, "__len__") || py::len(v) != 2) {
    throw fail();
  }
  double x = 0.0, y = 0.0;
  if (!as_real(v[py::int_(0)], x, "origin x0") || !as_real(v[py::int_(1)], y, "origin y0")) throw fail();
  return {x, y};
}

using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

// The elevation as a C-contiguous float64 (rows, cols) array.
DoubleArray parse_elevation(const py::object& v, const char* name) {
  const py::array a = py::module_::import("numpy").attr("asarray")(v);
  if (a.ndim() != 2) {
    throw std::invalid_argument(std::string(name) + " must be a 2-D array (rows, cols); got a " +
                                std::to_string(a.ndim()) + "-D array of shape " + repr_of(a.attr("shape")));
  }
  const char k = a.dtype().kind();
  if (k != 'i' && k != 'u' && k != 'f') {
    throw std::invalid_argument(std::string(name) + " must hold real numbers (metres), got dtype " +
                                py::str(a.dtype()).cast<std::string>());
  }
  return DoubleArray::ensure(a);
}

Surface grid_surface(const DoubleArray& z, double dx, double dy, double x0, double y0) {
  const Eigen::Map<const RowMatrixXd> map(z.data(), z.shape(0), z.shape(1));
  py::gil_scoped_release release;
  return Surface::from_grid(map, dx, dy, x0, y0);
}

// "[i, j]" of flat index k in an array of `shape`; "" for 0-d.
std::string index_of(py::ssize_t k, const std::vector<py::ssize_t>& shape) {
  if (shape.empty()) return "";
  std::vector<py::ssize_t> idx(shape.size());
  for (std::size_t d = shape.size(); d-- > 0;) {
    idx[d] = k % shape[d];
    k /= shape[d];
  }
  std::string s = "[";
  for (std::size_t d = 0; d < idx.size(); ++d) s += (d ? ", " : "") + std::to_string(idx[d]);
  return s + "]";
}

std::vector<py::ssize_t> shape_of(const py::array& a) { return {a.shape(), a.shape() + a.ndim()}; }

// A coordinate argument as a float64 array (any shape), refusing what is not real.
py::array coordinate_array(const py::object& v, const char* name) {
  const py::array a = py::module_::import("numpy").attr("asarray")(v);
  const char k = a.dtype().kind();
  if (k != 'i' && k != 'u' && k != 'f') {
    throw std::invalid_argument(std::string(name) + " must be a number or an array of real numbers (metres), got " +
                                (a.ndim() == 0 ? repr_of(v) : "an array of dtype " + py::str(a.dtype()).cast<std::string>()));
  }
  return DoubleArray::ensure(a);
}

void require_finite(const py::array& a, const char* name) {
  const auto* p = static_cast<const double*>(a.data());
  for (py::ssize_t k = 0; k < a.size(); ++k) {
    if (!std::isfinite(p[k])) {
      throw std::invalid_argument(std::string(name) + index_of(k, shape_of(a)) + " = " + num(p[k]) +
                                  " is not a finite coordinate");
    }
  }
}

// Points (x, y) from Python: two scalars, or arrays that broadcast together.
struct Points {
  bool scalar{true};
  double x{0.0}, y{0.0};
  py::array xs, ys;  // C-contiguous float64 of one shape when !scalar
  std::vector<py::ssize_t> shape;
  py::ssize_t size() const { return scalar ? 1 : xs.size(); }
};

bool plain_number(py::handle v) { return (PyFloat_Check(v.ptr()) || PyLong_Check(v.ptr())) && !PyBool_Check(v.ptr()); }

// A plain int or float coordinate; an int beyond the range of a float is refused, naming it.
double plain_coordinate(const py::object& v, const char* name) {
  try {
    return v.cast<double>();
  } catch (const py::cast_error&) {
    throw std::invalid_argument(std::string(name) + " = " + repr_of(v) +
                                " is not a finite coordinate (beyond the range of a float)");
  }
}

Points parse_points(const py::object& x, const py::object& y, bool check_finite) {
  Points p;
  if (plain_number(x) && plain_number(y)) {
    p.x = plain_coordinate(x, "x");
    p.y = plain_coordinate(y, "y");
    if (check_finite && !std::isfinite(p.x)) throw std::invalid_argument("x = " + num(p.x) + " is not a finite coordinate");
    if (check_finite && !std::isfinite(p.y)) throw std::invalid_argument("y = " + num(p.y) + " is not a finite coordinate");
    return p;
  }
  py::array xa = coordinate_array(x, "x"), ya = coordinate_array(y, "y");
  if (check_finite) {
    require_finite(xa, "x");
    require_finite(ya, "y");
  }
  if (xa.ndim() == 0 && ya.ndim() == 0) {
    p.x = static_cast<const double*>(xa.data())[0];
    p.y = static_cast<const double*>(ya.data())[0];
    return p;
  }
  const py::module_ np = py::module_::import("numpy");
  py::tuple both;
  try {
    both = np.attr("broadcast_arrays")(xa, ya);
  } catch (const py::error_already_set& e) {
    if (!e.matches(PyExc_ValueError)) throw;
    throw std::invalid_argument("x and y must broadcast to one shape, got shapes " + repr_of(xa.attr("shape")) + " and " +
                                repr_of(ya.attr("shape")));
  }
  p.scalar = false;
  p.xs = np.attr("ascontiguousarray")(both[0], "float64");
  p.ys = np.attr("ascontiguousarray")(both[1], "float64");
  p.shape = shape_of(p.xs);
  return p;
}

const char* const kNames[6] = {"z", "fx", "fy", "fxx", "fxy", "fyy"};

// Evaluates the outputs whose flags are set; scalars give floats, arrays arrays of the broadcast shape.
std::vector<py::object> evaluate(const Surface& s, const py::object& x, const py::object& y, std::array<bool, 6> want) {
  const Points p = parse_points(x, y, true);
  std::vector<py::object> out;
  if (p.scalar) {
    const SurfacePoint v = s.eval(p.x, p.y);
    const double all[6] = {v.z, v.fx, v.fy, v.fxx, v.fxy, v.fyy};
    for (int m = 0; m < 6; ++m)
      if (want[static_cast<std::size_t>(m)]) out.push_back(py::float_(all[m]));
    return out;
  }
  const auto* xs = static_cast<const double*>(p.xs.data());
  const auto* ys = static_cast<const double*>(p.ys.data());
  const py::ssize_t n = p.size();
  for (py::ssize_t k = 0; k < n; ++k) {
    if (!s.contains(xs[k], ys[k])) {
      const SurfaceBounds& b = s.bounds();
      const std::string at = index_of(k, p.shape);
      std::string grid;
      if (s.kind() == SurfaceKind::Grid) {
        grid = " (the cell centres of its " + std::to_string(s.rows()) + " x " + std::to_string(s.cols()) + " grid)";
      }
      throw Error("point (x" + at + ", y" + at + ") = (" + num(xs[k]) + ", " + num(ys[k]) +
                  ") is outside the surface: x " + num(b.x_min) + ".." + num(b.x_max) + ", y " + num(b.y_min) + ".." +
                  num(b.y_max) + grid + "; check contains(x, y) first");
    }
  }
  std::vector<py::array_t<double>> arrays;
  double* ptr[6] = {nullptr, nullptr, nullptr, nullptr, nullptr, nullptr};
  for (int m = 0; m < 6; ++m) {
    if (!want[static_cast<std::size_t>(m)]) continue;
    arrays.emplace_back(p.shape);
    ptr[m] = arrays.back().mutable_data();
  }
  const SurfaceOutputs o{ptr[0], ptr[1], ptr[2], ptr[3], ptr[4], ptr[5]};
  if (n >= kReleaseGil) {
    py::gil_scoped_release release;
    s.eval_many(xs, ys, n, o);
  } else {
    s.eval_many(xs, ys, n, o);
  }
  for (auto& a : arrays) out.push_back(std::move(a));
  return out;
}

py::object nothing_or(bool has, py::object v) { return has ? std::move(v) : py::none(); }

}  // namespace

void bind_surface(py::module_& m) {
  py::class_<Surface>(m, "Surface", R"doc(
A terrain surface z = f(x, y) with its first and second derivatives, for the
vehicle model and the planner's normal-force checks.

x is east, y north, z up, in metres. Every kind is C2 (f and its first and
second derivatives are continuous). Build one with :meth:`from_grid`,
:meth:`from_terrain` or the analytic :meth:`plane`, :meth:`quadric`,
:meth:`hills` and :meth:`gaussian`, then evaluate it at scalars or NumPy
arrays (which broadcast together): ``s(x, y)``, :meth:`gradient`,
:meth:`hessian`, :meth:`eval`. Arrays are evaluated in C++, without the GIL
when they are large.

A grid surface is the bicubic spline with not-a-knot end conditions through
the cell centres: it passes through every cell value, reproduces planes and
quadrics exactly up to the edges, and is the spline SciPy's
``RectBivariateSpline(..., kx=3, ky=3, s=0)`` interpolates with. It is defined
on the rectangle spanned by the cell centres (:attr:`bounds`, edges included);
points outside it raise :class:`OffroadError` (see :meth:`contains`).
Analytic surfaces are defined at every finite point.)doc")
      .def_static(
          "from_grid",
          [](const py::object& elevation, const py::object& cell_size, const py::object& origin) {
            const DoubleArray z = parse_elevation(elevation, "elevation");
            const auto [dx, dy] = parse_cell_size(cell_size);
            const auto [x0, y0] = parse_origin(origin);
            return grid_surface(z, dx, dy, x0, y0);
          },
          py::arg("elevation"), py::arg("cell_size"), py::arg("origin") = py::make_tuple(0.0, 0.0), R"doc(
The C2 interpolating spline through an elevation raster.

Parameters
----------
elevation : (rows, cols) array_like of float
    Elevation in metres, row 0 = north; every cell must be finite (fill or
    crop first) and within +-1e12 m. At least 2 rows and 2 columns: a 2 x 2
    grid is the bilinear patch through its four cells, an axis of 3 cells the
    parabola through them; 1 x 1 and 1 x N grids are refused (a spline needs
    two cell centres along each axis).
cell_size : float or (dx, dy)
    Spacing of column centres (dx, east-west) and row centres (dy,
    north-south) in metres, each within [1e-6, 1e9] m (the derivatives scale
    with 1 / dx^2). Real numbers only: bools and strings are refused.
origin : (x0, y0), optional
    Map position of the centre of the north-west cell, default (0, 0); the
    columns run east by dx, the rows south by dy. The grid's coordinates must
    stay within 1e12 cells of 0 (else a cell is lost in the rounding of its
    coordinates: give a local origin).

Returns
-------
Surface
    Defined on the rectangle of the cell centres (:attr:`bounds`): from x0
    east over cols - 1 cells, from y0 south over rows - 1 cells.

Raises
------
ValueError
    For a bad argument, naming it and its value; for a non-finite or
    out-of-range elevation, naming the first such cell and the count. Within
    these limits the spline and its derivatives are finite on all of
    :attr:`bounds`.)doc")
      .def_static(
          "from_terrain",
          [](const py::object& terrain) {
            // duck-typed (the core imports no offroad module): what it reads of an offroad.Terrain
            if (!py::hasattr(terrain, "elevation") || !py::hasattr(terrain, "cell_size")) {
              throw std::invalid_argument("terrain must be an offroad.Terrain (see offroad.load_terrain), or an "
                                          "object with its elevation and cell_size, got " +
                                          repr_of(py::type::of(terrain)));
            }
            const DoubleArray z = parse_elevation(terrain.attr("elevation"), "terrain.elevation");
            const auto [dx, dy] = parse_cell_size(terrain.attr("cell_size"));
            const py::ssize_t rows = z.shape(0), cols = z.shape(1);
            const double* d = z.data();
            py::ssize_t bad = 0, first = -1;
            for (py::ssize_t k = 0; k < z.size(); ++k)
              if (!std::isfinite(d[k]) && bad++ == 0) first = k;
            if (bad > 0) {
              std::string src;
              const py::object source = py::getattr(terrain, "source", py::none());
              if (!source.is_none()) src = " " + py::str(source).cast<std::string>();
              throw Error("the terrain" + src + " has " + std::to_string(bad) + " of its " + std::to_string(rows) +
                          " x " + std::to_string(cols) + " cells without an elevation (nodata), the first at cell " +
                          to_string(Cell{first / cols, first % cols}) +
                          "; a Surface needs an elevation at every cell: crop the terrain to a window without "
                          "nodata (Terrain.crop) or fill the holes first");
            }
            const GridFrame metric = GridFrame::metric(rows, cols, dx, dy);
            return grid_surface(z, dx, dy, metric.x0(), metric.y0());
          },
          py::arg("terrain"), R"doc(
The surface of an :class:`offroad.Terrain` in the planner's local metric frame.

(x, y) are metres exactly as :meth:`Terrain.metric_xy_of` gives them: (0, 0)
is the centre of the south-west cell, x grows eastwards and y northwards.
Obstacles are not part of the surface (the planner keeps routes off them).

Parameters
----------
terrain : Terrain
    Its elevation must be finite everywhere.

Returns
-------
Surface

Raises
------
OffroadError
    When the terrain has nodata cells (NaN elevation), with their count and the
    first one: crop the terrain (``Terrain.crop``) or fill the holes first.
ValueError
    When ``terrain`` has no ``elevation`` or ``cell_size`` (is not a Terrain).)doc")
      .def_static(
          "plane",
          [](const py::object& z0, const py::object& sx, const py::object& sy) {
            return Surface::plane(real(z0, "plane", "z0"), real(sx, "plane", "slope_x"), real(sy, "plane", "slope_y"));
          },
          py::arg("z0") = 0.0, py::arg("slope_x") = 0.0, py::arg("slope_y") = 0.0,
                  R"doc(
The plane z = z0 + slope_x x + slope_y y.

Parameters
----------
z0 : float
    Height at the origin [m].
slope_x, slope_y : float
    Rise per metre eastwards and northwards (tangents, not angles).

Returns
-------
Surface)doc")
      .def_static(
          "quadric",
          [](const py::object& z0, const py::object& a, const py::object& b, const py::object& c, const py::object& d,
             const py::object& e) {
            return Surface::quadric(real(z0, "quadric", "z0"), real(a, "quadric", "a"), real(b, "quadric", "b"),
                                    real(c, "quadric", "c"), real(d, "quadric", "d"), real(e, "quadric", "e"));
          },
          py::arg("z0") = 0.0, py::arg("a") = 0.0, py::arg("b") = 0.0,
                  py::arg("c") = 0.0, py::arg("d") = 0.0, py::arg("e") = 0.0, R"doc(
The quadric z = z0 + a x^2 + b y^2 + c x y + d x + e y.

A hill or crest for a, b < 0 (curvature 2a, 2b), a bowl for a, b > 0, a saddle
for a b < 0; its second derivatives are constant: fxx = 2a, fxy = c, fyy = 2b.

Returns
-------
Surface)doc")
      .def_static(
          "hills",
          [](const py::object& amplitude, const py::object& wavelength_x, const py::object& wavelength_y,
             const py::object& phase_x, const py::object& phase_y, const py::object& z0) {
            return Surface::hills(real(z0, "hills", "z0"), real(amplitude, "hills", "amplitude"),
                                  real(wavelength_x, "hills", "wavelength_x"), real(wavelength_y, "hills", "wavelength_y"),
                                  real(phase_x, "hills", "phase_x"), real(phase_y, "hills", "phase_y"));
          },
          py::arg("amplitude"), py::arg("wavelength_x"), py::arg("wavelength_y"), py::arg("phase_x") = 0.0,
          py::arg("phase_y") = 0.0, py::arg("z0") = 0.0, R"doc(
Sinusoidal hills z = z0 + amplitude sin(2 pi x / wavelength_x + phase_x) sin(2 pi y / wavelength_y + phase_y).

Parameters
----------
amplitude : float
    Height of the crests above z0 [m] (the hollows are as deep).
wavelength_x, wavelength_y : float
    Periods along x and y [m], > 0.
phase_x, phase_y : float
    Phases [rad].
z0 : float
    Mean height [m].

Returns
-------
Surface)doc")
      .def_static(
          "gaussian",
          [](const py::object& height, const py::object& sigma, const py::object& x0, const py::object& y0,
             const py::object& z0) {
            return Surface::gaussian(real(z0, "gaussian", "z0"), real(height, "gaussian", "height"),
                                     real(x0, "gaussian", "x0"), real(y0, "gaussian", "y0"),
                                     real(sigma, "gaussian", "sigma"));
          },
          py::arg("height"), py::arg("sigma"), py::arg("x0") = 0.0, py::arg("y0") = 0.0, py::arg("z0") = 0.0, R"doc(
A Gaussian hill z = z0 + height exp(-((x - x0)^2 + (y - y0)^2) / (2 sigma^2)).

Parameters
----------
height : float
    Height of the top above z0 [m] (negative for a hollow).
sigma : float
    Width [m], > 0; the curvature at the top is -height / sigma^2.
x0, y0 : float
    Position of the top [m].
z0 : float
    Height far from the hill [m].

Returns
-------
Surface)doc")
      .def(
          "__call__", [](const Surface& s, const py::object& x, const py::object& y) {
            return evaluate(s, x, y, {true, false, false, false, false, false})[0];
          },
          py::arg("x"), py::arg("y"), "The height z = f(x, y) [m]; the same as :meth:`z`.")
      .def(
          "z", [](const Surface& s, const py::object& x, const py::object& y) {
            return evaluate(s, x, y, {true, false, false, false, false, false})[0];
          },
          py::arg("x"), py::arg("y"), R"doc(
The height z = f(x, y) [m].

Parameters
----------
x, y : float or array_like
    Points in metres (x east, y north); arrays broadcast together.

Returns
-------
float or ndarray
    A float for two scalars, else an array of the broadcast shape.

Raises
------
ValueError
    For a coordinate that is not a finite real number, naming it and its index.
OffroadError
    For a point outside the surface, naming it and the extent.)doc")
      .def(
          "gradient",
          [](const Surface& s, const py::object& x, const py::object& y) {
            auto v = evaluate(s, x, y, {false, true, true, false, false, false});
            return py::make_tuple(v[0], v[1]);
          },
          py::arg("x"), py::arg("y"), R"doc(
The slopes (fx, fy) = (df/dx, df/dy) at (x, y).

Returns
-------
tuple of float or ndarray
    (fx, fy), rise per metre eastwards and northwards. Arguments and errors as
    for :meth:`z`.)doc")
      .def(
          "hessian",
          [](const Surface& s, const py::object& x, const py::object& y) {
            auto v = evaluate(s, x, y, {false, false, false, true, true, true});
            return py::make_tuple(v[0], v[1], v[2]);
          },
          py::arg("x"), py::arg("y"), R"doc(
The second derivatives (fxx, fxy, fyy) at (x, y) [1/m].

Returns
-------
tuple of float or ndarray
    (fxx, fxy, fyy). Arguments and errors as for :meth:`z`.)doc")
      .def(
          "eval",
          [](const Surface& s, const py::object& x, const py::object& y) {
            auto v = evaluate(s, x, y, {true, true, true, true, true, true});
            py::dict d;
            for (int k = 0; k < 6; ++k) d[kNames[k]] = v[static_cast<std::size_t>(k)];
            return d;
          },
          py::arg("x"), py::arg("y"), R"doc(
The height and all its derivatives at (x, y) in one pass.

Returns
-------
dict
    ``{"z", "fx", "fy", "fxx", "fxy", "fyy"}``, each a float or an array of the
    broadcast shape. Arguments and errors as for :meth:`z`.)doc")
      .def(
          "contains",
          [](const Surface& s, const py::object& x, const py::object& y) -> py::object {
            const Points p = parse_points(x, y, false);
            if (p.scalar) return py::bool_(s.contains(p.x, p.y));
            py::array_t<bool> out(p.shape);
            const auto* xs = static_cast<const double*>(p.xs.data());
            const auto* ys = static_cast<const double*>(p.ys.data());
            bool* o = out.mutable_data();
            for (py::ssize_t k = 0; k < p.size(); ++k) o[k] = s.contains(xs[k], ys[k]);
            return std::move(out);
          },
          py::arg("x"), py::arg("y"), R"doc(
Whether the surface is defined at (x, y): finite and inside :attr:`bounds`.

Returns
-------
bool or ndarray of bool
    False for NaN or infinite coordinates (no error).)doc")
      .def_property_readonly(
          "bounds",
          [](const Surface& s) {
            const SurfaceBounds& b = s.bounds();
            return py::make_tuple(b.x_min, b.y_min, b.x_max, b.y_max);
          },
          "(x_min, y_min, x_max, y_max) in metres, edges included: the cell centres' rectangle of a grid, "
          "infinite for analytic surfaces.")
      .def_property_readonly("kind", [](const Surface& s) { return std::string(to_string(s.kind())); },
                             "'plane', 'quadric', 'hills', 'gaussian' or 'grid'.")
      .def_property_readonly(
          "shape",
          [](const Surface& s) {
            return nothing_or(s.kind() == SurfaceKind::Grid, py::make_tuple(s.rows(), s.cols()));
          },
          "(rows, cols) of a grid surface; None for analytic surfaces.")
      .def_property_readonly(
          "cell_size",
          [](const Surface& s) {
            return nothing_or(s.kind() == SurfaceKind::Grid, py::make_tuple(s.params()[0], s.params()[1]));
          },
          "(dx, dy) in metres of a grid surface; None for analytic surfaces.")
      .def_property_readonly(
          "origin",
          [](const Surface& s) {
            return nothing_or(s.kind() == SurfaceKind::Grid, py::make_tuple(s.params()[2], s.params()[3]));
          },
          "(x0, y0): the map position of the north-west cell centre of a grid surface; None for analytic surfaces.")
      .def_property_readonly(
          "params",
          [](const Surface& s) {
            static const std::vector<std::pair<SurfaceKind, std::vector<const char*>>> names{
                {SurfaceKind::Plane, {"z0", "slope_x", "slope_y"}},
                {SurfaceKind::Quadric, {"z0", "a", "b", "c", "d", "e"}},
                {SurfaceKind::Hills, {"z0", "amplitude", "wavelength_x", "wavelength_y", "phase_x", "phase_y"}},
                {SurfaceKind::Gaussian, {"z0", "height", "x0", "y0", "sigma"}},
                {SurfaceKind::Grid, {"dx", "dy", "x0", "y0"}},
            };
            py::dict d;
            for (const auto& [kind, keys] : names)
              if (kind == s.kind())
                for (std::size_t k = 0; k < keys.size(); ++k) d[keys[k]] = s.params()[k];
            if (s.kind() == SurfaceKind::Grid) {
              d["rows"] = s.rows();
              d["cols"] = s.cols();
            }
            return d;
          },
          "The parameters by name: those of the analytic constructor, or dx, dy, x0, y0, rows, cols of a grid.")
      .def("__repr__", [](const Surface& s) { return "<Surface " + s.describe() + ">"; });
}

}  // namespace offroad::python
