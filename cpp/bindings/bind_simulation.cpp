// Bindings of the vehicle model, the controller and the CVODE closed loop.

#include "bindings.hpp"

#include "offroad/simulation.hpp"

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <array>
#include <memory>
#include <optional>
#include <string>

namespace py = pybind11;

namespace offroad::python {

namespace {

py::tuple vec(const Vec3& v) { return py::make_tuple(v.x(), v.y(), v.z()); }

}  // namespace

void bind_simulation(py::module_& m) {
  m.def(
      "vehicle_kinematics",
      [](double x, double y, double psi, double v, double delta, const Surface& surface, double wheelbase, double mass,
         double gravity) {
        VehicleParams p{wheelbase, mass, gravity};
        validate(p);
        const VehicleState s{x, y, psi, v, delta};
        const VehicleKinematics k = vehicle_kinematics(s, surface.eval(x, y), p);
        py::dict d;
        d["z"] = k.surface.z;
        d["roll"] = k.roll, d["pitch"] = k.pitch;
        d["roll_rate"] = k.roll_rate, d["pitch_rate"] = k.pitch_rate, d["psi_dot"] = k.psi_dot;
        d["i_t"] = vec(k.i_t), d["j_t"] = vec(k.j_t), d["k_t"] = vec(k.k_t);
        d["i_b"] = vec(k.i_b), d["j_b"] = vec(k.j_b), d["k_b"] = vec(k.k_b);
        d["velocity"] = vec(k.velocity);
        d["omega_t"] = vec(k.omega_t), d["omega_b"] = vec(k.omega_b);
        return d;
      },
      py::arg("x"), py::arg("y"), py::arg("psi"), py::arg("v"), py::arg("delta"), py::arg("surface"),
      py::arg("wheelbase"), py::arg("mass"), py::arg("gravity"),
      "The model at one state: frames T and B, roll, pitch and their rates, r_dot, omega_T, omega_B and the "
      "no-slip yaw rate psi_dot (a dict).");

  m.def(
      "simulate",
      [](const Trajectory& trajectory, const Surface& surface, double wheelbase, double mass, double gravity, double k1,
         double k2, double delta_max, double gamma_max, double accel_min, double accel_max, double rtol, double atol,
         double output_dt, double control_rate, std::pair<double, double> offset, double t_end, bool bdf,
         long max_steps, double min_speed, std::vector<double> output_times,
         std::optional<std::array<double, 5>> initial_state, double t_start, long max_samples, bool reverse, const std::string& reverse_point) {
        SimulationOptions o;
        if (initial_state) {
          const auto& a = *initial_state;
          o.initial_state = VehicleState{a[0], a[1], a[2], a[3], a[4]};
        }
        o.t_start = t_start;
        o.rtol = rtol, o.atol = atol, o.output_dt = output_dt, o.control_rate = control_rate;
        o.initial_offset = Eigen::Vector2d(offset.first, offset.second);
        o.t_end = t_end, o.bdf = bdf, o.max_steps = max_steps, o.min_speed = min_speed;
        o.output_times = std::move(output_times);
        o.max_samples = max_samples;
        o.reverse = reverse;
        if (reverse_point != "front" && reverse_point != "mirror")
          throw std::invalid_argument("reverse_point must be 'front' or 'mirror', got '" + reverse_point + "'");
        o.reverse_point = reverse_point == "mirror" ? ReversePoint::Mirror : ReversePoint::Front;
        const VehicleParams p{wheelbase, mass, gravity};
        const ControlGains g{k1, k2};
        ActuatorLimits l;
        l.delta_max = delta_max, l.gamma_max = gamma_max, l.accel_min = accel_min, l.accel_max = accel_max;
        SimulationResult r;
        {
          py::gil_scoped_release release;
          r = simulate(trajectory, surface, p, g, l, o);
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
      py::arg("trajectory"), py::arg("surface"), py::arg("wheelbase"), py::arg("mass"), py::arg("gravity"),
      py::arg("k1"), py::arg("k2"), py::arg("delta_max"), py::arg("gamma_max"), py::arg("accel_min"),
      py::arg("accel_max"), py::arg("rtol"), py::arg("atol"), py::arg("output_dt"), py::arg("control_rate"),
      py::arg("initial_offset"), py::arg("t_end"), py::arg("bdf"), py::arg("max_steps"), py::arg("min_speed"),
      py::arg("output_times") = std::vector<double>{}, py::arg("initial_state") = py::none(),
      py::arg("t_start") = 0.0, py::arg("max_samples") = 10'000'000L, py::arg("reverse") = false, py::arg("reverse_point") = "mirror",
      "Closed-loop tracking of a trajectory on a surface with CVODE (see offroad.simulate). Releases the GIL.");
}

}  // namespace offroad::python
