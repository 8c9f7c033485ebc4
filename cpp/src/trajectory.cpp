// The speed profile along a fillet path, its TPSM reading, and r_d(t).

#include "offroad/trajectory.hpp"

#include "offroad/errors.hpp"

#include "detail/format.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace offroad {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Length of the stretch in which the speed goes from v to w at constant |a|.
double phase_length(double v, double w, double a) { return std::fabs(w * w - v * v) / (2 * a); }

}  // namespace

const char* to_string(TpsmOutput output) {
  switch (output) {
    case TpsmOutput::ACC: return "ACC";
    case TpsmOutput::DEC: return "DEC";
    case TpsmOutput::CV: return "CV";
  }
  return "?";
}

const char* to_string(SpeedCap cap) {
  switch (cap) {
    case SpeedCap::Nominal: return "nominal";
    case SpeedCap::Turn: return "turn";
    case SpeedCap::NormalForce: return "normal_force";
    case SpeedCap::End: return "end";
    case SpeedCap::Known: return "known space";
  }
  return "?";
}

int tpsm_rule(TpsmOutput output, SpeedCap cap) {
  if (output == TpsmOutput::DEC) return cap == SpeedCap::NormalForce ? 1 : cap == SpeedCap::Turn ? 2 : 3;
  return output == TpsmOutput::ACC ? 4 : 5;
}

void validate(const ProfileLimits& l) {
  constexpr const char* kOwner = "ProfileLimits";
  using detail::check;
  // Speeds are squared (v^2 / (2 a) is a braking distance): their squares must be finite too.
  check(std::isfinite(l.v0 * l.v0) && l.v0 > 0, kOwner, "v0", l.v0, "a finite speed > 0 m/s whose square is finite (below 1e154)");
  check(l.psi_dot_max > 0, kOwner, "psi_dot_max", l.psi_dot_max, "> 0 rad/s (inf: no limit)");
  check(std::isfinite(l.accel_max) && l.accel_max > 0, kOwner, "accel_max", l.accel_max, "a finite acceleration > 0 m/s^2");
  check(std::isfinite(l.decel_max) && l.decel_max > 0, kOwner, "decel_max", l.decel_max, "a finite deceleration > 0 m/s^2");
  check(l.lateral_accel_max > 0, kOwner, "lateral_accel_max", l.lateral_accel_max, "> 0 m/s^2 (inf: no limit)");
  check(std::isnan(l.v_start) || (std::isfinite(l.v_start * l.v_start) && l.v_start >= 0), kOwner, "v_start", l.v_start,
        "a speed >= 0 m/s below 1e154 (NaN: as fast as the path allows)");
  check(std::isnan(l.v_end) || (std::isfinite(l.v_end * l.v_end) && l.v_end >= 0), kOwner, "v_end", l.v_end,
        "a speed >= 0 m/s below 1e154 (NaN: free)");
  check(std::isfinite(l.mass) && l.mass > 0, kOwner, "mass", l.mass, "a finite mass > 0 kg");
  check(std::isfinite(l.gravity) && l.gravity > 0, kOwner, "gravity", l.gravity, "a finite acceleration > 0 m/s^2");
  check(std::isfinite(l.mass * l.gravity), kOwner, "mass * gravity", l.mass * l.gravity, "finite (the weight m g [N])");
  check(l.normal_force_margin >= 0 && l.normal_force_margin < 1, kOwner, "normal_force_margin", l.normal_force_margin,
        "in [0, 1) (a fraction of m g)");
  check(std::isfinite(l.normal_force_step) && l.normal_force_step > 0, kOwner, "normal_force_step", l.normal_force_step,
        "a finite length > 0 m");
  check(l.max_samples > 0, kOwner, "max_samples", l.max_samples, "a count > 0 (Python: offroad.limits.max_samples)");
  for (std::size_t k = 0; k < l.speed_limits.size(); ++k) {
    const SpeedLimit& q = l.speed_limits[k];
    const std::string field = "speed_limits[" + std::to_string(k) + "]";
    const std::string value = "(" + detail::num(q.s0) + ", " + detail::num(q.s1) + ", " + detail::num(q.v) + ")";
    if (!(std::isfinite(q.s0) && std::isfinite(q.s1) && q.s0 < q.s1))
      throw detail::field_error(kOwner, field, value, "(s0, s1, v) with finite arc lengths s0 < s1 [m]");
    if (!(std::isfinite(q.v * q.v) && q.v >= 0))
      throw detail::field_error(kOwner, field, value, "(s0, s1, v) with a speed v >= 0 m/s below 1e154");
  }
}

