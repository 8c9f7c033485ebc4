// Closed-loop simulation with SUNDIALS CVODE (6.x and 7.x).

#include "offroad/simulation.hpp"

#include "detail/format.hpp"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_config.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

namespace offroad {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Reversing, the body heading that keeps the front axle on the path and stays
// bounded: psi*(s), the solution of the no-slip zero dynamics
// d psi / ds = sin(h(s) - psi) / l (flat ground; h the path's heading), which
// is unstable for increasing s (driving backwards) and stable for decreasing s:
// integrated backwards (RK4) from the end's steady turn, sampled every ds,
// Hermite in between.
struct ReverseHeading {
  const FilletPath* path{nullptr};
  double l{1.0}, ds{1.0};
  std::vector<double> psi, dpsi;  // psi* and d psi* / ds at s = i ds (dpsi: the Hermite tangents)

  double slope(double s, double p) const { return std::sin(path->at(s).heading - p) / l; }
  void build(const FilletPath& fp, double wheelbase) {
    path = &fp, l = wheelbase;
    const double len = fp.length();
    const double n = std::clamp(std::ceil(len / std::min(0.01, l / 100)), 1.0, 1e6);
    const auto m = static_cast<std::size_t>(n);
    ds = len / n;
    psi.assign(m + 1, 0.0);
    dpsi.assign(m + 1, 0.0);
    const PathPoint end = fp.at(len);
    psi[m] = end.heading + kPi + std::asin(std::clamp(l * end.curvature, -1.0, 1.0));
    for (std::size_t i = m; i > 0; --i) {
      const double s1 = ds * static_cast<double>(i), h = -ds, p = psi[i];
      const double k1 = dpsi[i] = slope(s1, p), k2 = slope(s1 + h / 2, p + h / 2 * k1);
      const double k3 = slope(s1 + h / 2, p + h / 2 * k2), k4 = slope(s1 + h, p + h * k3);
      psi[i - 1] = p + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    }
    dpsi[0] = slope(0.0, psi[0]);
  }
  // Called at every right-hand side evaluation: no path look-up, the tangents are tabled.
  double at(double s) const {
    const double x = std::clamp(s / ds, 0.0, static_cast<double>(psi.size() - 1));
    const auto i = std::min(static_cast<std::size_t>(x), psi.size() - 2);
    const double u = x - static_cast<double>(i), a = psi[i], b = psi[i + 1];
    const double ma = dpsi[i] * ds, mb = dpsi[i + 1] * ds;
    const double u2 = u * u, u3 = u2 * u;
    return (2 * u3 - 3 * u2 + 1) * a + (u3 - 2 * u2 + u) * ma + (-2 * u3 + 3 * u2) * b + (u3 - u2) * mb;
  }
};

// Reversing with the mirror point: the control law for P = r - 2 l i_B (the
// front axle mirrored about the rear one), tracking P_d = r_d - 2 l b(psi*),
// b = (cos psi*, sin psi*). With l psi_ddot = a_T sin(delta) + v gamma cos(delta)
// (flat ground), P_ddot = a_T (c, -s) + v gamma (-s, -c) + omega_B x r_dot +
// 2 l psi_dot^2 i_B in (i_B, j_B), c, s of delta: the matrix is its own inverse.
// Exact on flat ground (E_P'' + k1 E_P' + k2 E_P = 0, the internal dynamics
// stable reversing, the front axle on r_d when the car is on psi*); on a surface
// the terrain's rotation is left out of the inputs' effect (feedback absorbs it).
ControlInputs mirror_law(const VehicleKinematics& k, const VehicleState& s, const TrajectorySample& q,
                         const ReverseHeading& rh, const ControlGains& g, const ActuatorLimits& limits) {
  const double l = rh.l;
  const PathPoint pp = rh.path->at(q.s);
  const double ps = rh.at(q.s), d1 = std::sin(pp.heading - ps) / l;   // psi*, dpsi*/ds
  const double d2 = std::cos(pp.heading - ps) * (pp.curvature - d1) / l;  // d2psi*/ds2
  const Eigen::Vector2d b(std::cos(ps), std::sin(ps)), bp(-std::sin(ps), std::cos(ps));
  const double w = d1 * q.speed;  // psi*'s rate
  const Eigen::Vector2d pd = q.position - 2 * l * b;
  const Eigen::Vector2d pd_dot = q.velocity - 2 * l * w * bp;
  const Eigen::Vector2d pd_ddot = q.acceleration - 2 * l * ((d2 * q.speed * q.speed + d1 * q.accel) * bp - w * w * b);
  const Vec3 p_dot3 = k.velocity - 2 * l * k.omega_b.cross(k.i_b);
  const Eigen::Vector2d p(s.x - 2 * l * k.i_b.x(), s.y - 2 * l * k.i_b.y()), p_dot(p_dot3.x(), p_dot3.y());
  const Eigen::Vector2d cmd = pd_ddot + g.k1 * (pd_dot - p_dot) + g.k2 * (pd - p);
  const Vec3 drift = k.omega_b.cross(k.velocity) + 2 * l * k.psi_dot * k.psi_dot * k.i_b;
  const Vec3 wv = Vec3(cmd.x(), cmd.y(), 0.0) - drift;
  const Eigen::Vector2d ib(k.i_b.x(), k.i_b.y()), jb(k.j_b.x(), k.j_b.y());
  const Eigen::Vector2d wh(wv.x(), wv.y());
  const double wi = ib.dot(wh) / ib.squaredNorm(), wj = jb.dot(wh) / jb.squaredNorm();
  const double c = std::cos(s.delta), sn = std::sin(s.delta);
  ControlInputs u;
  u.a_t_raw = c * wi - sn * wj;
  u.gamma_raw = (-sn * wi - c * wj) / s.v;
  apply_limits(u, s.delta, limits);
  return u;
}

struct RhsData {
  const Trajectory* trajectory{nullptr};
  const Surface* surface{nullptr};
  const VehicleParams* vehicle{nullptr};
  const ControlGains* gains{nullptr};
  const ActuatorLimits* limits{nullptr};
  bool sampled{false};
  double min_speed{0.0};
  double sign{1.0};  // +1 forward, -1 in reverse: sign * v_T is the speed along the direction of travel
  const ReverseHeading* mirror{nullptr};  // reversing with the mirror point
  ControlInputs held{};
  std::string failure;  // why the right-hand side refused a point
};

VehicleState unpack(const sunrealtype* y) { return VehicleState{y[0], y[1], y[2], y[3], y[4]}; }

DesiredMotion desired_of(const TrajectorySample& s) {
  DesiredMotion d;
  d.position = s.position;
  d.velocity = s.velocity;
  d.acceleration = s.acceleration;
  return d;
}

// Why the surface gives no point under the car at (x, y) at time t.
std::string surface_failure(const Surface& surface, double x, double y, double t) {
  return (surface.contains(x, y) ? "the surface is not finite at x = " : "the car left the surface at x = ") +
         detail::num(x) + ", y = " + detail::num(y) + " (t = " + detail::num(t) + " s)";
}

// The control law's inputs at time t (the front axle's, or reversing with the mirror point its law).
ControlInputs law_at(const RhsData& data, const VehicleKinematics& k, const VehicleState& s, const TrajectorySample& q) {
  return data.mirror ? mirror_law(k, s, q, *data.mirror, *data.gains, *data.limits)
                     : control_law(k, s, desired_of(q), *data.gains, *data.limits);
}

// The inputs applied at state s: the control law's (continuous control) or the
// held ones (sampled), with the steering stop in both cases.
ControlInputs applied_inputs(const RhsData& data, const VehicleKinematics& k, const VehicleState& s,
                             const TrajectorySample& q) {
  ControlInputs u = data.sampled ? data.held : law_at(data, k, s, q);
  if (data.sampled) apply_steering_stop(u, s.delta, *data.limits);
  return u;
}

int rhs(sunrealtype t, N_Vector yv, N_Vector ydotv, void* user) {
  auto& data = *static_cast<RhsData*>(user);
  const sunrealtype* y = N_VGetArrayPointer(yv);
  sunrealtype* yd = N_VGetArrayPointer(ydotv);
  try {
    const VehicleState s = unpack(y);
    SurfacePoint sp;
    if (!data.surface->try_eval(s.x, s.y, sp)) {
      data.failure = surface_failure(*data.surface, s.x, s.y, t);
      return 1;  // recoverable: CVODE retries with a smaller step, then fails if it persists
    }
    if (!(data.sign * s.v > 0)) {
      data.failure = "the speed v_T reached " + detail::num(s.v) + " m/s at t = " + detail::num(t) + " s" +
                     (data.sign < 0 ? " reversing" : "") + "; the control law is singular at v_T = 0";
      return 1;
    }
    const VehicleKinematics k = vehicle_kinematics(s, sp, *data.vehicle);
    const ControlInputs u =
        applied_inputs(data, k, s, data.sampled ? TrajectorySample{} : data.trajectory->at(t));
    yd[0] = k.velocity.x();
    yd[1] = k.velocity.y();
    yd[2] = k.psi_dot;
    yd[3] = u.a_t;
    yd[4] = u.gamma;
    for (int i = 0; i < 5; ++i) {
      if (!std::isfinite(yd[i])) {
        data.failure = "the model's derivatives are not finite at t = " + detail::num(t) + " s (x = " +
                       detail::num(s.x) + ", y = " + detail::num(s.y) + ", v = " + detail::num(s.v) + ")";
        return 1;
      }
    }
    return 0;
  } catch (const std::exception& e) {
    data.failure = e.what();
    return -1;
  }
}

// Root of sign v_T - min_speed (v_T - min_speed forward, -v_T - min_speed in reverse): the run
// ends where the speed |v_T| falls to min_speed, between outputs too.
// CVODE marks a root function that is 0 at a (re)start inactive (and one below 0 never falls
// through 0 again), so every (re)start must be strictly above min_speed: simulate() refuses such
// a start, and a restart not above it is taken as the fall itself.
int speed_root(sunrealtype, N_Vector yv, sunrealtype* gout, void* user) {
  const auto& data = *static_cast<const RhsData*>(user);
  gout[0] = data.sign * N_VGetArrayPointer(yv)[3] - data.min_speed;
  return 0;
}

// Whether the car falling to min_speed at t is the trajectory's planned stop:
// from t on the trajectory only brakes, to an end speed of at most 2 min_speed,
// and it is already slow (within 2 min_speed). Both with the same tolerance: the
// car lags a little (sampled control more), so braking to a v_end just above
// min_speed it can fall to min_speed a moment before the end.
bool planned_stop(const Trajectory& tr, double t, double min_speed) {
  const auto& ph = tr.phases();
  if (ph.empty() || !(ph.back().v1 <= 2 * min_speed) || !(tr.at(t).speed <= 2 * min_speed)) return false;
  for (const TrajectoryPhase& p : ph)
    if (p.t1 > t + 1e-12 * (1.0 + t) && !(p.accel < 0)) return false;
  return true;
}

// The reverse counterpart of matched_state: at (x, y) with the front axle's
// horizontal velocity `velocity` (the direction of travel) and v_T < 0, so the
// body points against it. Steady turn on flat ground: psi_dot = v sin(delta) / l
// must equal the travel heading's rate kappa |v| = -kappa v, so
// sin(delta) = -l kappa (clamped to the largest turn, |l kappa| <= 1).
VehicleState matched_reverse_state(double x, double y, const Eigen::Vector2d& velocity, double curvature,
                                   const Surface& surface, const VehicleParams& p) {
  const SurfacePoint sp = surface.eval(x, y);
  const Vec3 u(velocity.x(), velocity.y(), sp.fx * velocity.x() + sp.fy * velocity.y());
  VehicleState s;
  s.x = x, s.y = y;
  s.v = -u.norm();
  if (!(s.v < 0)) throw std::invalid_argument("the desired velocity at the start is zero: the controller needs v_T < 0 "
                                              "in reverse");
  const VehicleKinematics k = vehicle_kinematics(VehicleState{x, y, 0, 0, 0}, sp, p);
  const double travel = std::atan2(u.dot(k.j_t), u.dot(k.i_t));  // direction of travel in T; e points opposite
  s.delta = -std::asin(std::clamp(p.wheelbase * curvature, -1.0, 1.0));
  s.psi = std::remainder(travel + kPi - s.delta, 2 * kPi);
  return s;
}

std::string percent(double f) { return detail::num(std::round(f * 1000.0) / 10.0) + " %"; }

// Why the car's speed fell to min_speed at t, from the planned profile, and what to change.
std::string slow_cause(const Trajectory& tr, double t, double v_car, double min_speed, bool reverse) {
  using detail::num;
  const TrajectorySample q = tr.at(t);
  const double len = tr.length();
  std::string msg = std::string(reverse ? "reversing, the car's speed |v_T| fell to " : "the car's speed fell to ") +
                    num(std::fabs(v_car)) + " m/s, min_speed " + num(min_speed) +
                    " m/s (the control law is singular at v_T = 0), at t = " + num(t) + " s, s = " + num(q.s) + " m: " +
                    percent(len > 0 ? q.s / len : 0.0) + " of the trajectory's " + num(len) + " m (" +
                    num(tr.duration()) + " s) driven. ";
  // The stretch to blame: the one holding t, or the nearest one the trajectory
  // itself crawls to or from (its speed stays within 2 min_speed from t to the
  // stretch: the car lags a little). Anywhere else the trajectory is faster
  // than that at t, and the car could not follow it.
  const SlowStretch* best = nullptr;
  double best_gap = std::numeric_limits<double>::infinity();
  const double tol = 1e-9 * (1.0 + tr.duration());
  const auto stretches = tr.slow_stretches(min_speed);
  for (const SlowStretch& st : stretches) {
    const double gap = t < st.t0 ? st.t0 - t : t > st.t1 ? t - st.t1 : 0.0;
    const bool blame = gap <= tol || (t < st.t0 ? tr.max_speed(t, st.t0) : tr.max_speed(st.t1, t)) <= 2 * min_speed;
    if (blame && gap < best_gap) best_gap = gap, best = &st;
  }
  if (best) {
    msg += "The trajectory itself slows to " + num(best->lowest) + " m/s at s = " + num(best->s_lowest) +
           " m (below min_speed from s = " + num(best->s0) + " to " + num(best->s1) + " m), by the TPSM's '" +
           to_string(best->source) + "' cap: " +
           best->cause + (best->lowest > 0 ? "; or lower min_speed below " + num(best->lowest) + " m/s" : "") + ".";
  } else {
    msg += "The trajectory's speed there is " + num(q.speed) +
           " m/s: the car could not follow it (check the initial offset or state, the actuator limits, the control "
           "rate and the gains).";
  }
  return msg;
}

#if SUNDIALS_VERSION_MAJOR < 7
void silent_handler(int, const char*, const char*, char* msg, void* user) {
  *static_cast<std::string*>(user) = msg ? msg : "";
}
#endif

// Owns the CVODE objects.
struct Cvode {
  SUNContext ctx{nullptr};
  N_Vector y{nullptr};
  void* mem{nullptr};
  SUNNonlinearSolver nls{nullptr};
  SUNMatrix a{nullptr};
  SUNLinearSolver ls{nullptr};
  std::string last_message;

