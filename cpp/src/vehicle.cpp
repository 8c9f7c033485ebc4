// The kinematic car on a surface and its feedback-linearising controller.

#include "offroad/vehicle.hpp"

#include "detail/format.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace offroad {

void validate(const VehicleParams& p) {
  constexpr const char* kOwner = "VehicleParams";
  detail::check(std::isfinite(p.wheelbase) && p.wheelbase > 0, kOwner, "wheelbase", p.wheelbase, "a finite length > 0 m");
  detail::check(std::isfinite(p.mass) && p.mass > 0, kOwner, "mass", p.mass, "a finite mass > 0 kg");
  detail::check(std::isfinite(p.gravity) && p.gravity > 0, kOwner, "gravity", p.gravity, "a finite acceleration > 0 m/s^2");
  detail::check(std::isfinite(p.mass * p.gravity), kOwner, "mass * gravity", p.mass * p.gravity,
                "finite (the weight m g [N])");
}

void validate(const ControlGains& g) {
  detail::check(std::isfinite(g.k1) && g.k1 > 0, "ControlGains", "k1", g.k1, "a finite gain > 0 [1/s]");
  detail::check(std::isfinite(g.k2) && g.k2 > 0, "ControlGains", "k2", g.k2, "a finite gain > 0 [1/s^2]");
}

void validate(const ActuatorLimits& l) {
  constexpr const char* kOwner = "ActuatorLimits";
  detail::check(l.delta_max > 0, kOwner, "delta_max", l.delta_max, "> 0 rad (inf: no limit)");
  detail::check(l.gamma_max > 0, kOwner, "gamma_max", l.gamma_max, "> 0 rad/s (inf: no limit)");
  detail::check(l.accel_min < 0, kOwner, "accel_min", l.accel_min, "< 0 m/s^2 (-inf: no limit)");
  detail::check(l.accel_max > 0, kOwner, "accel_max", l.accel_max, "> 0 m/s^2 (inf: no limit)");
}

VehicleKinematics vehicle_kinematics(const VehicleState& s, const SurfacePoint& sp, const VehicleParams& p) {
  VehicleKinematics k;
  k.surface = sp;
  const double fx = sp.fx, fy = sp.fy;
  const double q = 1 + fx * fx, n2 = q + fy * fy, n = std::sqrt(n2), sq = std::sqrt(q);
  // theta = atan(-f_x), phi = asin(f_y / N); cos(phi) = sqrt(1 + f_x^2) / N
  const double ct = 1 / sq, st = -fx / sq, sp_ = fy / n, cp = sq / n;
  k.pitch = std::atan(-fx);
  k.roll = std::asin(fy / n);
  k.i_t = Vec3(ct, 0, -st);
  k.j_t = Vec3(sp_ * st, cp, sp_ * ct);
  k.k_t = Vec3(cp * st, -sp_, cp * ct);
  const double cs = std::cos(s.psi), ss = std::sin(s.psi), cd = std::cos(s.delta), sd = std::sin(s.delta);
  k.i_b = cs * k.i_t + ss * k.j_t;
  k.j_b = -ss * k.i_t + cs * k.j_t;
  k.k_b = k.k_t;
  k.e = cd * k.i_b + sd * k.j_b;
  k.e_perp = -sd * k.i_b + cd * k.j_b;
  k.velocity = s.v * k.e;
  const double xd = k.velocity.x(), yd = k.velocity.y();
  const double fxd = sp.fxx * xd + sp.fxy * yd;  // d/dt f_x
  const double fyd = sp.fxy * xd + sp.fyy * yd;  // d/dt f_y
  k.pitch_rate = -fxd / q;
  const double nd = (fx * fxd + fy * fyd) / n;  // d/dt N
  k.roll_rate = (fyd * n - fy * nd) / (n2 * cp);
  k.omega_t = k.roll_rate * k.i_t + k.pitch_rate * cp * k.j_t - k.pitch_rate * sp_ * k.k_t;
  // no rear side slip: psi_dot = (1/l) (r_dot - l omega_T x i_B) . j_B
  k.psi_dot = k.velocity.dot(k.j_b) / p.wheelbase - k.omega_t.cross(k.i_b).dot(k.j_b);
  k.omega_b = k.omega_t + k.psi_dot * k.k_t;
  return k;
}

Vec3 vehicle_acceleration(const VehicleKinematics& k, const VehicleState& s, double a_t, double gamma) {
  return a_t * k.e + s.v * gamma * k.e_perp + k.omega_b.cross(k.velocity);
}

double normal_force(const VehicleKinematics& k, const Vec3& acceleration, const VehicleParams& p) {
  return k.k_b.dot(p.mass * p.gravity * Vec3(0, 0, 1) + p.mass * acceleration);
}

ControlInputs control_law(const VehicleKinematics& k, const VehicleState& s, const DesiredMotion& d,
                          const ControlGains& g, const ActuatorLimits& limits) {
  const SurfacePoint& sp = k.surface;
  const double xd = k.velocity.x(), yd = k.velocity.y();
  const double ax = d.acceleration.x() + g.k1 * (d.velocity.x() - xd) + g.k2 * (d.position.x() - s.x);
  const double ay = d.acceleration.y() + g.k1 * (d.velocity.y() - yd) + g.k2 * (d.position.y() - s.y);
  const double az = sp.fx * ax + sp.fy * ay + sp.fxx * xd * xd + 2 * sp.fxy * xd * yd + sp.fyy * yd * yd;
  const Vec3 w = Vec3(ax, ay, az) - k.omega_b.cross(k.velocity);
  const double wi = k.i_b.dot(w), wj = k.j_b.dot(w);
  const double cd = std::cos(s.delta), sd = std::sin(s.delta);
  ControlInputs u;
  u.a_t_raw = cd * wi + sd * wj;
  u.gamma_raw = (-sd * wi + cd * wj) / s.v;
  apply_limits(u, s.delta, limits);
  return u;
}

void apply_limits(ControlInputs& u, double delta, const ActuatorLimits& limits) {
  u.a_t = std::clamp(u.a_t_raw, limits.accel_min, limits.accel_max);
  if (u.a_t != u.a_t_raw) u.saturated |= kSatAccel;
  u.gamma = std::clamp(u.gamma_raw, -limits.gamma_max, limits.gamma_max);
  if (u.gamma != u.gamma_raw) u.saturated |= kSatGamma;
  apply_steering_stop(u, delta, limits);
}

void apply_steering_stop(ControlInputs& u, double delta, const ActuatorLimits& limits) {
  if ((delta >= limits.delta_max && u.gamma > 0) || (delta <= -limits.delta_max && u.gamma < 0)) {
    u.gamma = 0.0;
    u.saturated |= kSatDelta;
  }
}

VehicleState matched_state(double x, double y, const Eigen::Vector2d& velocity, double curvature, const Surface& surface,
                           const VehicleParams& p) {
  const SurfacePoint sp = surface.eval(x, y);
  VehicleState s;
  s.x = x;
  s.y = y;
  const Vec3 u(velocity.x(), velocity.y(), sp.fx * velocity.x() + sp.fy * velocity.y());
  s.v = u.norm();
  if (!(s.v > 0)) throw std::invalid_argument("the desired velocity at the start is zero: the controller needs v_T > 0");
  const VehicleKinematics k = vehicle_kinematics(VehicleState{x, y, 0, 0, 0}, sp, p);
  const double heading_t = std::atan2(u.dot(k.j_t), u.dot(k.i_t));  // = psi + delta
  s.delta = std::atan(p.wheelbase * curvature);
  s.psi = heading_t - s.delta;
  return s;
}

}  // namespace offroad
