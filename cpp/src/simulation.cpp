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
#include <stdexcept>
#include <string>

namespace offroad {

namespace {

struct RhsData {
  const Trajectory* trajectory{nullptr};
  const Surface* surface{nullptr};
  const VehicleParams* vehicle{nullptr};
  const ControlGains* gains{nullptr};
  const ActuatorLimits* limits{nullptr};
  bool sampled{false};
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

DesiredMotion desired_at(const Trajectory& tr, double t) { return desired_of(tr.at(t)); }

// The inputs applied at state s: the control law's (continuous control) or the
// held ones (sampled), with the steering stop in both cases.
ControlInputs applied_inputs(const RhsData& data, const VehicleKinematics& k, const VehicleState& s,
                             const DesiredMotion& d) {
  ControlInputs u = data.sampled ? data.held : control_law(k, s, d, *data.gains, *data.limits);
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
      data.failure = "the car left the surface at x = " + detail::num(s.x) + ", y = " + detail::num(s.y) +
                     " (t = " + detail::num(t) + " s)";
      return 1;  // recoverable: CVODE retries with a smaller step, then fails if it persists
    }
    if (!(s.v > 0)) {
      data.failure = "the speed v_T reached " + detail::num(s.v) + " m/s at t = " + detail::num(t) +
                     " s; the control law is singular at v_T = 0";
      return 1;
    }
    const VehicleKinematics k = vehicle_kinematics(s, sp, *data.vehicle);
    const ControlInputs u =
        applied_inputs(data, k, s, data.sampled ? DesiredMotion{} : desired_at(*data.trajectory, t));
    yd[0] = k.velocity.x();
    yd[1] = k.velocity.y();
    yd[2] = k.psi_dot;
    yd[3] = u.a_t;
    yd[4] = u.gamma;
    return 0;
  } catch (const std::exception& e) {
    data.failure = e.what();
    return -1;
  }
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

SimulationResult simulate(const Trajectory& trajectory, const Surface& surface, const VehicleParams& vehicle,
                          const ControlGains& gains, const ActuatorLimits& limits, const SimulationOptions& opt) {
  validate(vehicle);
  validate(gains);
  validate(limits);
  if (!(opt.rtol > 0 && opt.atol > 0 && std::isfinite(opt.rtol) && std::isfinite(opt.atol)))
    throw std::invalid_argument("rtol and atol must be finite and > 0, got " + detail::num(opt.rtol) + " and " +
                                detail::num(opt.atol));
  if (!(std::isfinite(opt.output_dt) && opt.output_dt > 0))
    throw std::invalid_argument("output_dt must be a finite time > 0 s, got " + detail::num(opt.output_dt));
  if (!(std::isfinite(opt.control_rate) && opt.control_rate >= 0))
    throw std::invalid_argument("control_rate must be >= 0 Hz (0: continuous), got " + detail::num(opt.control_rate));
  if (!opt.initial_offset.allFinite()) throw std::invalid_argument("initial_offset must be finite");
  if (!(opt.max_steps > 0)) throw std::invalid_argument("max_steps must be > 0");
  if (!(opt.min_speed > 0)) throw std::invalid_argument("min_speed must be > 0, got " + detail::num(opt.min_speed));
  const double t0 = opt.t_start;
  if (!(std::isfinite(t0) && t0 >= 0 && t0 < trajectory.duration()))
    throw std::invalid_argument("t_start must be in [0, " + detail::num(trajectory.duration()) +
                                ") s (the trajectory's duration), got " + detail::num(t0));
  const double t_end = opt.t_end < 0 ? trajectory.duration() : opt.t_end;
  if (!(t_end > t0) || t_end > trajectory.duration() * (1 + 1e-12))
    throw std::invalid_argument("t_end must be in (" + detail::num(t0) + ", " + detail::num(trajectory.duration()) +
                                "] s (after t_start, up to the trajectory's duration), got " + detail::num(t_end));
  if (opt.initial_state) {
    const VehicleState& s = *opt.initial_state;
    if (opt.initial_offset.x() != 0.0 || opt.initial_offset.y() != 0.0)
      throw std::invalid_argument("give initial_offset or initial_state, not both");
    if (!(std::isfinite(s.x) && std::isfinite(s.y) && std::isfinite(s.psi) && std::isfinite(s.v) &&
          std::isfinite(s.delta)))
      throw std::invalid_argument("initial_state must be finite, got (x, y, psi, v, delta) = (" + detail::num(s.x) +
                                  ", " + detail::num(s.y) + ", " + detail::num(s.psi) + ", " + detail::num(s.v) +
                                  ", " + detail::num(s.delta) + ")");
    if (!(s.v >= opt.min_speed))
      throw std::invalid_argument("initial_state speed v must be >= min_speed " + detail::num(opt.min_speed) +
                                  " m/s (the control law is singular at 0), got " + detail::num(s.v));
  }

  RhsData data;
  data.trajectory = &trajectory, data.surface = &surface, data.vehicle = &vehicle, data.gains = &gains;
  data.limits = &limits;
  data.sampled = opt.control_rate > 0;

  // Start: the given state, or r_d(t_start) plus the offset with the velocity matched to the desired one.
  const TrajectorySample d0 = trajectory.at(t0);
  const double kappa0 = trajectory.path().at(d0.s).curvature;
  const Eigen::Vector2d p0 =
      opt.initial_state ? Eigen::Vector2d(opt.initial_state->x, opt.initial_state->y) : d0.position + opt.initial_offset;
  if (!surface.contains(p0.x(), p0.y()))
    throw std::invalid_argument("the start (" + detail::num(p0.x()) + ", " + detail::num(p0.y()) +
                                ") is outside the surface");
  const VehicleState s0 =
      opt.initial_state ? *opt.initial_state : matched_state(p0.x(), p0.y(), d0.velocity, kappa0, surface, vehicle);

  // Restart times: breakpoints and control samples; outputs every output_dt and at t_end.
  std::vector<double> bounds{t0, t_end};
  for (double b : trajectory.breakpoints_t())
    if (b > t0 && b < t_end) bounds.push_back(b);
  std::vector<double> samples;
  if (data.sampled) {
    const double h = 1.0 / opt.control_rate;
    for (long k = 0;; ++k) {
      const double ts = t0 + static_cast<double>(k) * h;
      if (ts >= t_end) break;
      samples.push_back(ts);
      if (ts > t0) bounds.push_back(ts);
    }
  }
  std::sort(bounds.begin(), bounds.end());
  std::vector<double> b2;
  for (double b : bounds)
    if (b2.empty() || b - b2.back() > 1e-12 * (1 + b)) b2.push_back(b);
  if (b2.back() != t_end) b2.back() = t_end;
  bounds.swap(b2);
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

  SimulationResult res;
  const auto record = [&](double t, const VehicleState& s) {
    SurfacePoint sp;
    if (!surface.try_eval(s.x, s.y, sp)) return false;
    const VehicleKinematics k = vehicle_kinematics(s, sp, vehicle);
    const TrajectorySample ds = trajectory.at(t);
    const ControlInputs u = applied_inputs(data, k, s, desired_of(ds));
    res.t.push_back(t);
    res.state.push_back(s);
    res.desired.push_back(ds.position);
    res.error.push_back(Eigen::Vector2d(s.x, s.y) - ds.position);
    res.z.push_back(sp.z);
    res.roll.push_back(k.roll);
    res.pitch.push_back(k.pitch);
    res.yaw.push_back(s.psi);
    res.normal_force.push_back(normal_force(k, vehicle_acceleration(k, s, u.a_t, u.gamma), vehicle));
    res.a_t.push_back(u.a_t);
    res.gamma.push_back(u.gamma);
    res.saturated.push_back(u.saturated);
    return true;
  };
  const auto held_inputs = [&](double t, const VehicleState& s) {
    SurfacePoint sp;
    if (!surface.try_eval(s.x, s.y, sp)) return false;
    const VehicleKinematics k = vehicle_kinematics(s, sp, vehicle);
    data.held = control_law(k, s, desired_at(trajectory, t), gains, limits);
    return true;
  };
  const auto off_surface = [&](double t, const VehicleState& s) {
    res.ok = false;
    res.message = "the car left the surface at x = " + detail::num(s.x) + ", y = " + detail::num(s.y) +
                  " (t = " + detail::num(t) + " s)";
  };

  Cvode cv;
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
  if (opt.bdf) {
    cv.a = SUNDenseMatrix(5, 5, cv.ctx);
    cv.ls = SUNLinSol_Dense(cv.y, cv.a, cv.ctx);
    check(CVodeSetLinearSolver(cv.mem, cv.ls, cv.a), "CVodeSetLinearSolver");
  } else {
    cv.nls = SUNNonlinSol_FixedPoint(cv.y, 0, cv.ctx);
    check(CVodeSetNonlinearSolver(cv.mem, cv.nls), "CVodeSetNonlinearSolver");
  }

  // CVODE's counters restart with every CVodeReInit: add them up per segment.
  const auto collect = [&]() {
    long nst = 0, nfe = 0;
    CVodeGetNumSteps(cv.mem, &nst);
    CVodeGetNumRhsEvals(cv.mem, &nfe);
    res.steps += nst;
    res.rhs_evals += nfe;
  };
  std::size_t next_out = 0, next_sample = 0;
  res.ok = true;
  bool stopped = false;  // the trajectory brought the car to rest (a planned end, below)
  if (data.sampled) {
    if (!held_inputs(t0, s0)) off_surface(t0, s0);
    next_sample = 1;
  }
  if (res.ok && outputs.front() == t0) {
    record(t0, s0);
    next_out = 1;
  }
  for (std::size_t i = 0; i + 1 < bounds.size() && res.ok && !stopped; ++i) {
    const double b0 = bounds[i], b1 = bounds[i + 1];
    if (i > 0) {
      if (data.sampled && next_sample < samples.size() && std::fabs(samples[next_sample] - b0) <= 1e-12 * (1 + b0)) {
        if (!held_inputs(b0, unpack(y))) {
          off_surface(b0, unpack(y));
          break;
        }
        ++next_sample;
      }
      collect();
      check(CVodeReInit(cv.mem, b0, cv.y), "CVodeReInit");
      ++res.restarts;
    }
    check(CVodeSetStopTime(cv.mem, b1), "CVodeSetStopTime");
    double t = b0;
    while (res.ok && !stopped) {
      const bool out_here = next_out < outputs.size() && outputs[next_out] <= b1 * (1 + 1e-15);
      const double target = out_here ? outputs[next_out] : b1;
      if (target > t) {
        data.failure.clear();
        const int flag = CVode(cv.mem, target, cv.y, &t, CV_NORMAL);
        if (flag < 0) {
          res.ok = false;
          res.message = "CVODE failed with " + flag_name(flag) + " at t = " + detail::num(t) +
                        " s" + (data.failure.empty() ? "" : ": " + data.failure) +
                        (cv.last_message.empty() ? "" : " (" + cv.last_message + ")");
          break;
        }
        t = target;
      }
      if (out_here) {
        const VehicleState s = unpack(y);
        if (!record(target, s)) {
          off_surface(target, s);
          break;
        }
        ++next_out;
        if (s.v < opt.min_speed) {
          if (trajectory.at(target).speed < opt.min_speed) {  // the trajectory itself comes to rest here
            stopped = true;
            res.stopped = true;
          } else {
            res.ok = false;
            res.message = "the speed fell to " + detail::num(s.v) + " m/s at t = " + detail::num(target) +
                          " s, below min_speed " + detail::num(opt.min_speed) + " (the control law is singular at 0)";
          }
        }
      }
      if (!out_here) break;
    }
  }
  collect();

  // Summary over the outputs.
  double sum2 = 0.0;
  res.min_normal_force = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < res.t.size(); ++k) {
    const double e = res.error[k].norm();
    res.max_error = std::max(res.max_error, e);
    sum2 += e * e;
    res.min_normal_force = std::min(res.min_normal_force, res.normal_force[k]);
    if (res.normal_force[k] < 0 && res.first_contact_loss < 0) res.first_contact_loss = res.t[k];
    if (res.saturated[k] != kSatNone && k + 1 < res.t.size()) res.time_saturated += res.t[k + 1] - res.t[k];
  }
  res.rms_error = res.t.empty() ? 0.0 : std::sqrt(sum2 / static_cast<double>(res.t.size()));
  if (res.ok) {
    res.message = res.stopped ? "the trajectory brought the car to rest at t = " + detail::num(res.t.back()) +
                                    " s (v_T below min_speed " + detail::num(opt.min_speed) +
                                    ", where the control law is singular): the run ends there"
                              : "reached t = " + detail::num(res.t.back()) + " s";
    if (res.first_contact_loss >= 0)
      res.message += "; the normal force fell below 0 at t = " + detail::num(res.first_contact_loss) +
                     " s (min " + detail::num(res.min_normal_force) + " N): the car would leave the ground";
  }
  return res;
}

}  // namespace offroad
