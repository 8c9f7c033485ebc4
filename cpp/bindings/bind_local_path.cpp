// Bindings of the local path planner: waypoints, shortcuts, fillet paths, trajectories.

#include "bindings.hpp"
#include "route_common.hpp"

#include "offroad/local_path.hpp"
#include "offroad/surface.hpp"
#include "offroad/trajectory.hpp"

#include <pybind11/eigen.h>
#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace offroad::python {

namespace {

using Waypoints = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor>;

std::vector<Vec2> to_points(const Eigen::Ref<const Waypoints>& w) {
  std::vector<Vec2> out(static_cast<std::size_t>(w.rows()));
  for (Index k = 0; k < w.rows(); ++k) out[static_cast<std::size_t>(k)] = Vec2(w(k, 0), w(k, 1));
  return out;
}

// A checked view of the arrays, read in place (no copy of the grid per call):
// z and obstacles must outlive it (they are the call's arguments).
TerrainView make_grid(const Eigen::Ref<const RowMatrixXd>& z, double dx, double dy,
                      const std::optional<Eigen::Ref<const RowMatrixXu8>>& obstacles) {
  const TerrainView g(TerrainView::Elevation(z.data(), z.rows(), z.cols(), Eigen::OuterStride<>(z.outerStride())), dx,
                      dy,
                      obstacles ? TerrainView::Obstacles(obstacles->data(), obstacles->rows(), obstacles->cols(),
                                                         Eigen::OuterStride<>(obstacles->outerStride()))
                                : TerrainView::no_obstacles());
  validate(g);
  return g;
}

// Grid-based blocked test for the arcs: the cell holding a point (in the
// metric frame, GridFrame::metric) is an obstacle or off the grid.
FilletPath::BlockedFn grid_blocked(std::shared_ptr<const RowMatrixXu8> mask, double dx, double dy) {
  return [mask, frame = GridFrame::metric(mask->rows(), mask->cols(), dx, dy)](const Vec2& p) {
    Cell cell;
    if (!frame.nearest_cell(p.x(), p.y(), cell)) return true;
    return (*mask)(cell.row, cell.col) != 0;
  };
}

py::dict piece_dict(const PathPiece& p) {
  py::dict d;
  d["kind"] = p.kind == PathPiece::Kind::Line ? "line" : "arc";
  d["s0"] = p.s0;
  d["length"] = p.length;
  d["start"] = py::make_tuple(p.p0.x(), p.p0.y());
  d["heading"] = p.heading0;
  d["curvature"] = p.curvature;
  d["radius"] = p.curvature == 0.0 ? std::numeric_limits<double>::infinity() : 1.0 / std::fabs(p.curvature);
  d["corner"] = p.corner;
  return d;
}

py::dict phase_dict(const TrajectoryPhase& p) {
  py::dict d;
  d["output"] = to_string(p.output);
  d["rule"] = p.rule;
  d["cap"] = to_string(p.cap);
  d["s0"] = p.s0, d["s1"] = p.s1, d["t0"] = p.t0, d["t1"] = p.t1, d["v0"] = p.v0, d["v1"] = p.v1;
  d["accel"] = p.accel;
  py::dict props;
  for (int k = 0; k < 5; ++k) props[("p" + std::to_string(k)).c_str()] = p.p[static_cast<std::size_t>(k)];
  d["propositions"] = props;
  return d;
}

// A surface from Python: an object with .derivatives(x, y) -> (fx, fy, fxx, fxy, fyy)
// or a callable doing the same. Called with the GIL held.
SurfaceDerivatives python_surface(py::object surface) {
  if (surface.is_none()) return {};
  if (py::isinstance<Surface>(surface)) {  // compiled: no Python in the loop
    const Surface s = surface.cast<Surface>();
    return [s](double x, double y) {
      SurfacePoint p;
      if (!s.try_eval(x, y, p)) {
        // a path that ends on the surface's edge (a route to a cell of the map's edge) can be evaluated a
        // rounding error outside it: within 1e-9 of the extent, the edge's value
        const SurfaceBounds& b = s.bounds();
        const double tol = 1e-9 * std::max({1.0, std::abs(b.x_min), std::abs(b.x_max), std::abs(b.y_min),
                                            std::abs(b.y_max)});
        const double cx = std::clamp(x, b.x_min, b.x_max), cy = std::clamp(y, b.y_min, b.y_max);
        if (!(std::abs(cx - x) <= tol && std::abs(cy - y) <= tol && s.try_eval(cx, cy, p))) {
          const double nan = std::numeric_limits<double>::quiet_NaN();
          return std::array<double, 5>{nan, nan, nan, nan, nan};  // reported by the profile as off the surface
        }
      }
      return std::array<double, 5>{p.fx, p.fy, p.fxx, p.fxy, p.fyy};
    };
  }
  py::object fn = py::hasattr(surface, "derivatives") ? surface.attr("derivatives") : surface;
  if (!PyCallable_Check(fn.ptr()))
    throw std::invalid_argument("surface must have a derivatives(x, y) method or be callable, got " +
                                py::repr(surface).cast<std::string>());
  auto holder = std::make_shared<py::object>(fn);
  return [holder](double x, double y) {
    py::gil_scoped_acquire gil;
    py::object r = (*holder)(x, y);
    const auto t = r.cast<std::vector<double>>();
    if (t.size() != 5) throw std::invalid_argument("surface derivatives must be 5 numbers (fx, fy, fxx, fxy, fyy)");
    return std::array<double, 5>{t[0], t[1], t[2], t[3], t[4]};
  };
}

}  // namespace