  Cvode() {
#if SUNDIALS_VERSION_MAJOR >= 7
    if (SUNContext_Create(SUN_COMM_NULL, &ctx) != 0) throw std::runtime_error("SUNContext_Create failed");
    SUNContext_ClearErrHandlers(ctx);  // errors come back as return flags, reported by the caller
#else
    if (SUNContext_Create(nullptr, &ctx) != 0) throw std::runtime_error("SUNContext_Create failed");
#endif
    y = N_VNew_Serial(5, ctx);
    if (!y) {
      SUNContext_Free(&ctx);  // the destructor does not run for a constructor that throws
      throw std::runtime_error("N_VNew_Serial failed");
    }
  }
  ~Cvode() {
    if (mem) CVodeFree(&mem);
    if (nls) SUNNonlinSolFree(nls);
    if (ls) SUNLinSolFree(ls);
    if (a) SUNMatDestroy(a);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }
  Cvode(const Cvode&) = delete;
  Cvode& operator=(const Cvode&) = delete;
};

// CVodeGetReturnFlagName returns a string the caller must free (SUNDIALS 6 and 7).
std::string flag_name(int flag) {
  char* name = CVodeGetReturnFlagName(flag);
  std::string out = name ? name : ("flag " + std::to_string(flag));
  std::free(name);
  return out;
}

void check(int flag, const char* call) {
  if (flag < 0) throw std::runtime_error(std::string(call) + " failed: " + flag_name(flag));
}

}  // namespace

