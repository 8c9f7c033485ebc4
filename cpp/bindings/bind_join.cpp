// Bindings of the join search (hybrid A* with Reeds-Shepp expansions), the
// Reeds-Shepp curves and the free-run probe.

#include "bindings.hpp"

#include "offroad/join_search.hpp"
#include "offroad/reeds_shepp.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace py = pybind11;

namespace offroad::python {

namespace {

using U8Array = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>;
using F64Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::pair<double, double> cell_size_of(const py::object& v) {
  const auto fail = [&]() {
    return std::invalid_argument("cell_size must be a number or a pair (dx, dy) in metres, got " + repr_of(v));
  };
  if (py::isinstance<py::str>(v) || py::isinstance<py::bytes>(v)) throw fail();
  double dx = 0.0, dy = 0.0;
  if (py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v) ||
      (py::isinstance<py::array>(v) && py::reinterpret_borrow<py::array>(v).ndim() == 0)) {
    dx = dy = v.cast<double>();
  } else {
    try {
      std::tie(dx, dy) = v.cast<std::pair<double, double>>();
    } catch (const py::cast_error&) {
      throw fail();
    }
  }
  if (!(std::isfinite(dx) && dx > 0 && std::isfinite(dy) && dy > 0))
    throw std::invalid_argument("cell_size must be finite and > 0 m, got " + repr_of(v));
  return {dx, dy};
}

Pose2 pose_of(const py::object& v, const char* name) {
  const auto fail = [&]() {
    return std::invalid_argument(std::string(name) + " must be a pose (x, y, heading) of finite numbers, got " + repr_of(v));
  };
  if (py::isinstance<py::str>(v) || py::isinstance<py::bytes>(v)) throw fail();
  std::vector<double> p;
  try {
    p = v.cast<std::vector<double>>();
  } catch (const py::cast_error&) {
    throw fail();
  }
  if (p.size() != 3 || !(std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]))) throw fail();
  return Pose2{p[0], p[1], p[2]};
}

// The map arrays, checked: (rows, cols) each, the same shape.
struct MapArrays {
  U8Array blocked;
  F64Array elevation;
  JoinMap map;
};

MapArrays map_of(const py::object& blocked, const py::object& elevation, const py::object& cell_size, double slope_limit) {
  MapArrays m;
  m.blocked = U8Array::ensure(blocked);
  m.elevation = F64Array::ensure(elevation);
  if (!m.blocked || m.blocked.ndim() != 2)
    throw std::invalid_argument("blocked must be a 2-D array (rows, cols) of 0 / nonzero, got " + repr_of(blocked));
  if (!m.elevation || m.elevation.ndim() != 2)
    throw std::invalid_argument("elevation must be a 2-D float array (rows, cols), got " + repr_of(elevation));
  if (m.blocked.shape(0) != m.elevation.shape(0) || m.blocked.shape(1) != m.elevation.shape(1))
    throw std::invalid_argument("blocked has shape (" + std::to_string(m.blocked.shape(0)) + ", " +
                                std::to_string(m.blocked.shape(1)) + ") but elevation (" +
                                std::to_string(m.elevation.shape(0)) + ", " + std::to_string(m.elevation.shape(1)) + ")");
  if (m.blocked.shape(0) < 1 || m.blocked.shape(1) < 1) throw std::invalid_argument("the grid is empty");
  const auto [dx, dy] = cell_size_of(cell_size);
  if (!(slope_limit >= 0)) throw std::invalid_argument("slope_limit must be >= 0 (inf for none), got " + repr_of(py::float_(slope_limit)));
  m.map.blocked = m.blocked.data();
  m.map.elevation = m.elevation.data();
  m.map.rows = m.blocked.shape(0);
  m.map.cols = m.blocked.shape(1);
  m.map.dx = dx;
  m.map.dy = dy;
  m.map.slope_limit = slope_limit;
  return m;
}

// An (n, width) float array, row k filled by fill(items[k], row pointer).
template <class T, class Fill>
py::array_t<double> rows_array(const std::vector<T>& items, std::size_t width, Fill&& fill) {
  py::array_t<double> a({static_cast<py::ssize_t>(items.size()), static_cast<py::ssize_t>(width)});
  double* row = a.mutable_data();
  for (const T& item : items) {
    fill(item, row);
    row += width;
  }
  return a;
}