void bind_local_path(py::module_& m) {
  m.def("merge_straight_moves", [](const Eigen::Ref<const CellArray>& cells) { return cells_array(merge_straight_moves(to_cells(cells))); },
        py::arg("cells"), "Route cells (N, 2) reduced to the first, the last and those where the move direction changes.");
  m.def(
      "segment_feasible",
      [](const Eigen::Ref<const RowMatrixXd>& z, double dx, double dy, std::optional<Eigen::Ref<const RowMatrixXu8>> obstacles,
         std::pair<Index, Index> a, std::pair<Index, Index> b, double slope_limit) {
        const TerrainView g = make_grid(z, dx, dy, obstacles);
        return segment_feasible(g, Cell{a.first, a.second}, Cell{b.first, b.second}, slope_limit);
      },
      py::arg("elevation"), py::arg("dx"), py::arg("dy"), py::arg("obstacles"), py::arg("a"), py::arg("b"),
      py::arg("slope_limit"),
      "Whether the segment between the centres of cells a and b touches only free cells and keeps the slope "
      "between samples at most one cell apart within slope_limit.");
  m.def(
      "shortcut_route",
      [](const Eigen::Ref<const RowMatrixXd>& z, double dx, double dy, std::optional<Eigen::Ref<const RowMatrixXu8>> obstacles,
         const Eigen::Ref<const CellArray>& cells, double slope_limit) {
        const TerrainView g = make_grid(z, dx, dy, obstacles);
        const auto c = to_cells(cells);
        std::vector<Cell> out;
        {
          py::gil_scoped_release release;
          out = shortcut_route(g, c, slope_limit);
        }
        return cells_array(out);
      },
      py::arg("elevation"), py::arg("dx"), py::arg("dy"), py::arg("obstacles"), py::arg("cells"), py::arg("slope_limit"),
      "Greedy line-of-sight shortcuts of a route; every segment of the result is feasible.");

  py::class_<FilletPath, std::shared_ptr<FilletPath>>(m, "FilletPath", R"doc(
Straight segments joined by circular arcs tangent to both (the paper's fillets).
Coordinates in metres, x east, y north.)doc")
      .def(py::init([](const Eigen::Ref<const Waypoints>& w, double rho, std::optional<RowMatrixXu8> obstacles, double dx,
                       double dy, double sample_step, long max_samples) {
             FilletPath::BlockedFn blocked;
             if (obstacles) {
               if (!(std::isfinite(dx) && dx > 0 && std::isfinite(dy) && dy > 0))
                 throw std::invalid_argument("dx and dy must be finite cell sizes > 0 m, got " + std::to_string(dx) +
                                             " and " + std::to_string(dy));
               blocked = grid_blocked(std::make_shared<const RowMatrixXu8>(std::move(*obstacles)), dx, dy);
             }
             return std::make_shared<FilletPath>(to_points(w), rho, blocked, sample_step, max_samples);
           }),
           py::arg("waypoints"), py::arg("rho"), py::arg("obstacles") = py::none(), py::arg("dx") = 1.0,
           py::arg("dy") = 1.0, py::arg("sample_step") = 0.1, py::arg("max_samples") = 10'000'000L,
           "Path through waypoints (N, 2) with fillet radius rho; with an obstacle mask (cells of dx x dy m in the "
           "metric frame, (0, 0) the centre of the south-west cell) arcs that enter a blocked cell get smaller radii.")
      .def_property_readonly("length", &FilletPath::length, "Path length [m].")
      .def_property_readonly("nominal_radius", &FilletPath::nominal_radius, "The rho asked for [m].")
      .def_property_readonly("breakpoints", &FilletPath::breakpoints, "Arc length at the end of each piece [m].")
      .def_property_readonly("corner_radii", &FilletPath::corner_radii,
                             "Fillet radius at each interior waypoint [m]; 0 where the path does not turn.")
      .def_property_readonly("waypoints", [](const FilletPath& p) {
        Waypoints w(static_cast<Index>(p.waypoints().size()), 2);
        for (std::size_t k = 0; k < p.waypoints().size(); ++k) w.row(static_cast<Index>(k)) = p.waypoints()[k].transpose();
        return w;
      }, "The waypoints (N, 2) the path was built through [m].")
      .def_property_readonly("pieces", [](const FilletPath& p) {
        py::list out;
        for (const PathPiece& q : p.pieces()) out.append(piece_dict(q));
        return out;
      }, "The pieces as dicts: kind, s0, length, start, heading, curvature, radius, corner.")
      .def(
          "slice", [](const FilletPath& p, double s0, double s1) { return std::make_shared<FilletPath>(p.slice(s0, s1)); },
          py::arg("s0"), py::arg("s1"),
          "The same geometry between arc lengths s0 and s1 (0 <= s0 < s1 <= length), arc length re-based at 0: "
          "pieces cut, arcs keep their radii; waypoints are the ends and each arc's corner.")
      .def(
          "evaluate",
          [](const FilletPath& p, const Eigen::Ref<const Eigen::VectorXd>& s) {
            Waypoints pos(s.size(), 2), tan(s.size(), 2);
            Eigen::VectorXd kappa(s.size()), heading(s.size());
            for (Index i = 0; i < s.size(); ++i) {
              const PathPoint q = p.at(s(i));
              pos.row(i) = q.position.transpose();
              tan.row(i) = q.tangent.transpose();
              kappa(i) = q.curvature;
              heading(i) = q.heading;
            }
            return py::make_tuple(pos, tan, kappa, heading);
          },
          py::arg("s"), "(positions (n, 2), unit tangents (n, 2), signed curvature (n,), heading (n,)) at arc lengths s.");

  StructBinding<SpeedLimit>(m, "SpeedLimit", "A speed limit the caller knows of on [s0, s1] (offroad::SpeedLimit).")
      .field("s0", &SpeedLimit::s0, "start [m] of arc length")
      .field("s1", &SpeedLimit::s1, "end [m] of arc length")
      .field("v", &SpeedLimit::v, "the limit [m/s]");
  using L = ProfileLimits;
  StructBinding<L>(m, "ProfileLimits",
                   "Limits and vehicle data of the TPSM's speed profile (offroad::ProfileLimits; Python: "
                   "offroad.TPSMConfig).")
      .field("v0", &L::v0, "nominal speed [m/s]")
      .field("psi_dot_max", &L::psi_dot_max, "yaw-rate limit [rad/s]; inf: none")
      .field("accel_max", &L::accel_max, "acceleration limit [m/s^2]")
      .field("decel_max", &L::decel_max, "braking limit [m/s^2]")
      .field("lateral_accel_max", &L::lateral_accel_max, "v^2 / r limit [m/s^2]; inf: none")
      .field("v_start", &L::v_start, "speed at the start [m/s]; NaN: as fast as the path allows")
      .field("v_end", &L::v_end, "highest speed at the end [m/s]; NaN: free")
      .field("mass", &L::mass, "[kg], for the normal force")
      .field("gravity", &L::gravity, "[m/s^2]")
      .field("normal_force_margin", &L::normal_force_margin, "F_N >= margin m g, in [0, 1)")
      .field("normal_force_step", &L::normal_force_step, "[m] spacing of the normal-force samples")
      .field("max_samples", &L::max_samples, "most normal-force samples along the path")
      .field("speed_limits", &L::speed_limits, "the caller's SpeedLimits (a copy: assign a new list)");

  py::class_<Trajectory, std::shared_ptr<Trajectory>>(m, "Trajectory", R"doc(
A fillet path with the TPSM's speed profile: r_d(t) and its derivatives.)doc")
      .def(py::init([](std::shared_ptr<FilletPath> path, const ProfileLimits& limits, py::object surface) {
             return std::make_shared<Trajectory>(*path, limits, python_surface(surface));
           }),
           py::arg("path"), py::arg("limits") = ProfileLimits{}, py::arg("surface") = py::none(),
           "The fastest profile along path under the limits (checked by ProfileLimits.validate); surface: an "
           "object with derivatives(x, y) -> (fx, fy, fxx, fxy, fyy), or such a callable, for the normal-force "
           "cap.")
      .def_property_readonly("path", [](const Trajectory& t) { return std::make_shared<FilletPath>(t.path()); },
                             "The fillet path (a copy).")
      .def_property_readonly("length", &Trajectory::length, "Path length [m].")
      .def_property_readonly("duration", &Trajectory::duration, "Time to drive the path [s].")
      .def_property_readonly("breakpoints_t", &Trajectory::breakpoints_t,
                             "Times where the acceleration of r_d jumps: phase changes and piece joints [s].")
      .def_property_readonly("phases", [](const Trajectory& t) {
        py::list out;
        for (const TrajectoryPhase& p : t.phases()) out.append(phase_dict(p));
        return out;
      }, "The TPSM phases as dicts: output, rule, cap, s0, s1, t0, t1, v0, v1, accel, propositions.")
      .def_property_readonly("caps", [](const Trajectory& t) {
        py::list out;
        for (const auto& c : t.caps()) out.append(py::make_tuple(c.s0, c.s1, c.cap, to_string(c.source)));
        return out;
      }, "Speed cap along s as (s0, s1, cap, source) tuples.")
      .def(
          "slow_stretches",
          [](const Trajectory& t, double speed) {
            py::list out;
            for (const SlowStretch& st : t.slow_stretches(speed)) {
              py::dict d;
              d["t0"] = st.t0, d["t1"] = st.t1, d["s0"] = st.s0, d["s1"] = st.s1;
              d["lowest"] = st.lowest, d["s_lowest"] = st.s_lowest;
              d["at_start"] = st.at_start, d["at_end"] = st.at_end;
              d["cap"] = to_string(st.source), d["cap_speed"] = st.cap;
              d["corner"] = st.corner, d["radius"] = st.radius, d["cause"] = st.cause;
              out.append(d);
            }
            return out;
          },
          py::arg("speed"),
          "The stretches where the planned speed is below `speed`, as dicts: t0, t1, s0, s1, lowest, s_lowest, "
          "at_start, at_end, cap, cap_speed, corner, radius, cause.")
      .def("normal_force", &Trajectory::normal_force, py::arg("s"), py::arg("v"),
           "Normal force [N] at arc length s and speed v (m g without a surface); ValueError for a non-finite s "
           "or a v whose square is not finite.")
      .def("time_at", py::vectorize(&Trajectory::time_at), py::arg("s"), "Time at which arc length s is reached [s].")
      .def(
          "sample",
          [](const Trajectory& traj, const Eigen::Ref<const Eigen::VectorXd>& t) {
            const Index n = t.size();
            Waypoints r(n, 2), v(n, 2), a(n, 2);
            Eigen::VectorXd s(n), speed(n), accel(n);
            {
              py::gil_scoped_release release;
              for (Index i = 0; i < n; ++i) {
                const TrajectorySample q = traj.at(t(i));
                r.row(i) = q.position.transpose();
                v.row(i) = q.velocity.transpose();
                a.row(i) = q.acceleration.transpose();
                s(i) = q.s, speed(i) = q.speed, accel(i) = q.accel;
              }
            }
            return py::make_tuple(r, v, a, s, speed, accel);
          },
          py::arg("t"), "(position, velocity, acceleration (n, 2 each), s, speed, ds2/dt2) at times t.");
}

}  // namespace offroad::python