void validate(const SimulationOptions& o) {
  constexpr const char* kOwner = "SimulationOptions";
  using detail::check;
  // a tolerance of 1 or more leaves no accuracy
  check(o.rtol > 0 && o.rtol < 1, kOwner, "rtol", o.rtol, "a tolerance in (0, 1)");
  check(o.atol > 0 && o.atol < 1, kOwner, "atol", o.atol, "a tolerance in (0, 1)");
  check(std::isfinite(o.output_dt) && o.output_dt > 0, kOwner, "output_dt", o.output_dt, "a finite time > 0 s");
  for (std::size_t k = 0; k < o.output_times.size(); ++k)
    if (!std::isfinite(o.output_times[k]))
      throw detail::field_error(kOwner, "output_times[" + std::to_string(k) + "]", detail::num(o.output_times[k]),
                                "a finite time [s]");
  check(o.max_samples > 0, kOwner, "max_samples", o.max_samples, "a count > 0 (Python: offroad.limits.max_samples)");
  check(std::isfinite(o.control_rate) && o.control_rate >= 0, kOwner, "control_rate", o.control_rate,
        "a finite rate >= 0 Hz (0: continuous control)");
  const std::string offset = "(" + detail::num(o.initial_offset.x()) + ", " + detail::num(o.initial_offset.y()) + ")";
  if (!o.initial_offset.allFinite()) throw detail::field_error(kOwner, "initial_offset", offset, "finite (dx, dy) [m]");
  check(std::isfinite(o.t_start) && o.t_start >= 0, kOwner, "t_start", o.t_start, "a finite time >= 0 s");
  check(o.t_end < 0 || o.t_end > o.t_start, kOwner, "t_end", o.t_end,
        "a time > t_start [s], or < 0 for the trajectory's duration");
  check(o.max_steps >= 1 && o.max_steps <= 2147483647L, kOwner, "max_steps", o.max_steps,
        "an integer in [1, 2^31 - 1] (CVODE steps per segment)");
  check(std::isfinite(o.min_speed) && o.min_speed > 0, kOwner, "min_speed", o.min_speed, "a finite speed > 0 m/s");
  check(o.reverse_point == ReversePoint::Front || o.reverse_point == ReversePoint::Mirror, kOwner, "reverse_point",
        static_cast<int>(o.reverse_point), "Front or Mirror");
  if (o.initial_state) {
    const VehicleState& s = *o.initial_state;
    if (o.initial_offset.x() != 0.0 || o.initial_offset.y() != 0.0)
      throw detail::field_error(kOwner, "initial_offset", offset, "(0, 0) when initial_state is given (give one of them)");
    if (!(std::isfinite(s.x) && std::isfinite(s.y) && std::isfinite(s.psi) && std::isfinite(s.v) &&
          std::isfinite(s.delta)))
      throw detail::field_error(kOwner, "initial_state",
                                "(" + detail::num(s.x) + ", " + detail::num(s.y) + ", " + detail::num(s.psi) + ", " +
                                    detail::num(s.v) + ", " + detail::num(s.delta) + ")",
                                "finite (x, y, psi, v, delta)");
    // the control law is singular at v = 0, and the run ends where |v| falls to min_speed
    const std::string why = " (the control law is singular at 0 and the run ends where |v| falls to min_speed)";
    if (!o.reverse && !(s.v > o.min_speed))
      throw detail::field_error(kOwner, "initial_state.v", detail::num(s.v),
                                "> min_speed = " + detail::num(o.min_speed) + " m/s" + why +
                                    (s.v < 0 ? "; to drive backwards give reverse = true" : ""));
    if (o.reverse && !(s.v < -o.min_speed))
      throw detail::field_error(kOwner, "initial_state.v", detail::num(s.v),
                                "< -min_speed = " + detail::num(-o.min_speed) + " m/s reversing" + why +
                                    (s.v > 0 ? ": a car moving forwards cannot start a reverse run (bring it to rest, "
                                               "then start with v < -min_speed)"
                                             : ""));
  }
}