py::dict result_dict(const JoinResult& r) {
  py::dict d;
  d["ok"] = r.ok;
  d["reason"] = r.reason;
  d["target"] = r.target;
  d["cost"] = r.ok ? r.cost : std::numeric_limits<double>::infinity();
  d["length"] = r.length;
  d["reverse_length"] = r.reverse_length;
  d["expansions"] = r.expansions;
  d["seconds"] = r.seconds;
  py::list segs;
  for (const JoinSegment& g : r.segments) {
    py::dict s;
    s["direction"] = g.direction;
    s["length"] = g.length;
    s["waypoints"] = rows_array(g.waypoints, 2, [](const Vec2& p, double* v) { v[0] = p.x(), v[1] = p.y(); });
    segs.append(s);
  }
  d["segments"] = segs;
  d["path"] = rows_array(r.path, 4, [](const JoinSample& q, double* v) {
    v[0] = q.x, v[1] = q.y, v[2] = q.travel_heading, v[3] = q.direction;
  });
  d["cusps"] = rows_array(r.cusps, 3, [](const Pose2& p, double* v) { v[0] = p.x, v[1] = p.y, v[2] = p.heading; });
  return d;
}

}  // namespace

void bind_join(py::module_& m) {
  using O = JoinOptions;
  StructBinding<O>(m, "JoinOptions", "Options of the join search (offroad::JoinOptions; see join_search).")
      .field("turning_radius", &O::turning_radius, "minimum turning radius [m], > 0")
      .field("start_direction", &O::start_direction, "+1 the car rolls forward, -1 in reverse, 0 at rest")
      .field("first_cusp_min", &O::first_cusp_min, "the first segment's least length before a cusp [m]")
      .field("heading_bins", &O::heading_bins, "heading bins of the closed set")
      .field("step", &O::step, "primitive arc length [m]; <= 0: 1.5 max(dx, dy)")
      .field("allow_reverse", &O::allow_reverse, "whether the car may reverse")
      .field("reverse_factor", &O::reverse_factor, "cost multiplier of the length driven in reverse")
      .field("cusp_penalty_m", &O::cusp_penalty_m, "cost alpha_d * this per direction change; < 0: turning_radius")
      .field("margin", &O::margin, "clearance box half-width [m]; <= 0: 0.1 min(dx, dy)")
      .field("max_expansions", &O::max_expansions, "node expansions before giving up")
      .field("analytic_reach", &O::analytic_reach, "reach of the Reeds-Shepp expansion [m]; <= 0: max(6 R, 12 step)")
      .field("analytic_targets", &O::analytic_targets, "targets tried per analytic attempt")
      .field("analytic_every", &O::analytic_every, "expansions between analytic attempts")
      .field("analytic_candidates", &O::analytic_candidates, "Reeds-Shepp candidates checked per target and attempt")
      .field("improve_expansions", &O::improve_expansions, "expansions spent looking for a cheaper join")
      .field("max_seconds", &O::max_seconds, "wall-clock budget [s]; <= 0: none");

  m.def(
      "join_search",
      [](const py::object& blocked, const py::object& elevation, const py::object& cell_size, double slope_limit,
         const py::object& values, double alpha_m, double alpha_d, const py::object& start, const py::object& targets,
         const py::object& target_costs, const JoinOptions& options, const py::kwargs& fields) {
        const JoinOptions o = with_fields(options, "JoinOptions", py::args(), fields);
        MapArrays ma = map_of(blocked, elevation, cell_size, slope_limit);
        const F64Array v = F64Array::ensure(values);
        if (!v || v.ndim() != 2 || v.shape(0) != ma.map.rows || v.shape(1) != ma.map.cols)
          throw std::invalid_argument("values must be a float array of the grid's shape (" + std::to_string(ma.map.rows) +
                                      ", " + std::to_string(ma.map.cols) + "), got " +
                                      (v ? "shape " + repr_of(py::cast(std::vector<py::ssize_t>(v.shape(), v.shape() + v.ndim())))
                                         : repr_of(values)));
        const Pose2 s = pose_of(start, "start");
        const F64Array t = F64Array::ensure(targets);
        if (!t || t.ndim() != 2 || t.shape(1) != 3 || t.shape(0) < 1)
          throw std::invalid_argument("targets must be a (K, 3) float array of poses (x, y, heading), K >= 1, got " +
                                      repr_of(targets));
        const F64Array c = F64Array::ensure(target_costs);
        if (!c || c.ndim() != 1 || c.shape(0) != t.shape(0))
          throw std::invalid_argument("target_costs must be a (K,) float array, K = " + std::to_string(t.shape(0)) +
                                      " targets, got " + repr_of(target_costs));
        std::vector<Pose2> tv(static_cast<std::size_t>(t.shape(0)));
        std::vector<double> cv(static_cast<std::size_t>(t.shape(0)));
        {
          const auto tu = t.unchecked<2>();
          const auto cu = c.unchecked<1>();
          for (py::ssize_t k = 0; k < t.shape(0); ++k) {
            tv[static_cast<std::size_t>(k)] = Pose2{tu(k, 0), tu(k, 1), tu(k, 2)};
            cv[static_cast<std::size_t>(k)] = cu(k);
          }
        }
        JoinResult r;
        {
          py::gil_scoped_release release;
          r = join_search(ma.map, v.data(), alpha_m, alpha_d, s, tv, cv, o);
        }
        return result_dict(r);
      },
      py::arg("blocked"), py::arg("elevation"), py::arg("cell_size"), py::arg("slope_limit"), py::arg("values"),
      py::arg("alpha_m"), py::arg("alpha_d"), py::arg("start"), py::arg("targets"), py::arg("target_costs"),
      py::arg("options") = JoinOptions{},
      R"doc(
Hybrid-A* join search from the car's pose to a pose on the grid route, forward
and in reverse at the minimum turning radius, ended by a Reeds-Shepp path whose
last segment is forward. Frame: the metric frame of Terrain.metric_xy_of
((0, 0) the centre of the south-west cell, x east, y north). blocked
(rows, cols) nonzero = obstacle; elevation (rows, cols), NaN = blocked;
values: the route planner's V (inf = unreachable);
start (x, y, heading); targets (K, 3) poses on the route with target_costs (K,).
options: a JoinOptions (checked by its validate()); keyword arguments set its
fields by name (join_search(..., turning_radius=2.0) is
join_search(..., JoinOptions(turning_radius=2.0))). Returns a dict: ok, reason, target, cost,
length, reverse_length, expansions, seconds, segments (list of dicts: direction,
length, waypoints (n, 2) for FilletPath(waypoints, turning_radius)), path (m, 4):
x, y, travel heading, direction at spacing <= margin (each segment's ends
included), cusps (c, 3): x, y, body heading. Releases the GIL.)doc");

  m.def(
      "reeds_shepp",
      [](const py::object& from, const py::object& to, double radius) {
        const Pose2 a = pose_of(from, "from"), b = pose_of(to, "to");
        const auto best = reeds_shepp_shortest(a, b, radius);
        std::vector<std::pair<std::string, double>> out;
        if (best)
          for (const RSSegment& g : best->segments) out.emplace_back(std::string(1, g.kind), g.length);
        return out;
      },
      py::arg("from_"), py::arg("to"), py::arg("radius"),
      "The shortest Reeds-Shepp path between poses (x, y, heading) with turning radius > 0: a list of (kind, length) "
      "with kind 'L', 'S' or 'R' and the length in metres, < 0 in reverse.");

  m.def(
      "free_run",
      [](const py::object& blocked, const py::object& elevation, const py::object& cell_size, double slope_limit,
         const py::object& pose, int direction, double curvature, double max_length, double margin) {
        MapArrays ma = map_of(blocked, elevation, cell_size, slope_limit);
        const Pose2 p = pose_of(pose, "pose");
        py::gil_scoped_release release;
        return free_run(ma.map, p, direction, curvature, max_length, margin);
      },
      py::arg("blocked"), py::arg("elevation"), py::arg("cell_size"), py::arg("slope_limit"), py::arg("pose"),
      py::arg("direction"), py::arg("curvature"), py::arg("max_length"), py::arg("margin") = -1.0,
      "Free length [m] along one arc (signed curvature, > 0 turns the body left driven forward) or straight (0) from "
      "pose (x, y, heading) in direction +1 / -1, up to max_length, with the join search's box and slope checks; "
      "0 when the pose itself is not free. margin <= 0: 0.1 min(dx, dy).");
}

}  // namespace offroad::python