double Trajectory::normal_force(double s, double v) const {
  detail::require(std::isfinite(s), "s", s, "a finite arc length [m]");
  detail::require(std::isfinite(v * v), "v", v, "a finite speed whose square is finite (|v| below 1e154 m/s)");
  const double mg = limits_.mass * limits_.gravity;
  if (!surface_) return mg;
  const PathPoint p = path_.at(s);
  const auto d = surface_(p.position.x(), p.position.y());
  const double tx = p.tangent.x(), ty = p.tangent.y();
  const double k = d[2] * tx * tx + 2 * d[3] * tx * ty + d[4] * ty * ty;
  const double n = std::sqrt(1 + d[0] * d[0] + d[1] * d[1]);
  return limits_.mass * (limits_.gravity + v * v * k) / n;
}

namespace {

using CapInterval = Trajectory::CapInterval;

// The normal-force cap at s: the highest speed at which F_N stays above normal_force_margin m g
// over the surface's curvature along the path there (inf where the ground curves upwards).
double normal_force_cap(const FilletPath& path, const SurfaceDerivatives& surface, const ProfileLimits& L, double s) {
  const double g = L.gravity, margin = L.normal_force_margin;
  const PathPoint p = path.at(s);
  const auto d = surface(p.position.x(), p.position.y());
  const double tx = p.tangent.x(), ty = p.tangent.y();
  const double k = d[2] * tx * tx + 2 * d[3] * tx * ty + d[4] * ty * ty;  // t'Ht
  const double n = std::sqrt(1 + d[0] * d[0] + d[1] * d[1]);
  const double room = g * (1 - margin * n);  // g + v^2 k >= margin g n  <=>  v^2 (-k) <= room
  if (!std::isfinite(k) || !std::isfinite(n))
    throw Error("the surface has no finite derivatives at s = " + detail::num(s) + " m (x = " +
                detail::num(p.position.x()) + ", y = " + detail::num(p.position.y()) +
                "): is the path outside the surface?");
  if (room <= 0)
    throw Error("the normal force cannot stay above " + detail::num(margin) + " m g at s = " + detail::num(s) +
                " m: the ground is too steep there (|grad z| = " + detail::num(std::sqrt(n * n - 1)) + ")");
  return k >= 0 ? kInf : std::sqrt(room / -k);
}

// The normal-force samples, counted before any is taken (a tiny step on a long path is hours of work).
void check_normal_force_samples(const FilletPath& path, const ProfileLimits& L) {
  double count = 0.0;
  for (const PathPiece& piece : path.pieces()) count += std::max(1.0, std::ceil(piece.length / L.normal_force_step));
  if (!(count <= static_cast<double>(L.max_samples)))
    throw std::invalid_argument("normal_force_step " + detail::num(L.normal_force_step) + " m gives " +
                                detail::num(count) + " normal-force samples along the " + detail::num(path.length()) +
                                " m path, above max_samples " + std::to_string(L.max_samples) +
                                " (Python: offroad.limits.max_samples): give a larger normal_force_step");
}

// Appends an interval to caps, merged into the last one when it has the same cap and source.
void append_cap(std::vector<CapInterval>& caps, const CapInterval& c) {
  if (!caps.empty() && caps.back().cap == c.cap && caps.back().source == c.source)
    caps.back().s1 = c.s1;
  else
    caps.push_back(c);
}

// The cap of a piece: v0, or on an arc the turn's (yaw rate and lateral acceleration) if lower.
void turn_cap(const PathPiece& piece, const ProfileLimits& L, double& cap, SpeedCap& source) {
  cap = L.v0;
  source = SpeedCap::Nominal;
  if (piece.kind == PathPiece::Kind::Arc) {
    const double r = 1.0 / std::fabs(piece.curvature);
    const double turn = std::min(L.psi_dot_max * r, std::sqrt(L.lateral_accel_max * r));
    if (turn < cap) cap = turn, source = SpeedCap::Turn;
  }
}

// Speed caps of the path, constant on intervals: v0, the turn on arcs, and with a surface
// the normal force, sampled every normal_force_step (at both ends and the middle of each step).
std::vector<CapInterval> path_caps(const FilletPath& path, const ProfileLimits& L, const SurfaceDerivatives& surface) {
  std::vector<CapInterval> caps;
  double fn_prev = std::numeric_limits<double>::quiet_NaN();
  for (const PathPiece& piece : path.pieces()) {
    double cap;
    SpeedCap source;
    turn_cap(piece, L, cap, source);
    const long m = surface ? std::max(1L, static_cast<long>(std::ceil(piece.length / L.normal_force_step))) : 1;
    for (long i = 0; i < m; ++i) {
      const double a = piece.s0 + piece.length * static_cast<double>(i) / static_cast<double>(m);
      const double b = piece.s0 + piece.length * static_cast<double>(i + 1) / static_cast<double>(m);
      double c = cap;
      SpeedCap src = source;
      if (surface) {  // the end of one interval is the start of the next (across pieces too): evaluated once
        const double fa = std::isnan(fn_prev) ? normal_force_cap(path, surface, L, a) : fn_prev;
        fn_prev = normal_force_cap(path, surface, L, b);
        const double f = std::min({fa, normal_force_cap(path, surface, L, 0.5 * (a + b)), fn_prev});
        if (f < c) c = f, src = SpeedCap::NormalForce;
      }
      append_cap(caps, {a, b, c, src});
    }
  }
  return caps;
}

// The caller's limits: split the intervals at their ends and take the lower cap.
void apply_speed_limits(std::vector<CapInterval>& caps, const FilletPath& path, const ProfileLimits& L) {
  for (std::size_t k = 0; k < L.speed_limits.size(); ++k) {
    const SpeedLimit& q = L.speed_limits[k];
    const double a = std::max(q.s0, 0.0), b = std::min(q.s1, path.length());
    if (!(b - a > 1e-12 * (1.0 + std::fabs(b)))) continue;  // beyond the path
    if (q.v == 0.0)
      throw std::invalid_argument(
          "speed_limits[" + std::to_string(k) + "] = (" + detail::num(q.s0) + ", " + detail::num(q.s1) +
          ", 0): a limit of 0 m/s is a stop before s0, which a profile cannot drive through; plan to the stop "
          "instead (the path sliced at s0 with v_end = 0: Python Trajectory.retimed(0, s0, v_end=0))");
    std::vector<CapInterval> next;
    for (const CapInterval& c : caps) {
      const double lo = std::max(c.s0, a), hi = std::min(c.s1, b);
      if (!(hi > lo) || !(q.v < c.cap)) {
        next.push_back(c);
        continue;
      }
      if (lo > c.s0) next.push_back({c.s0, lo, c.cap, c.source});
      next.push_back({lo, hi, q.v, SpeedCap::Known});
      if (hi < c.s1) next.push_back({hi, c.s1, c.cap, c.source});
    }
    caps.clear();
    for (const CapInterval& c : next) append_cap(caps, c);  // merge equal neighbours again
  }
}

// Speeds at the interval boundaries; `why` is the cap each boundary brakes for.
struct BoundarySpeeds {
  std::vector<double> w;
  std::vector<SpeedCap> why;
};

// The backward pass: from the end (v_end) back to the first boundary, the lower of the caps
// on either side and the speed from which the car can brake to the boundary after.
BoundarySpeeds backward_pass(const std::vector<CapInterval>& caps, const ProfileLimits& L) {
  const std::size_t m = caps.size();
  std::vector<double> w(m + 1);
  std::vector<SpeedCap> why(m + 1, SpeedCap::Nominal);
  const double v_end_cap = std::isnan(L.v_end) ? kInf : L.v_end;
  w[m] = std::min(caps[m - 1].cap, v_end_cap);
  why[m] = v_end_cap < caps[m - 1].cap ? SpeedCap::End : caps[m - 1].source;
  for (std::size_t j = m - 1; j >= 1; --j) {
    const double here = std::min(caps[j - 1].cap, caps[j].cap);
    const SpeedCap src = caps[j].cap <= caps[j - 1].cap ? caps[j].source : caps[j - 1].source;
    const double reach = std::sqrt(w[j + 1] * w[j + 1] + 2 * L.decel_max * (caps[j].s1 - caps[j].s0));
    if (here <= reach) {
      w[j] = here;
      why[j] = src;
    } else {
      w[j] = reach;
      why[j] = why[j + 1];
    }
  }
  return {std::move(w), std::move(why)};
}

// The start speed: v_start, checked; unset, as fast as allowed, i.e. v0 capped by the first
// limit and by the speed from which the car can still brake to the limits ahead.
double start_speed(const std::vector<CapInterval>& caps, const std::vector<double>& w, const ProfileLimits& L) {
  const double start_room = std::sqrt(w[1] * w[1] + 2 * L.decel_max * (caps[0].s1 - caps[0].s0));
  const double start = std::isnan(L.v_start) ? std::min({L.v0, caps[0].cap, start_room}) : L.v_start;
  if (start > caps[0].cap * (1 + 1e-12) || start > start_room * (1 + 1e-12))
    throw Error("v_start " + detail::num(start) + " m/s is above what the path allows at its start (" +
                detail::num(std::min(caps[0].cap, start_room)) + " m/s with braking at " + detail::num(L.decel_max) +
                " m/s^2)");
  return start;
}

// The forward pass: from the start speed on, each boundary no faster than the car can
// accelerate to from the one before.
void forward_pass(const std::vector<CapInterval>& caps, const ProfileLimits& L, double start, std::vector<double>& w) {
  w[0] = start;
  for (std::size_t j = 1; j <= caps.size(); ++j)
    w[j] = std::min(w[j], std::sqrt(w[j - 1] * w[j - 1] + 2 * L.accel_max * (caps[j - 1].s1 - caps[j - 1].s0)));
}

// Phases in each interval: accelerate to the cap, hold it, brake to the next boundary
// (or, where the two meet below the cap, accelerate then brake).
std::vector<TrajectoryPhase> interval_phases(const std::vector<CapInterval>& caps, const BoundarySpeeds& bs,
                                             const ProfileLimits& L) {
  const std::vector<double>& w = bs.w;
  std::vector<TrajectoryPhase> raw;
  const auto add = [&](double s0, double s1, double v0, double v1, double a, TpsmOutput out, SpeedCap cap) {
    if (s1 - s0 <= 1e-12 * (1.0 + std::fabs(s1))) return;
    TrajectoryPhase p;
    p.s0 = s0, p.s1 = s1, p.v0 = v0, p.v1 = v1, p.accel = a, p.output = out, p.cap = cap;
    raw.push_back(p);
  };
  for (std::size_t j = 0; j < caps.size(); ++j) {
    const double a = caps[j].s0, b = caps[j].s1, c = caps[j].cap;
    const double va = std::min(w[j], c), vb = std::min(w[j + 1], c);
    double acc_end = a + phase_length(va, c, L.accel_max);
    double dec_start = b - phase_length(c, vb, L.decel_max);
    if (acc_end <= dec_start) {
      add(a, acc_end, va, c, L.accel_max, TpsmOutput::ACC, SpeedCap::Nominal);
      if (c <= 0) throw Error("the speed cap is 0 m/s at s = " + detail::num(a) + " m; the path cannot be driven");
      add(acc_end, dec_start, c, c, 0.0, TpsmOutput::CV, caps[j].source);
      add(dec_start, b, c, vb, -L.decel_max, TpsmOutput::DEC, bs.why[j + 1]);
    } else {  // the two meet below the cap
      const double s_star = std::clamp(
          (vb * vb - va * va + 2 * L.decel_max * b + 2 * L.accel_max * a) / (2 * (L.accel_max + L.decel_max)), a, b);
      const double v_star = std::sqrt(std::max(0.0, va * va + 2 * L.accel_max * (s_star - a)));
      add(a, s_star, va, v_star, L.accel_max, TpsmOutput::ACC, SpeedCap::Nominal);
      add(s_star, b, v_star, vb, -L.decel_max, TpsmOutput::DEC, bs.why[j + 1]);
    }
  }
  return raw;
}

// Merges neighbours of the same kind (same acceleration, output and cause).
std::vector<TrajectoryPhase> merged_phases(const std::vector<TrajectoryPhase>& raw) {
  std::vector<TrajectoryPhase> phases;
  for (const TrajectoryPhase& p : raw) {
    if (!phases.empty()) {
      TrajectoryPhase& q = phases.back();
      if (q.output == p.output && q.cap == p.cap && q.accel == p.accel) {
        q.s1 = p.s1;
        q.v1 = p.v1;
        continue;
      }
    }
    phases.push_back(p);
  }
  return phases;
}

// Times, with end speeds recomputed from the kinematics so s(t) is exact; returns the duration.
double time_phases(std::vector<TrajectoryPhase>& phases) {
  double t = 0.0;
  for (TrajectoryPhase& p : phases) {
    p.t0 = t;
    const double len = p.s1 - p.s0;
    if (p.accel == 0.0) {
      p.v1 = p.v0;
      t += len / p.v0;
    } else {
      p.v1 = std::sqrt(std::max(0.0, p.v0 * p.v0 + 2 * p.accel * len));
      t += 2 * len / (p.v0 + p.v1);  // = (v1 - v0) / a, without cancellation
    }
    p.t1 = t;
  }
  for (std::size_t k = 1; k < phases.size(); ++k) phases[k].v0 = phases[k - 1].v1;
  return t;
}

// Limits far from physical ones (a crawl of 1e-300 m/s, accelerations of 1e300 m/s^2) can
// overflow the profile: refuse it rather than hand out NaN or infinite times.
void check_finite_profile(const std::vector<TrajectoryPhase>& phases, const std::vector<CapInterval>& caps,
                          const FilletPath& path, const ProfileLimits& L, double duration) {
  bool finite = !phases.empty();
  for (const TrajectoryPhase& p : phases)
    finite = finite && std::isfinite(p.s0) && std::isfinite(p.s1) && std::isfinite(p.t0) && std::isfinite(p.t1) &&
             std::isfinite(p.v0) && std::isfinite(p.v1) && std::isfinite(p.accel);
  if (finite) return;
  double lowest = kInf;
  for (const CapInterval& c : caps) lowest = std::min(lowest, c.cap);
  throw Error("the speed profile of the " + detail::num(path.length()) + " m path overflows (duration " +
              detail::num(duration) + " s) with v0 = " + detail::num(L.v0) + " m/s, accel_max = " +
              detail::num(L.accel_max) + " m/s^2, decel_max = " + detail::num(L.decel_max) +
              " m/s^2 and a lowest speed cap of " + detail::num(lowest) +
              " m/s: use speeds, accelerations and radii of a real vehicle");
}

// The TPSM's reading of each phase: propositions at its start, table row.
void label_tpsm(std::vector<TrajectoryPhase>& phases, const std::vector<CapInterval>& caps, const FilletPath& path) {
  for (TrajectoryPhase& p : phases) {
    const std::size_t k = path.piece_at(p.s0);
    const bool on_arc = path.pieces()[k].kind == PathPiece::Kind::Arc;
    const auto cap_it = std::upper_bound(caps.begin(), caps.end(), p.s0,
                                         [](double v, const CapInterval& c) { return v < c.s0; });
    const double allowed = (cap_it == caps.begin() ? caps.front() : *(cap_it - 1)).cap;
    const bool dec_fn = p.output == TpsmOutput::DEC && p.cap == SpeedCap::NormalForce;
    const bool dec_turn = p.output == TpsmOutput::DEC && p.cap == SpeedCap::Turn;
    const bool cv_turn = p.output == TpsmOutput::CV && p.cap == SpeedCap::Turn;
    const double eps = 1e-9 * (1.0 + allowed);
    p.p[0] = !dec_fn;                          // F_N stays positive ahead at this speed
    p.p[1] = !on_arc && !dec_turn;             // straight: no turn under way or braked for
    p.p[2] = p.v0 < allowed - eps;             // below the allowed speed
    p.p[3] = std::fabs(p.v0 - allowed) <= eps; // at the allowed speed
    p.p[4] = !dec_turn && !cv_turn;            // every turn in reach is feasible at v0
    p.rule = tpsm_rule(p.output, p.cap);
  }
}

// Breakpoints in time: phase changes and joints between path pieces, sorted, those within
// 1e-9 (1 + t) of the one before dropped.
std::vector<double> breakpoint_times(const Trajectory& tr) {
  std::vector<double> times;
  for (const TrajectoryPhase& p : tr.phases()) times.push_back(p.t1);
  const auto& pieces = tr.path().pieces();
  for (std::size_t k = 0; k + 1 < pieces.size(); ++k) times.push_back(tr.time_at(pieces[k].s0 + pieces[k].length));
  std::sort(times.begin(), times.end());
  std::vector<double> unique;
  for (double b : times)
    if (unique.empty() || b - unique.back() > 1e-9 * (1.0 + b)) unique.push_back(b);
  return unique;
}

}  // namespace