namespace {

// The run's span [t0, t_end] on the trajectory.
struct Span {
  double t0, t_end;
};

// The run's span within the trajectory's duration: t_start, and t_end (< 0: the duration).
Span check_times(const Trajectory& trajectory, const SimulationOptions& opt) {
  const double t0 = opt.t_start;
  if (!(t0 < trajectory.duration()))
    throw std::invalid_argument("t_start must be in [0, " + detail::num(trajectory.duration()) +
                                ") s (the trajectory's duration), got " + detail::num(t0));
  const double t_end = opt.t_end < 0 ? trajectory.duration() : opt.t_end;
  if (!(t_end - t0 > 1e-12 * (1 + t_end)) || t_end > trajectory.duration() * (1 + 1e-12))
    throw std::invalid_argument("t_end must be in (" + detail::num(t0) + ", " + detail::num(trajectory.duration()) +
                                "] s (after t_start by more than 1e-12 (1 + t_end) s, up to the trajectory's "
                                "duration), got " + detail::num(t_end));
  return {t0, t_end};
}

// Amounts of work and memory, before anything is allocated: outputs and control samples
// within max_samples.
void check_work(const Span& run, const SimulationOptions& opt) {
  const double span = run.t_end - run.t0, cap = static_cast<double>(opt.max_samples);
  const std::string limit = "max_samples " + std::to_string(opt.max_samples) + " (Python: offroad.limits.max_samples)";
  if (opt.output_times.empty()) {
    const double n_out = std::floor(span / opt.output_dt) + 2;
    if (!(n_out <= cap))
      throw std::invalid_argument("output_dt " + detail::num(opt.output_dt) + " s gives " + detail::num(n_out) +
                                  " outputs over the run's " + detail::num(span) + " s, above " + limit +
                                  ": give a larger output_dt");
  } else if (!(static_cast<double>(opt.output_times.size()) <= cap)) {
    throw std::invalid_argument("output_times holds " + std::to_string(opt.output_times.size()) + " times, above " + limit);
  }
  if (opt.control_rate > 0) {
    const double n_ctl = std::ceil(span * opt.control_rate);
    if (!(n_ctl <= cap))
      throw std::invalid_argument("control_rate " + detail::num(opt.control_rate) + " Hz gives " + detail::num(n_ctl) +
                                  " control samples over the run's " + detail::num(span) + " s, above " + limit +
                                  ": give a lower control_rate");
  }
}

// What the steps of one run share: the problem, the right-hand side's data, the result
// being filled in and why the last record or control sample failed. Not copied or moved
// (data.mirror points at reverse_heading, CVODE at data).
struct Run {
  const Trajectory& trajectory;
  const Surface& surface;
  const VehicleParams& vehicle;
  const SimulationOptions& opt;
  Span span;
  RhsData data;
  ReverseHeading reverse_heading;
  SimulationResult res;
  std::string record_failure;
  bool ended{false};  // the speed fell to min_speed: the planned stop, or a failure

