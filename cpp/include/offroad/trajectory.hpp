#pragma once
/// \file trajectory.hpp
/// The trajectory planning state machine (TPSM, docs/tpsm.md#tpsm-table) and the
/// time-parameterised trajectory along a fillet path.
///
/// Speeds are horizontal: s is the arc length of the path in the (x, y) plane
/// and v = ds/dt. The speed limits along s are v0, the yaw rate on arcs
/// (v / radius <= psi_dot_max), an optional lateral acceleration
/// (v^2 / radius <= a_lat_max) and, on a surface z = f(x, y), the normal force:
/// F_N = m (g + v^2 t'Ht) / sqrt(1 + |grad f|^2) >= margin * m g, with t the
/// unit tangent and H the Hessian of f (exact for a point mass on the surface,
/// see docs/tpsm.md#speed-caps). The profile is the fastest one under these caps and the
/// acceleration and braking limits; every phase has constant acceleration
/// (ACC +a_max, CV 0, DEC -b_max), so s(t) is piecewise quadratic.

#include "offroad/local_path.hpp"

#include <array>
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace offroad {

/// The TPSM's outputs.
enum class TpsmOutput { ACC, DEC, CV };
const char* to_string(TpsmOutput output);

/// What a phase is governed by (which limit the TPSM answers to).
/// Known: a speed limit given by the caller (ProfileLimits::speed_limits), to_string "known space".
enum class SpeedCap { Nominal, Turn, NormalForce, End, Known };
const char* to_string(SpeedCap cap);

/// A speed limit the caller knows of on the arc-length interval [s0, s1] (e.g.
/// from what the sensors have seen): v in m/s, finite and > 0.
struct SpeedLimit {
  double s0{0}, s1{0}, v{0};
};

/// Limits and vehicle data of the speed profile (Python: offroad.TPSMConfig).
struct ProfileLimits {
  double v0{2.0};            ///< nominal speed [m/s]
  double psi_dot_max{1.0};   ///< yaw-rate limit [rad/s]
  double accel_max{1.0};     ///< acceleration limit [m/s^2]
  double decel_max{2.0};     ///< braking limit [m/s^2]
  double lateral_accel_max{std::numeric_limits<double>::infinity()};  ///< optional [m/s^2]
  /// NaN: start as fast as allowed: min(v0, the first cap, the speed from which
  /// the car can still brake to the limits ahead). A given v_start above what
  /// the path allows is refused.
  double v_start{std::numeric_limits<double>::quiet_NaN()};
  double v_end{std::numeric_limits<double>::quiet_NaN()};    ///< NaN: no end condition; else at most this at the end
  double mass{1500.0};       ///< [kg], for the normal force
  double gravity{9.80665};   ///< [m/s^2]
  double normal_force_margin{0.1};  ///< F_N must stay >= margin * m g (0 gives the paper's F_N > 0)
  double normal_force_step{0.25};   ///< [m] spacing of the normal-force samples along s
  /// Most normal-force samples along the path (length / normal_force_step);
  /// more is refused before any is taken (Python: offroad.limits.max_samples).
  long max_samples{10'000'000};
  /// Caller's speed limits, merged into the caps (the lowest one holds where
  /// they overlap, source SpeedCap::Known): the profile brakes to them like to
  /// any other cap. In any order; each with finite s0 < s1 and a finite v > 0
  /// (intervals beyond the path are ignored, parts beyond it cut off). v = 0 (a
  /// stop before s0) is refused where it overlaps the path: the profile cannot
  /// drive through a stop; plan to it instead, Trajectory(path.slice(0, s0),
  /// limits with v_end = 0).
  std::vector<SpeedLimit> speed_limits;
};
/// The one check of ProfileLimits (the Trajectory constructor calls it; so do Python's
/// offroad.TPSMConfig and _core.ProfileLimits.validate): v0, accel_max, decel_max, mass, gravity and
/// normal_force_step finite and > 0 (v0 with a finite square), psi_dot_max and lateral_accel_max > 0
/// (inf: no limit), v_start and v_end NaN or >= 0 with finite squares, the weight finite,
/// normal_force_margin in [0, 1), max_samples > 0, each speed limit finite with s0 < s1 and v >= 0.
/// Throws std::invalid_argument "ProfileLimits.<field> = <value>: expected <rule>". A limit of
/// 0 m/s that overlaps the path is the constructor's to refuse (it depends on the path).
void validate(const ProfileLimits& limits);

/// Gradient and Hessian of z = f(x, y) at a point: fx, fy, fxx, fxy, fyy.
using SurfaceDerivatives = std::function<std::array<double, 5>(double x, double y)>;

/// One phase of constant acceleration, with the TPSM's reading of it.
struct TrajectoryPhase {
  double s0{0}, s1{0};   ///< arc length [m]
  double t0{0}, t1{0};   ///< time [s]
  double v0{0}, v1{0};   ///< speed at the ends [m/s]
  double accel{0};       ///< ds^2/dt^2 [m/s^2]
  TpsmOutput output{TpsmOutput::CV};
  SpeedCap cap{SpeedCap::Nominal};  ///< the limit the phase brakes for (DEC) or holds (CV)
  int rule{0};                      ///< row of the TPSM table that gives `output`
  std::array<bool, 5> p{};          ///< propositions p0..p4 at the start of the phase
};

/// A stretch where the profile's speed is below a threshold (see
/// Trajectory::slow_stretches), with the speed cap that causes it.
struct SlowStretch {
  double t0{0}, t1{0};      ///< time range [s]
  double s0{0}, s1{0};      ///< arc length range [m]
  double lowest{0};         ///< lowest speed in it [m/s]
  double s_lowest{0};       ///< where [m]
  bool at_end{false};       ///< it runs to the trajectory's end (the planned stop, v_end)
  bool at_start{false};     ///< it starts at the trajectory's start (v_start)
  SpeedCap source{SpeedCap::Nominal};  ///< the cap the profile touches at its lowest
  double cap{0};            ///< that cap [m/s]
  int corner{-1};           ///< for a turn: the waypoint the arc rounds
  double radius{0};         ///< for a turn: the arc's radius [m]
  std::string cause;        ///< the cause and what to change, in words
};

/// A sample of the trajectory: r_d, its first and second time derivatives, s, v, a.
struct TrajectorySample {
  Vec2 position{0, 0}, velocity{0, 0}, acceleration{0, 0};
  double s{0}, speed{0}, accel{0};
};

class Trajectory {
 public:
  /// The profile of `path` under `limits`; `surface` (optional) adds the
  /// normal-force cap. Throws std::invalid_argument for bad limits (also
  /// limits whose squares overflow, and more than limits.max_samples
  /// normal-force samples) and offroad::Error when no admissible profile
  /// exists (a given v_start above what can be braked to the first limit, a
  /// stretch where the normal force fails at any speed, a profile so slow
  /// that its duration overflows).
  Trajectory(FilletPath path, const ProfileLimits& limits, const SurfaceDerivatives& surface = {});

  const FilletPath& path() const { return path_; }
  const ProfileLimits& limits() const { return limits_; }
  double duration() const { return phases_.empty() ? 0.0 : phases_.back().t1; }
  double length() const { return path_.length(); }
  const std::vector<TrajectoryPhase>& phases() const { return phases_; }
  /// Times at which the acceleration of r_d jumps: phase changes and joints between path pieces.
  const std::vector<double>& breakpoints_t() const { return breakpoints_t_; }
  /// Speed cap along s used by the profile, as (s0, s1, cap) intervals.
  struct CapInterval { double s0, s1, cap; SpeedCap source; };
  const std::vector<CapInterval>& caps() const { return caps_; }
  /// Normal force [N] at arc length s and speed v (mass * g on flat ground
  /// without a surface). Throws std::invalid_argument for a non-finite s or a
  /// v whose square is not finite.
  double normal_force(double s, double v) const;
  /// The trajectory at time t (clamped to [0, duration]).
  TrajectorySample at(double t) const;
  /// Time at which arc length s is reached.
  double time_at(double s) const;
  /// The stretches where the planned speed falls below `speed` (> 0), in time
  /// order, each with the cap that causes it: a tracking controller that is
  /// singular at rest cannot drive them (the one at the end is the planned
  /// stop when v_end < speed; the one at the start, v_start < speed).
  std::vector<SlowStretch> slow_stretches(double speed) const;
  /// The highest planned speed over [t0, t1] [m/s].
  double max_speed(double t0, double t1) const;

 private:
  FilletPath path_;
  ProfileLimits limits_;
  SurfaceDerivatives surface_;
  std::vector<CapInterval> caps_;
  std::vector<TrajectoryPhase> phases_;
  std::vector<double> breakpoints_t_;
};

/// The TPSM transition table as implemented (docs/tpsm.md#tpsm-table):
/// rule 1: not p0 (the normal force would fail ahead at this speed) -> DEC;
/// rule 2: p0, a turn ahead or under way that is not feasible at this speed (not p4) -> DEC;
/// rule 3: p0, the end of the path ahead with a lower end speed, or a known
///         speed limit (ProfileLimits::speed_limits) ahead below this speed -> DEC;
/// rule 4: p0, p2 (below the allowed speed), nothing ahead to brake for -> ACC;
/// rule 5: p0, p3 (at the allowed speed: v0, a turn's, the normal force's or a known limit) -> CV.
int tpsm_rule(TpsmOutput output, SpeedCap cap);

}  // namespace offroad