Trajectory::Trajectory(FilletPath path, const ProfileLimits& limits, const SurfaceDerivatives& surface)
    : path_(std::move(path)), limits_(limits), surface_(surface) {
  validate(limits_);
  // 1. Speed caps, constant on intervals: v0, the turn on arcs, the normal force, the caller's limits.
  if (surface_) check_normal_force_samples(path_, limits_);
  caps_ = path_caps(path_, limits_, surface_);
  apply_speed_limits(caps_, path_, limits_);
  // 2. Speeds at the interval boundaries: braking limits backwards, then acceleration limits forwards.
  BoundarySpeeds speeds = backward_pass(caps_, limits_);
  const double start = start_speed(caps_, speeds.w, limits_);
  forward_pass(caps_, limits_, start, speeds.w);
  // 3. Phases in each interval, merged, timed, checked.
  phases_ = merged_phases(interval_phases(caps_, speeds, limits_));
  const double duration = time_phases(phases_);
  check_finite_profile(phases_, caps_, path_, limits_, duration);
  // 4. The TPSM's reading of each phase.
  label_tpsm(phases_, caps_, path_);
  // 5. Breakpoints in time.
  breakpoints_t_ = breakpoint_times(*this);
}

double Trajectory::time_at(double s) const {
  s = std::clamp(s, 0.0, path_.length());
  auto it = std::upper_bound(phases_.begin(), phases_.end(), s, [](double v, const TrajectoryPhase& p) { return v < p.s0; });
  const TrajectoryPhase& p = it == phases_.begin() ? phases_.front() : *(it - 1);
  const double ds = std::clamp(s - p.s0, 0.0, p.s1 - p.s0);
  if (p.accel == 0.0) return p.t0 + ds / p.v0;
  const double v = std::sqrt(std::max(0.0, p.v0 * p.v0 + 2 * p.accel * ds));
  return p.t0 + (v + p.v0 > 0 ? 2 * ds / (p.v0 + v) : 0.0);
}