  Run(const Trajectory& tr, const Surface& sf, const VehicleParams& vp, const ControlGains& gains,
      const ActuatorLimits& limits, const SimulationOptions& o, const Span& sp)
      : trajectory(tr), surface(sf), vehicle(vp), opt(o), span(sp) {
    data.trajectory = &trajectory, data.surface = &surface, data.vehicle = &vehicle, data.gains = &gains;
    data.limits = &limits;
    data.sampled = opt.control_rate > 0;
    data.min_speed = opt.min_speed;
    data.sign = opt.reverse ? -1.0 : 1.0;
    if (opt.reverse && opt.reverse_point == ReversePoint::Mirror) {
      reverse_heading.build(trajectory.path(), vehicle.wheelbase);
      data.mirror = &reverse_heading;
    }
  }
  Run(const Run&) = delete;
  Run& operator=(const Run&) = delete;

  void start_result() {
    res.trajectory_duration = trajectory.duration();
    res.trajectory_length = trajectory.length();
    res.t_start = span.t0, res.t_end = span.t_end, res.end_time = span.t0;
    res.reverse = opt.reverse;
  }

  // The outputs at t with the state s; false (nothing recorded, the reason in
  // record_failure) off the surface or where a value is not finite.
  bool record(double t, const VehicleState& s) {
    SurfacePoint sp;
    if (!surface.try_eval(s.x, s.y, sp)) {
      record_failure = surface_failure(surface, s.x, s.y, t);
      return false;
    }
    const VehicleKinematics k = vehicle_kinematics(s, sp, vehicle);
    const TrajectorySample ds = trajectory.at(t);
    const ControlInputs u = applied_inputs(data, k, s, ds);
    const double fn = normal_force(k, vehicle_acceleration(k, s, u.a_t, u.gamma), vehicle);
    const double values[] = {s.x, s.y, s.psi, s.v, s.delta, sp.z, k.roll, k.pitch, fn, u.a_t, u.gamma};
    for (double v : values) {
      if (!std::isfinite(v)) {
        record_failure = "the model's values are not finite at t = " + detail::num(t) + " s (x = " + detail::num(s.x) +
                         ", y = " + detail::num(s.y) + ", v = " + detail::num(s.v) + ", a_T = " + detail::num(u.a_t) +
                         ", gamma = " + detail::num(u.gamma) + ", F_N = " + detail::num(fn) + ")";
        return false;
      }
    }
    res.t.push_back(t);
    res.state.push_back(s);
    res.desired.push_back(ds.position);
    res.error.push_back(Eigen::Vector2d(s.x, s.y) - ds.position);
    res.z.push_back(sp.z);
    res.roll.push_back(k.roll);
    res.pitch.push_back(k.pitch);
    res.yaw.push_back(s.psi);
    res.normal_force.push_back(fn);
    res.a_t.push_back(u.a_t);
    res.gamma.push_back(u.gamma);
    res.saturated.push_back(u.saturated);
    return true;
  }

