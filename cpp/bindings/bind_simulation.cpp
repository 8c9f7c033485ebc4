// Bindings of the vehicle model, the controller and the CVODE closed loop.

#include "bindings.hpp"

#include "offroad/simulation.hpp"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <array>
#include <utility>

namespace py = pybind11;

namespace offroad::python {

namespace {

py::tuple vec(const Vec3& v) { return py::make_tuple(v.x(), v.y(), v.z()); }

py::dict kinematics_dict(double x, double y, double psi, double v, double delta, const Surface& surface,
                         const VehicleParams& p) {
  validate(p);
  const VehicleKinematics k = vehicle_kinematics(VehicleState{x, y, psi, v, delta}, surface.eval(x, y), p);
  py::dict d;
  d["z"] = k.surface.z;
  d["roll"] = k.roll, d["pitch"] = k.pitch;
  d["roll_rate"] = k.roll_rate, d["pitch_rate"] = k.pitch_rate, d["psi_dot"] = k.psi_dot;
  d["i_t"] = vec(k.i_t), d["j_t"] = vec(k.j_t), d["k_t"] = vec(k.k_t);
  d["i_b"] = vec(k.i_b), d["j_b"] = vec(k.j_b), d["k_b"] = vec(k.k_b);
  d["velocity"] = vec(k.velocity);
  d["omega_t"] = vec(k.omega_t), d["omega_b"] = vec(k.omega_b);
  return d;
}

void bind_structs(py::module_& m) {
  StructBinding<VehicleParams>(m, "VehicleParams", "The car (offroad::VehicleParams; Python: offroad.VehicleParams).")
      .field("wheelbase", &VehicleParams::wheelbase, "l, front to rear axle [m]")
      .field("mass", &VehicleParams::mass, "m [kg], for the normal force")
      .field("gravity", &VehicleParams::gravity, "g [m/s^2]");
  StructBinding<ControlGains>(m, "ControlGains", "Gains of the tracking controller (offroad::ControlGains).")
      .field("k1", &ControlGains::k1, "on the velocity error [1/s]")
      .field("k2", &ControlGains::k2, "on the position error [1/s^2]");
  StructBinding<ActuatorLimits>(m, "ActuatorLimits",
                                "Actuator limits, inf (-inf for accel_min) for none (offroad::ActuatorLimits; "
                                "Python: offroad.ActuatorLimits).")
      .field("delta_max", &ActuatorLimits::delta_max, "|delta| [rad]")
      .field("gamma_max", &ActuatorLimits::gamma_max, "|gamma| [rad/s]")
      .field("accel_min", &ActuatorLimits::accel_min, "a_T lower bound [m/s^2]")
      .field("accel_max", &ActuatorLimits::accel_max, "a_T upper bound [m/s^2]");
  py::enum_<ReversePoint>(m, "ReversePoint", "The point the controller tracks when reversing.")
      .value("front", ReversePoint::Front, "the front axle: exact, unstable heading")
      .value("mirror", ReversePoint::Mirror, "the front axle mirrored about the rear one: stable heading");
  using O = SimulationOptions;
  StructBinding<O>(m, "SimulationOptions", "Options of a closed-loop run (offroad::SimulationOptions; see offroad.simulate).")
      .field("rtol", &O::rtol, "CVODE relative tolerance, in (0, 1)")
      .field("atol", &O::atol, "CVODE absolute tolerance, in (0, 1)")
      .field("output_dt", &O::output_dt, "output spacing [s]")
      .field("output_times", &O::output_times, "if not empty: these times instead of output_dt (a copy: assign a new list)")
      .field("max_samples", &O::max_samples, "most outputs and control samples of one run")
      .field("control_rate", &O::control_rate, "Hz; 0 = continuous control, else zero-order hold")
      .property(
          "initial_offset", "a pair (dx, dy) of numbers",
          [](const O& o) { return py::make_tuple(o.initial_offset.x(), o.initial_offset.y()); },
          [](O& o, py::handle v) {
            const auto p = v.cast<std::pair<double, double>>();
            o.initial_offset = Eigen::Vector2d(p.first, p.second);
          },
          "start position minus r_d(t_start) (dx, dy) [m]")
      .property(
          "initial_state", "None or (x, y, psi, v, delta)",
          [](const O& o) -> py::object {
            if (!o.initial_state) return py::none();
            const VehicleState& s = *o.initial_state;
            return py::make_tuple(s.x, s.y, s.psi, s.v, s.delta);
          },
          [](O& o, py::handle v) {
            if (v.is_none()) {
              o.initial_state.reset();
              return;
            }
            const auto a = v.cast<std::array<double, 5>>();
            o.initial_state = VehicleState{a[0], a[1], a[2], a[3], a[4]};
          },
          "the car's state (x, y, psi, v, delta) at t_start, or None for one matched to the trajectory")
      .field("t_start", &O::t_start, "start time on the trajectory [s]")
      .field("t_end", &O::t_end, "end time [s]; < 0: the trajectory's duration")
      .field("bdf", &O::bdf, "False: Adams (non-stiff); True: BDF with Newton")
      .field("max_steps", &O::max_steps, "CVODE steps per segment")
      .field("min_speed", &O::min_speed, "the run ends where |v_T| falls to this [m/s]")
      .field("reverse", &O::reverse, "drive the trajectory backwards (v_T < 0)")
      .field("reverse_point", &O::reverse_point, "reversing only: the point the controller tracks");
}

}  // namespace

void bind_simulation(py::module_& m) {
  bind_structs(m);
  m.def("vehicle_kinematics", &kinematics_dict, py::arg("x"), py::arg("y"), py::arg("psi"), py::arg("v"),
        py::arg("delta"), py::arg("surface"), py::arg("vehicle") = VehicleParams{},
        "The model at one state: frames T and B, roll, pitch and their rates, r_dot, omega_T, omega_B and the "
        "no-slip yaw rate psi_dot (a dict).");
  m.def(
      "simulate",
      [](const Trajectory& trajectory, const Surface& surface, VehicleParams vehicle, ControlGains gains,
         ActuatorLimits limits, SimulationOptions options) {  // copies: the run holds no Python object
        SimulationResult r;
        {
          py::gil_scoped_release release;
          r = simulate(trajectory, surface, vehicle, gains, limits, options);
        }
        const auto n = static_cast<Index>(r.t.size());
        Eigen::Matrix<double, Eigen::Dynamic, 5, Eigen::RowMajor> state(n, 5);
        Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor> desired(n, 2), error(n, 2), inputs(n, 2);
        Eigen::Matrix<std::uint32_t, Eigen::Dynamic, 1> sat(n);
        for (Index k = 0; k < n; ++k) {
          const auto& s = r.state[static_cast<std::size_t>(k)];
          state.row(k) << s.x, s.y, s.psi, s.v, s.delta;
          desired.row(k) = r.desired[static_cast<std::size_t>(k)].transpose();
          error.row(k) = r.error[static_cast<std::size_t>(k)].transpose();
          inputs.row(k) << r.a_t[static_cast<std::size_t>(k)], r.gamma[static_cast<std::size_t>(k)];
          sat(k) = r.saturated[static_cast<std::size_t>(k)];
        }
        py::dict d;
        d["t"] = Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(r.t.data(), n));
        d["state"] = state;
        d["desired"] = desired;
        d["error_xy"] = error;
        d["inputs"] = inputs;
        d["saturated"] = sat;
        const auto arr = [n](const std::vector<double>& v) { return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(v.data(), n)); };
        d["z"] = arr(r.z), d["roll"] = arr(r.roll), d["pitch"] = arr(r.pitch), d["yaw"] = arr(r.yaw);
        d["normal_force"] = arr(r.normal_force);
        d["max_error"] = r.max_error, d["rms_error"] = r.rms_error, d["min_normal_force"] = r.min_normal_force;
        d["time_saturated"] = r.time_saturated, d["first_contact_loss"] = r.first_contact_loss;
        d["ok"] = r.ok, d["stopped"] = r.stopped, d["message"] = r.message;
        d["steps"] = r.steps, d["rhs_evals"] = r.rhs_evals, d["restarts"] = r.restarts;
        d["trajectory_duration"] = r.trajectory_duration, d["trajectory_length"] = r.trajectory_length;
        d["t_start"] = r.t_start, d["t_end"] = r.t_end, d["end_time"] = r.end_time, d["s_end"] = r.s_end;
        d["completed_fraction"] = r.completed_fraction;
        d["reverse"] = r.reverse;
        return d;
      },
      py::arg("trajectory"), py::arg("surface"), py::arg("vehicle") = VehicleParams{},
      py::arg("gains") = ControlGains{}, py::arg("limits") = ActuatorLimits{},
      py::arg("options") = SimulationOptions{},
      "Closed-loop tracking of a trajectory on a surface with CVODE (see offroad.simulate). Releases the GIL.");
}

}  // namespace offroad::python