double Trajectory::max_speed(double t0, double t1) const {
  double best = 0.0;
  for (const TrajectoryPhase& p : phases_) {
    if (p.t1 < t0 || p.t0 > t1) continue;
    const double a = std::max(t0, p.t0) - p.t0, b = std::min(t1, p.t1) - p.t0;
    best = std::max({best, p.v0 + p.accel * a, p.v0 + p.accel * b});
  }
  return best;
}

namespace {

// Time intervals where v(t) < speed: v is linear in t on each phase; neighbours within
// 1e-12 (1 + t) joined.
std::vector<std::pair<double, double>> slow_spans(const std::vector<TrajectoryPhase>& phases, double speed) {
  std::vector<std::pair<double, double>> spans;
  for (const TrajectoryPhase& p : phases) {
    double a = p.t0, b = p.t1;
    if (p.accel == 0.0) {
      if (!(p.v0 < speed)) continue;
    } else if (p.accel < 0.0) {
      if (!(p.v1 < speed)) continue;
      if (p.v0 >= speed) a = p.t0 + (p.v0 - speed) / -p.accel;
    } else {
      if (!(p.v0 < speed)) continue;
      if (p.v1 >= speed) b = p.t0 + (speed - p.v0) / p.accel;
    }
    a = std::clamp(a, p.t0, p.t1), b = std::clamp(b, p.t0, p.t1);
    if (!spans.empty() && a - spans.back().second <= 1e-12 * (1.0 + a))
      spans.back().second = b;
    else
      spans.emplace_back(a, b);
  }
  return spans;
}

// The lowest speed over [a, b] and where: at an end of the span or at a phase boundary inside it.
void find_lowest(const Trajectory& tr, double a, double b, SlowStretch& st) {
  st.lowest = kInf;
  const auto consider = [&](double t) {
    const TrajectorySample q = tr.at(t);
    if (q.speed < st.lowest) st.lowest = q.speed, st.s_lowest = q.s;
  };
  consider(a), consider(b);
  const auto& phases = tr.phases();
  for (auto p = std::upper_bound(phases.begin(), phases.end(), a,
                                 [](double v, const TrajectoryPhase& q) { return v < q.t0; });
       p != phases.end() && p->t0 < b; ++p)
    consider(p->t0);
}

// The cap the profile touches at s (the lower one at a boundary between intervals, the
// first of equal ones); null if none. The intervals tile [0, length] in order: those
// starting by s + tol, back to the last ending at s - tol or later.
const CapInterval* touched_cap(const std::vector<CapInterval>& caps, double s, double tol) {
  const CapInterval* cause = nullptr;
  for (auto c = std::upper_bound(caps.begin(), caps.end(), s + tol,
                                 [](double v, const CapInterval& q) { return v < q.s0; });
       c != caps.begin() && (c - 1)->s1 >= s - tol; --c)
    if (!cause || (c - 1)->cap <= cause->cap) cause = &*(c - 1);
  return cause;
}

// A turn's cap in words: the arc's waypoint and radius, the limit that binds, what to raise.
void explain_turn(SlowStretch& st, const CapInterval& cause, double tol, const FilletPath& path,
                  const ProfileLimits& L) {
  using detail::num;
  const PathPiece& piece = path.pieces()[path.piece_at(0.5 * (std::max(cause.s0, st.s_lowest - tol) +
                                                              std::min(cause.s1, st.s_lowest + tol)))];
  st.corner = piece.corner;
  st.radius = piece.curvature != 0.0 ? 1.0 / std::fabs(piece.curvature) : 0.0;
  const double yaw = L.psi_dot_max * st.radius, lat = std::sqrt(L.lateral_accel_max * st.radius);
  st.cause = "the turn at waypoint " + std::to_string(st.corner) + " (fillet radius " + num(st.radius) +
             " m, rho " + num(path.nominal_radius()) + " m): " +
             (yaw <= lat ? "psi_dot_max " + num(L.psi_dot_max) + " rad/s x radius = " + num(yaw) + " m/s"
                         : "sqrt(lateral_accel_max " + num(L.lateral_accel_max) + " m/s^2 x radius) = " + num(lat) +
                               " m/s") +
             "; raise rho (or space the waypoints so the fillet is not shrunk) or " +
             (yaw <= lat ? "psi_dot_max" : "lateral_accel_max");
}

// The stretch's source, cap and cause in words: the cap touched at its lowest speed, else the
// planned stop at the end (v_end), else the start speed.
void explain_stretch(SlowStretch& st, const CapInterval* cause, double tol, const FilletPath& path,
                     const ProfileLimits& L, double v_start) {
  using detail::num;
  const double eps = 1e-9 * (1.0 + st.lowest);
  if (cause && cause->cap <= st.lowest + eps) {
    st.source = cause->source, st.cap = cause->cap;
    if (cause->source == SpeedCap::Turn) {
      explain_turn(st, *cause, tol, path, L);
    } else if (cause->source == SpeedCap::Known) {
      st.cause = "a known speed limit of " + num(cause->cap) + " m/s from s = " + num(cause->s0) + " to " +
                 num(cause->s1) + " m (ProfileLimits.speed_limits, Python speed_limits=)";
    } else if (cause->source == SpeedCap::NormalForce) {
      st.cause = "the normal-force cap at s = " + num(st.s_lowest) + " m (F_N >= normal_force_margin " +
                 num(L.normal_force_margin) + " x m g over the surface's curvature there): " + num(cause->cap) +
                 " m/s; lower normal_force_margin or plan around the crest";
    } else {
      st.cause = "v0 = " + num(L.v0) + " m/s; raise v0";
    }
  } else if (st.at_end && !std::isnan(L.v_end)) {
    st.source = SpeedCap::End, st.cap = L.v_end;
    st.cause = "v_end = " + num(L.v_end) + " m/s: the planned stop at the end of the path";
  } else {
    st.source = SpeedCap::Nominal, st.cap = st.lowest;
    st.cause = "the start speed v_start = " + num(v_start) + " m/s; start faster";
  }
}

}  // namespace

