#pragma once
/// \file vehicle.hpp
/// The kinematic car on a surface z = f(x, y) and its feedback-linearising
/// tracking controller (docs/vehicle_model.md, docs/controller.md; the paper's errata fixed: docs/vehicle_model.md#errata).
///
/// Frames: G ground (x east, y north, z up); T terrain, T = R_phi R_theta G with
/// roll phi = asin(f_y / N), pitch theta = atan(-f_x), N = sqrt(1 + f_x^2 + f_y^2),
/// so k_T = (-f_x, -f_y, 1) / N is the surface normal; B body, rotated by the
/// yaw psi about k_T. The reference point r is the front axle centre; the rear
/// axle is at r - l i_B. State (x, y, psi, v_T, delta), inputs a_T = dv_T/dt and
/// gamma = d delta/dt. z = f(x, y) is implied.

#include "offroad/surface.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <limits>

namespace offroad {

using Vec3 = Eigen::Vector3d;

/// Vehicle data (Python: offroad.VehicleParams).
struct VehicleParams {
  double wheelbase{2.5};   ///< l, front to rear axle [m] (a mid-size off-road car)
  double mass{1500.0};     ///< m [kg], for the normal force
  double gravity{9.80665}; ///< g [m/s^2]
};
/// The one check of VehicleParams (Python: offroad.VehicleParams and _core.VehicleParams.validate call it):
/// every field finite and > 0, and the weight mass * gravity finite. Throws std::invalid_argument
/// "VehicleParams.<field> = <value>: expected <rule>".
void validate(const VehicleParams& p);

/// (x, y, psi, v_T, delta).
struct VehicleState {
  double x{0}, y{0}, psi{0}, v{0}, delta{0};
};

/// Everything the model derives from a state on a surface.
struct VehicleKinematics {
  SurfacePoint surface;          ///< f and its derivatives at (x, y)
  double roll{0}, pitch{0};      ///< phi, theta [rad]
  Vec3 i_t, j_t, k_t;            ///< terrain frame T in G
  Vec3 i_b, j_b, k_b;            ///< body frame B in G
  Vec3 e, e_perp;                ///< direction of the front wheel and its left normal
  Vec3 velocity;                 ///< r_dot [m/s], in the tangent plane
  double roll_rate{0}, pitch_rate{0};  ///< phi_dot, theta_dot [rad/s]
  Vec3 omega_t, omega_b;         ///< angular velocities of T and B [rad/s]
  double psi_dot{0};             ///< no-slip yaw rate [rad/s]
};

/// The frames, velocities and no-slip yaw rate of a state at surface point `sp`.
/// psi_dot = (1/l) (r_dot - l omega_T x i_B) . j_B = v sin(delta) / l + theta_dot sin(phi)
/// (the paper prints a leading minus sign: an erratum; this reduces to the
/// kinematic bicycle on flat ground).
VehicleKinematics vehicle_kinematics(const VehicleState& s, const SurfacePoint& sp, const VehicleParams& p);

/// r_ddot = a_T e + v_T gamma e_perp + omega_B x r_dot.
Vec3 vehicle_acceleration(const VehicleKinematics& k, const VehicleState& s, double a_t, double gamma);

/// F_N = k_B . (m g k_G + m r_ddot) [N].
double normal_force(const VehicleKinematics& k, const Vec3& acceleration, const VehicleParams& p);

/// The desired horizontal motion at one time: position, velocity, acceleration.
struct DesiredMotion {
  Eigen::Vector2d position{0, 0}, velocity{0, 0}, acceleration{0, 0};
};

struct ControlGains {
  double k1{10.0};  ///< on the velocity error [1/s]
  double k2{20.0};  ///< on the position error [1/s^2]
};
/// Both gains finite and > 0; throws std::invalid_argument "ControlGains.<field> = <value>: expected <rule>".
void validate(const ControlGains& g);

/// Actuator limits; infinite by default: inf (-inf for accel_min) means no limit.
struct ActuatorLimits {
  double delta_max{std::numeric_limits<double>::infinity()};  ///< |delta| [rad]
  double gamma_max{std::numeric_limits<double>::infinity()};  ///< |gamma| [rad/s]
  double accel_min{-std::numeric_limits<double>::infinity()}; ///< a_T lower bound [m/s^2]
  double accel_max{std::numeric_limits<double>::infinity()};  ///< a_T upper bound [m/s^2]
};
/// delta_max, gamma_max, accel_max > 0 and accel_min < 0, infinities allowed (no limit), NaN refused;
/// throws std::invalid_argument "ActuatorLimits.<field> = <value>: expected <rule>".
void validate(const ActuatorLimits& l);

/// Which limits bound an input (bit flags).
enum SaturationFlag : unsigned { kSatNone = 0, kSatAccel = 1, kSatGamma = 2, kSatDelta = 4 };

/// Inputs of the feedback-linearising controller, before and after the limits.
struct ControlInputs {
  double a_t{0}, gamma{0};          ///< applied (limited)
  double a_t_raw{0}, gamma_raw{0};  ///< as the control law asks
  unsigned saturated{kSatNone};
};

/// The controller of docs/controller.md#control-law: commanded horizontal acceleration
/// x_ddot = x_d_ddot + k1 (x_d_dot - x_dot) + k2 (x_d - x) (same for y), z_ddot
/// from the surface constraint, then [a_T; gamma] = [[c_d, s_d], [-s_d / v, c_d / v]]
/// [i_B . w; j_B . w] with w = r_ddot_des - omega_B x r_dot. Singular at v_T = 0:
/// callers must keep v_T > 0. delta at its limit stops gamma from pushing it further.
ControlInputs control_law(const VehicleKinematics& k, const VehicleState& s, const DesiredMotion& d,
                          const ControlGains& g, const ActuatorLimits& limits);

/// The limits on the inputs the law asks for (u.a_t_raw, u.gamma_raw): a_T and
/// gamma clamped into u.a_t, u.gamma with their flags, then the steering stop.
void apply_limits(ControlInputs& u, double delta, const ActuatorLimits& limits);

/// The steering stop: with delta at its limit, gamma may not push it further
/// (set to 0 and flagged). Applies to held (sampled) inputs as well.
void apply_steering_stop(ControlInputs& u, double delta, const ActuatorLimits& limits);

/// Heading, speed and steering that put a car at position (x, y) with the
/// horizontal velocity `velocity` (so r_dot matches the desired velocity) and
/// the steady-turn steering delta = atan(l * curvature) for a horizontal path
/// curvature `curvature`.
VehicleState matched_state(double x, double y, const Eigen::Vector2d& velocity, double curvature, const Surface& surface,
                           const VehicleParams& p);

}  // namespace offroad