  // Sampled control: the inputs held from t on, the control law's at state s; false (the
  // reason in record_failure) off the surface or where they are not finite.
  bool held_inputs(double t, const VehicleState& s) {
    SurfacePoint sp;
    if (!surface.try_eval(s.x, s.y, sp)) {
      record_failure = surface_failure(surface, s.x, s.y, t);
      return false;
    }
    const VehicleKinematics k = vehicle_kinematics(s, sp, vehicle);
    data.held = law_at(data, k, s, trajectory.at(t));
    if (!(std::isfinite(data.held.a_t) && std::isfinite(data.held.gamma))) {
      record_failure = "the control inputs are not finite at t = " + detail::num(t) + " s (a_T = " +
                       detail::num(data.held.a_t) + ", gamma = " + detail::num(data.held.gamma) + ")";
      return false;
    }
    return true;
  }

  void fail() {  // after record or held_inputs returned false
    res.ok = false;
    res.message = record_failure;
  }

  // The speed fell to min_speed at t: the planned stop, or a failure with its cause.
  void speed_end(double t, const VehicleState& s) {
    ended = true;
    if (planned_stop(trajectory, t, opt.min_speed)) {
      res.stopped = true;
    } else {
      res.ok = false;
      res.message = slow_cause(trajectory, t, s.v, opt.min_speed, opt.reverse);
    }
  }
};

// Refuses a matched start at t_start where the trajectory is not faster than min_speed,
// with the slow stretch's cause.
void check_start_speed(const Run& run, const TrajectorySample& d0) {
  const SimulationOptions& opt = run.opt;
  const double t0 = run.span.t0;
  if (opt.initial_state || d0.speed > opt.min_speed) return;
  std::string why;
  for (const SlowStretch& st : run.trajectory.slow_stretches(opt.min_speed))
    if (st.t0 <= t0 && t0 <= st.t1) why = ": " + st.cause;
  throw std::invalid_argument("the trajectory's speed at t_start = " + detail::num(t0) + " s is " +
                              detail::num(d0.speed) + " m/s, " + (d0.speed < opt.min_speed ? "below" : "at") +
                              " min_speed " + detail::num(opt.min_speed) +
                              " m/s (the control law is singular at 0 and the run ends where the speed falls to "
                              "min_speed), so a car matched to it cannot start" + why +
                              (opt.reverse ? "; or give initial_state with v < -min_speed"
                                           : "; or give initial_state with v > min_speed"));
}

// Start: the given state, or r_d(t_start) plus the offset with the velocity matched to the desired one.
VehicleState matched_start(const Run& run) {
  const SimulationOptions& opt = run.opt;
  const TrajectorySample d0 = run.trajectory.at(run.span.t0);
  const double kappa0 = run.trajectory.path().at(d0.s).curvature;
  const Eigen::Vector2d p0 =
      opt.initial_state ? Eigen::Vector2d(opt.initial_state->x, opt.initial_state->y) : d0.position + opt.initial_offset;
  if (!run.surface.contains(p0.x(), p0.y()))
    throw std::invalid_argument("the start (" + detail::num(p0.x()) + ", " + detail::num(p0.y()) +
                                ") is outside the surface");
  check_start_speed(run, d0);
  VehicleState s0 = opt.initial_state ? *opt.initial_state
                    : opt.reverse ? matched_reverse_state(p0.x(), p0.y(), d0.velocity, kappa0, run.surface, run.vehicle)
                                  : matched_state(p0.x(), p0.y(), d0.velocity, kappa0, run.surface, run.vehicle);
  if (!opt.initial_state && run.data.mirror) {
    // matched to psi*: the body heading the path needs here (the steady turn on a long line or
    // arc, swung ahead of a turn), the steering so the front axle moves along r_d
    const double travel = s0.psi + s0.delta - kPi;
    s0.psi = std::remainder(run.data.mirror->at(d0.s), 2 * kPi);
    s0.delta = std::remainder(travel + kPi - s0.psi, 2 * kPi);
  }
  return s0;
}

// Sampled control: the times the inputs are computed, every 1 / control_rate from t0, before t_end.
std::vector<double> control_samples(const Span& span, double control_rate) {
  std::vector<double> samples;
  const double h = 1.0 / control_rate;
  for (long k = 0;; ++k) {
    const double ts = span.t0 + static_cast<double>(k) * h;
    if (ts >= span.t_end) break;
    samples.push_back(ts);
  }
  return samples;
}

// Restart times: the span's ends, the trajectory's breakpoints and the control samples in
// between, sorted, those within 1e-12 (1 + t) of the one before dropped, the last t_end.
std::vector<double> restart_times(const Trajectory& trajectory, const Span& span, const std::vector<double>& samples) {
  const double t0 = span.t0, t_end = span.t_end;
  std::vector<double> bounds{t0, t_end};
  for (double b : trajectory.breakpoints_t())
    if (b > t0 && b < t_end) bounds.push_back(b);
  for (double ts : samples)
    if (ts > t0) bounds.push_back(ts);
  std::sort(bounds.begin(), bounds.end());
  std::vector<double> b2;
  for (double b : bounds)
    if (b2.empty() || b - b2.back() > 1e-12 * (1 + b)) b2.push_back(b);
  if (b2.back() != t_end) b2.back() = t_end;
  return b2;
}

// Output times: every output_dt from t0 and at t_end, or the caller's output_times (checked).
std::vector<double> output_times(const Span& span, const SimulationOptions& opt) {
  const double t0 = span.t0, t_end = span.t_end;
  std::vector<double> outputs;
  if (opt.output_times.empty()) {
    for (long k = 0;; ++k) {
      const double to = t0 + static_cast<double>(k) * opt.output_dt;
      if (to >= t_end - 1e-12 * (1 + t_end)) break;
      outputs.push_back(to);
    }
    outputs.push_back(t_end);
  } else {
    outputs = opt.output_times;
    for (std::size_t k = 0; k < outputs.size(); ++k) {
      if (!(outputs[k] >= t0 && outputs[k] <= t_end) || (k > 0 && !(outputs[k] > outputs[k - 1])))
        throw std::invalid_argument("output_times must increase strictly within [" + detail::num(t0) + ", " +
                                    detail::num(t_end) +
                                    "] s; output_times[" + std::to_string(k) + "] = " + detail::num(outputs[k]));
    }
  }
  return outputs;
}

// CVODE set up at (t0, s0): Adams with fixed-point iteration or BDF with a dense linear
// solver, the tolerances, the step limit and the falling-speed root.
void make_integrator(Cvode& cv, const VehicleState& s0, double t0, const SimulationOptions& opt, RhsData& data) {
  sunrealtype* y = N_VGetArrayPointer(cv.y);
  y[0] = s0.x, y[1] = s0.y, y[2] = s0.psi, y[3] = s0.v, y[4] = s0.delta;
  cv.mem = CVodeCreate(opt.bdf ? CV_BDF : CV_ADAMS, cv.ctx);
  if (!cv.mem) throw std::runtime_error("CVodeCreate failed");
#if SUNDIALS_VERSION_MAJOR < 7
  CVodeSetErrHandlerFn(cv.mem, silent_handler, &cv.last_message);
#endif
  check(CVodeInit(cv.mem, rhs, t0, cv.y), "CVodeInit");
  check(CVodeSStolerances(cv.mem, opt.rtol, opt.atol), "CVodeSStolerances");
  check(CVodeSetUserData(cv.mem, &data), "CVodeSetUserData");
  check(CVodeSetMaxNumSteps(cv.mem, opt.max_steps), "CVodeSetMaxNumSteps");
  check(CVodeRootInit(cv.mem, 1, speed_root), "CVodeRootInit");
  int direction = -1;  // falling speeds only
  check(CVodeSetRootDirection(cv.mem, &direction), "CVodeSetRootDirection");
  check(CVodeSetNoInactiveRootWarn(cv.mem), "CVodeSetNoInactiveRootWarn");
  if (opt.bdf) {
    cv.a = SUNDenseMatrix(5, 5, cv.ctx);
    cv.ls = SUNLinSol_Dense(cv.y, cv.a, cv.ctx);
    check(CVodeSetLinearSolver(cv.mem, cv.ls, cv.a), "CVodeSetLinearSolver");
  } else {
    cv.nls = SUNNonlinSol_FixedPoint(cv.y, 0, cv.ctx);
    check(CVodeSetNonlinearSolver(cv.mem, cv.nls), "CVodeSetNonlinearSolver");
  }
}

// CVODE's counters restart with every CVodeReInit: add them up per segment.
void collect_counters(const Cvode& cv, SimulationResult& res) {
  long nst = 0, nfe = 0;
  CVodeGetNumSteps(cv.mem, &nst);
  CVodeGetNumRhsEvals(cv.mem, &nfe);
  res.steps += nst;
  res.rhs_evals += nfe;
}

// The restart at b0, the start of a segment after the first; false if the run ends there.
bool restart(Run& run, Cvode& cv, double b0, const std::vector<double>& samples, std::size_t& next_sample) {
  SimulationResult& res = run.res;
  // The segment before ended without a root, so above min_speed, but CVODE
  // checked the root at its last step and returns y at the stop time b0 from
  // its interpolant: within rounding, that can be at or just below
  // min_speed, where the restarted root function would start inactive.
  // That is the fall itself, at b0.
  const VehicleState sb = unpack(N_VGetArrayPointer(cv.y));
  if (!(run.data.sign * sb.v > run.opt.min_speed)) {
    if ((res.t.empty() || res.t.back() != b0) && !run.record(b0, sb)) run.fail();
    else run.speed_end(b0, sb);
    return false;
  }
  if (run.data.sampled && next_sample < samples.size() && std::fabs(samples[next_sample] - b0) <= 1e-12 * (1 + b0)) {
    if (!run.held_inputs(b0, sb)) {
      run.fail();
      return false;
    }
    ++next_sample;
  }
  collect_counters(cv, res);
  check(CVodeReInit(cv.mem, b0, cv.y), "CVodeReInit");
  ++res.restarts;
  return true;
}

// Integrates the segment [b0, b1], recording the outputs in it, until b1, a CVODE
// failure, the speed's fall to min_speed or a failed record.
void integrate_segment(Run& run, Cvode& cv, double b0, double b1, const std::vector<double>& outputs,
                       std::size_t& next_out) {
  SimulationResult& res = run.res;
  const sunrealtype* y = N_VGetArrayPointer(cv.y);
  double t = b0;
  while (res.ok && !run.ended) {
    const bool out_here = next_out < outputs.size() && outputs[next_out] <= b1 * (1 + 1e-15);
    const double target = out_here ? outputs[next_out] : b1;
    if (target > t) {
      run.data.failure.clear();
      const int flag = CVode(cv.mem, target, cv.y, &t, CV_NORMAL);
      if (flag < 0) {
        res.ok = false;
        res.message = "CVODE failed with " + flag_name(flag) + " at t = " + detail::num(t) +
                      " s" + (run.data.failure.empty() ? "" : ": " + run.data.failure) +
                      (cv.last_message.empty() ? "" : " (" + cv.last_message + ")");
        res.end_time = std::max(res.end_time, t);
        return;
      }
      if (flag == CV_ROOT_RETURN) {  // the speed fell to min_speed at t: an output there, and the end
        res.end_time = t;
        const VehicleState s = unpack(y);
        if (!run.record(t, s)) run.fail();
        else run.speed_end(t, s);
        return;
      }
      t = target;
      res.end_time = t;
    }
    if (!out_here) return;
    if (!run.record(target, unpack(y))) {
      run.fail();
      return;
    }
    ++next_out;
  }
}

// The run from s0 at t0: the first control sample and output, then segment by segment
// between the restart times, restarting CVODE at each.
void integrate_to_outputs(Run& run, Cvode& cv, const VehicleState& s0, const std::vector<double>& bounds,
                          const std::vector<double>& samples, const std::vector<double>& outputs) {
  SimulationResult& res = run.res;
  const double t0 = run.span.t0;
  std::size_t next_out = 0, next_sample = 0;
  res.ok = true;
  if (run.data.sampled) {
    if (!run.held_inputs(t0, s0)) run.fail();
    next_sample = 1;
  }
  if (res.ok && outputs.front() == t0) {
    if (!run.record(t0, s0)) run.fail();
    next_out = 1;
  }
  for (std::size_t i = 0; i + 1 < bounds.size() && res.ok && !run.ended; ++i) {
    const double b0 = bounds[i], b1 = bounds[i + 1];
    if (i > 0 && !restart(run, cv, b0, samples, next_sample)) break;
    check(CVodeSetStopTime(cv.mem, b1), "CVodeSetStopTime");
    integrate_segment(run, cv, b0, b1, outputs, next_out);
  }
  collect_counters(cv, res);
}

// Summary over the outputs: the tracking error's max and RMS, the lowest normal force and
// the first loss of contact, the time saturated, how far the run got.
void summarise_outputs(SimulationResult& res, const Trajectory& trajectory) {
  res.min_normal_force = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& e : res.error) res.max_error = std::max(res.max_error, std::hypot(e.x(), e.y()));
  double sum2 = 0.0;  // of (|E| / max |E|)^2: no overflow for huge offsets
  for (std::size_t k = 0; k < res.t.size(); ++k) {
    const double e = std::hypot(res.error[k].x(), res.error[k].y());
    if (res.max_error > 0) sum2 += (e / res.max_error) * (e / res.max_error);
    res.min_normal_force = std::min(res.min_normal_force, res.normal_force[k]);
    if (res.normal_force[k] < 0 && res.first_contact_loss < 0) res.first_contact_loss = res.t[k];
    if (res.saturated[k] != kSatNone && k + 1 < res.t.size()) res.time_saturated += res.t[k + 1] - res.t[k];
  }
  res.rms_error = res.t.empty() ? 0.0 : res.max_error * std::sqrt(sum2 / static_cast<double>(res.t.size()));
  if (res.t.empty()) res.min_normal_force = 0.0;
  res.s_end = trajectory.at(res.end_time).s;
  res.completed_fraction = res.trajectory_length > 0 ? res.s_end / res.trajectory_length : 1.0;
}