std::vector<SlowStretch> Trajectory::slow_stretches(double speed) const {
  if (!(speed > 0 && std::isfinite(speed)))
    throw std::invalid_argument("slow_stretches: speed must be a finite speed > 0 m/s, got " + detail::num(speed));
  std::vector<SlowStretch> out;
  const double T = duration();
  for (const auto& [a, b] : slow_spans(phases_, speed)) {
    SlowStretch st;
    st.t0 = a, st.t1 = b;
    st.s0 = at(a).s, st.s1 = at(b).s;
    st.at_start = a <= 1e-12 * (1.0 + T);
    st.at_end = b >= T - 1e-12 * (1.0 + T);
    find_lowest(*this, a, b, st);
    const double tol = 1e-9 * (1.0 + path_.length());
    explain_stretch(st, touched_cap(caps_, st.s_lowest, tol), tol, path_, limits_, phases_.front().v0);
    out.push_back(st);
  }
  return out;
}

TrajectorySample Trajectory::at(double t) const {
  t = std::clamp(t, 0.0, duration());
  auto it = std::upper_bound(phases_.begin(), phases_.end(), t, [](double v, const TrajectoryPhase& p) { return v < p.t0; });
  const TrajectoryPhase& p = it == phases_.begin() ? phases_.front() : *(it - 1);
  const double tau = std::clamp(t - p.t0, 0.0, p.t1 - p.t0);
  TrajectorySample out;
  out.s = std::min(p.s0 + p.v0 * tau + 0.5 * p.accel * tau * tau, p.s1);
  out.speed = std::max(0.0, p.v0 + p.accel * tau);
  out.accel = p.accel;
  const PathPoint q = path_.at(out.s);
  const Vec2 normal(-q.tangent.y(), q.tangent.x());
  out.position = q.position;
  out.velocity = out.speed * q.tangent;
  out.acceleration = out.accel * q.tangent + out.speed * out.speed * q.curvature * normal;
  return out;
}

}  // namespace offroad
