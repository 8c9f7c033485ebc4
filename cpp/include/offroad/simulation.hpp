#pragma once
/// \file simulation.hpp
/// Closed-loop tracking of a trajectory by the car on a surface, integrated
/// with SUNDIALS CVODE.

#include "offroad/trajectory.hpp"
#include "offroad/vehicle.hpp"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <vector>

namespace offroad {

/// Which point the controller tracks when reversing (SimulationOptions::reverse_point).
enum class ReversePoint {
  Front,   ///< the front axle, as forwards: exact, but the heading is unstable reversing
  Mirror,  ///< the front axle mirrored about the rear one, P = r - 2 l i_B: stable heading
};

struct SimulationOptions {
  double rtol{1e-10};           ///< CVODE relative tolerance, in (0, 1)
  double atol{1e-10};           ///< CVODE absolute tolerance (all states), in (0, 1)
  double output_dt{0.01};       ///< output spacing [s]; the end time is always an output
  std::vector<double> output_times;  ///< if not empty: these times (sorted, in [0, t_end]) instead of output_dt
  /// Most outputs (from output_dt or output_times) and most control samples
  /// (from control_rate) of one run; more is refused before anything is
  /// allocated (Python: offroad.limits.max_samples).
  long max_samples{10'000'000};
  double control_rate{0.0};     ///< Hz; 0 = continuous control, else zero-order hold at this rate
  Eigen::Vector2d initial_offset{0.0, 0.0};  ///< start position minus r_d(t_start) [m]; heading, speed, steering matched
  /// The car's state at t_start instead of one matched to the trajectory (then
  /// initial_offset must be zero): to continue a run, or to start a new
  /// trajectory from the car's current motion. v must be > min_speed (in
  /// reverse: v < -min_speed).
  std::optional<VehicleState> initial_state;
  double t_start{0.0};          ///< start time on the trajectory [s]; outputs and control samples count from here
  double t_end{-1.0};           ///< end time [s]; < 0: the trajectory's duration
  bool bdf{false};              ///< false: Adams with fixed-point iteration (non-stiff); true: BDF with Newton
  long max_steps{200000};       ///< CVODE steps per segment
  /// The run ends when v_T (reversing: -v_T) falls to this (the control law is singular at 0;
  /// found by CVODE's root finding, so between outputs too): with ok == true
  /// on the trajectory's final braking to a v_end of at most 2 min_speed (the
  /// planned stop: the car lags a little), else with ok == false and the
  /// cause. The start must be above it (a root that is 0 at the start is not
  /// seen): initial_state.v, or for a matched start the trajectory's speed at
  /// t_start, must be > min_speed.
  double min_speed{0.05};
  /// Drive the trajectory backwards: the front axle follows r_d(t), but v_T < 0
  /// and the body points against the direction of travel (psi = travel heading
  /// + pi - delta). The matched start has v = -speed and, with reverse_point
  /// Front, the reverse steady-turn steering delta = -asin(l kappa) (from
  /// psi_dot = v sin(delta) / l on flat ground; Mirror: see there); the run ends
  /// where |v_T| falls to min_speed (root of -v_T - min_speed) and
  /// initial_state.v must be < -min_speed. Reversing with the front axle as the
  /// tracked point has unstable internal (heading) dynamics: a heading error
  /// grows with an e-folding length of about the wheelbase while the position is
  /// still tracked exactly (through a line-arc joint the body jackknifes on a
  /// 12 m reverse): hence reverse_point Mirror, the default.
  bool reverse{false};
  /// Reversing only. Front: the front axle tracks r_d exactly (unstable heading).
  /// Mirror (the remedy): the controller tracks P = r - 2 l i_B to
  /// r_d - 2 l (cos psi*, sin psi*), psi*(s) the bounded body heading that
  /// keeps the front axle on the path (the no-slip zero dynamics integrated
  /// backwards from the path's end, where they are stable). Its internal
  /// dynamics are those of driving forwards, so a heading error decays (e-folding
  /// length about l) and the front axle returns to the path; a car on psi* is
  /// driven with the front axle exactly on r_d. Exact on flat ground; on a
  /// surface approximate (psi* from the horizontal path, the terrain's rotation
  /// left out of the inputs' effect: 0.1 m of error on the tests' hills). A
  /// matched start has psi = psi*(s) (on a line far from turns and on an arc the
  /// steady turn above; ahead of a turn the body is swung into it) and the
  /// steering that moves the front axle along r_d.
  ReversePoint reverse_point{ReversePoint::Mirror};
};
/// The one check of the options on their own (simulate calls it; so do Python's offroad.simulate and
/// _core.SimulationOptions.validate): tolerances in (0, 1), output_dt and min_speed finite and > 0,
/// output_times finite, max_samples > 0, control_rate finite and >= 0, initial_offset finite, t_start
/// finite and >= 0, t_end < 0 or > t_start, max_steps in [1, 2^31 - 1], and an initial_state finite,
/// with initial_offset (0, 0) and v > min_speed (reversing: v < -min_speed). Throws
/// std::invalid_argument "SimulationOptions.<field> = <value>: expected <rule>". What depends on the
/// trajectory (t_start and t_end within its duration, the sample counts, a matched start's speed) is
/// simulate's.
void validate(const SimulationOptions& options);

/// The run, sampled at the output times, and its summary.
struct SimulationResult {
  std::vector<double> t;
  std::vector<VehicleState> state;
  std::vector<Eigen::Vector2d> desired;      ///< r_d (x, y)
  std::vector<Eigen::Vector2d> error;        ///< E = (x, y) - (x_d, y_d)
  std::vector<double> z, roll, pitch, yaw;   ///< yaw = psi [rad]
  std::vector<double> normal_force;          ///< F_N [N]
  std::vector<double> a_t, gamma;            ///< inputs applied
  std::vector<unsigned> saturated;           ///< SaturationFlag bits at each output
  double max_error{0}, rms_error{0};         ///< of |E| over the outputs [m]
  double min_normal_force{0};                ///< [N]
  double time_saturated{0};                  ///< output spacing summed over outputs with a limit binding [s]
  double first_contact_loss{-1};             ///< first output time with F_N < 0, -1 if none
  /// The trajectory was driven to t_end, or to the planned stop at its end
  /// (`stopped`); false for anything else (a CVODE failure, leaving the
  /// surface, non-finite values, the speed falling to min_speed anywhere but
  /// the final braking to rest), with the reason in `message`.
  bool ok{false};
  bool stopped{false};                       ///< the speed fell to min_speed on the final braking to v_end <= 2 min_speed
  std::string message;                       ///< what happened (CVODE flag name, time, cause on failure)
  long steps{0}, rhs_evals{0}, restarts{0};  ///< CVODE work
  double trajectory_duration{0};             ///< the trajectory's duration [s]
  double trajectory_length{0};               ///< the trajectory's length [m]
  double t_start{0}, t_end{0};               ///< the run's requested start and end times [s]
  double end_time{0};                        ///< the time the integration reached [s] (t_end when it got there)
  double s_end{0};                           ///< the trajectory's arc length at end_time [m]
  double completed_fraction{0};              ///< s_end / trajectory_length: how much of the trajectory was driven
  bool reverse{false};                       ///< the run drove the trajectory backwards (v_T < 0)
};

/// Simulates the car tracking `trajectory` (in the surface's x, y frame) with
/// the feedback-linearising controller, from options.t_start to options.t_end
/// (a stretch of the trajectory; a later call with t_start at this run's end
/// and initial_state its last state continues it). Restarts the integrator at the
/// trajectory's breakpoints and at every control sample. Never returns NaNs: a
/// CVODE failure, the car leaving the surface or the speed collapsing ends the
/// run there with ok == false and the reason in message. Throws
/// std::invalid_argument for bad options (validate above, and more than max_samples outputs
/// or control samples, and a start, matched or given, not above min_speed).
SimulationResult simulate(const Trajectory& trajectory, const Surface& surface, const VehicleParams& vehicle,
                          const ControlGains& gains, const ActuatorLimits& limits, const SimulationOptions& options);

}  // namespace offroad