// The message of a run that went well: the end reached or the planned stop, and a loss of contact.
void summarise_message(SimulationResult& res, const SimulationOptions& opt) {
  if (!res.ok) return;
  res.message = res.stopped ? "the trajectory brought the car to rest at t = " + detail::num(res.end_time) +
                                  " s, " + detail::num(res.trajectory_duration - res.end_time) +
                                  " s before its end (" + (opt.reverse ? "reversing, |v_T|" : "v_T") +
                                  " fell to min_speed " + detail::num(opt.min_speed) +
                                  " m/s, where the control law is singular, while braking to v_end): the run ends there"
                            : "reached t_end = " + detail::num(res.end_time) + " s" + (opt.reverse ? " reversing" : "");
  if (res.first_contact_loss >= 0)
    res.message += "; the normal force fell below 0 at t = " + detail::num(res.first_contact_loss) +
                   " s (min " + detail::num(res.min_normal_force) + " N): the car would leave the ground";
}

}  // namespace

SimulationResult simulate(const Trajectory& trajectory, const Surface& surface, const VehicleParams& vehicle,
                          const ControlGains& gains, const ActuatorLimits& limits, const SimulationOptions& opt) {
  validate(vehicle);
  validate(gains);
  validate(limits);
  validate(opt);
  const Span span = check_times(trajectory, opt);  // what depends on the trajectory: the run's span
  check_work(span, opt);
  Run run(trajectory, surface, vehicle, gains, limits, opt, span);
  const VehicleState s0 = matched_start(run);
  const std::vector<double> samples = run.data.sampled ? control_samples(span, opt.control_rate) : std::vector<double>{};
  const std::vector<double> bounds = restart_times(trajectory, span, samples);
  const std::vector<double> outputs = output_times(span, opt);
  run.start_result();
  Cvode cv;
  make_integrator(cv, s0, span.t0, opt, run.data);
  integrate_to_outputs(run, cv, s0, bounds, samples, outputs);
  summarise_outputs(run.res, trajectory);
  summarise_message(run.res, opt);
  return std::move(run.res);
}

}  // namespace offroad
