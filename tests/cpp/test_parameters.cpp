// The one check of each parameter struct, validate(): every field at the boundary values 0, inf,
// -inf and NaN (integers at the ends of their ranges), accepted or refused as documented, a refusal
// with the message "Struct.field = value: expected rule". tests/python/test_parameters.py holds
// the same cases for the bound structs and the Python dataclasses.

#include "test_helpers.hpp"
#include "offroad/offroad.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

using namespace offroad;
using offroad::testing::message_of;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
const double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Case {
  std::string field;              // "Struct.field"
  std::string value;              // as the message shows it
  bool accepted;
  std::function<void()> validate; // validate() of a default struct with the field set to the value
};

// A value as the messages show it: 10 significant digits, inf, -inf, nan.
template <class V>
std::string text(V v) {
  if constexpr (std::is_integral_v<V>) {
    return std::to_string(v);
  } else {
    std::ostringstream os;
    os.precision(10);
    os << v;
    return os.str();
  }
}

// A default T (or `base`) with one field set to v.
template <class T, class V>
Case field_case(const char* owner, const char* name, V T::*member, V v, bool accepted, T base = T{}) {
  base.*member = v;
  return {std::string(owner) + "." + name, text(v), accepted, [base] { validate(base); }};
}

// The four boundary values of a double field: accepted or not, in the order 0, inf, -inf, NaN.
template <class T>
void boundaries(std::vector<Case>& out, const char* owner, const char* name, double T::*member, bool zero, bool inf,
                bool minus_inf, bool nan, T base = T{}) {
  out.push_back(field_case(owner, name, member, 0.0, zero, base));
  out.push_back(field_case(owner, name, member, kInf, inf, base));
  out.push_back(field_case(owner, name, member, -kInf, minus_inf, base));
  out.push_back(field_case(owner, name, member, kNaN, nan, base));
}

std::vector<Case> cases() {
  std::vector<Case> c;
  const bool A = true, R = false;  // accepted, refused

  boundaries(c, "VehicleParams", "wheelbase", &VehicleParams::wheelbase, R, R, R, R);
  boundaries(c, "VehicleParams", "mass", &VehicleParams::mass, R, R, R, R);
  boundaries(c, "VehicleParams", "gravity", &VehicleParams::gravity, R, R, R, R);

  boundaries(c, "ControlGains", "k1", &ControlGains::k1, R, R, R, R);
  boundaries(c, "ControlGains", "k2", &ControlGains::k2, R, R, R, R);

  // inf (-inf for accel_min): no limit
  boundaries(c, "ActuatorLimits", "delta_max", &ActuatorLimits::delta_max, R, A, R, R);
  boundaries(c, "ActuatorLimits", "gamma_max", &ActuatorLimits::gamma_max, R, A, R, R);
  boundaries(c, "ActuatorLimits", "accel_min", &ActuatorLimits::accel_min, R, R, A, R);
  boundaries(c, "ActuatorLimits", "accel_max", &ActuatorLimits::accel_max, R, A, R, R);

  using S = SimulationOptions;
  boundaries(c, "SimulationOptions", "rtol", &S::rtol, R, R, R, R);
  boundaries(c, "SimulationOptions", "atol", &S::atol, R, R, R, R);
  boundaries(c, "SimulationOptions", "output_dt", &S::output_dt, R, R, R, R);
  boundaries(c, "SimulationOptions", "control_rate", &S::control_rate, A, R, R, R);  // 0: continuous
  boundaries(c, "SimulationOptions", "t_start", &S::t_start, A, R, R, R);
  boundaries(c, "SimulationOptions", "t_end", &S::t_end, R, A, A, R);  // 0 is not after t_start 0; < 0: the duration
  boundaries(c, "SimulationOptions", "min_speed", &S::min_speed, R, R, R, R);
  c.push_back(field_case("SimulationOptions", "max_samples", &S::max_samples, 0L, R));
  c.push_back(field_case("SimulationOptions", "max_steps", &S::max_steps, 0L, R));
  c.push_back(field_case("SimulationOptions", "max_steps", &S::max_steps, 2147483647L, A));
  c.push_back(field_case("SimulationOptions", "max_steps", &S::max_steps, 2147483648L, R));

  using L = ProfileLimits;
  boundaries(c, "ProfileLimits", "v0", &L::v0, R, R, R, R);
  boundaries(c, "ProfileLimits", "psi_dot_max", &L::psi_dot_max, R, A, R, R);  // inf: no limit
  boundaries(c, "ProfileLimits", "accel_max", &L::accel_max, R, R, R, R);
  boundaries(c, "ProfileLimits", "decel_max", &L::decel_max, R, R, R, R);
  boundaries(c, "ProfileLimits", "lateral_accel_max", &L::lateral_accel_max, R, A, R, R);  // inf: no limit
  boundaries(c, "ProfileLimits", "v_start", &L::v_start, A, R, R, A);  // NaN: as fast as the path allows
  boundaries(c, "ProfileLimits", "v_end", &L::v_end, A, R, R, A);      // NaN: free
  boundaries(c, "ProfileLimits", "mass", &L::mass, R, R, R, R);
  boundaries(c, "ProfileLimits", "gravity", &L::gravity, R, R, R, R);
  boundaries(c, "ProfileLimits", "normal_force_margin", &L::normal_force_margin, A, R, R, R);
  boundaries(c, "ProfileLimits", "normal_force_step", &L::normal_force_step, R, R, R, R);
  c.push_back(field_case("ProfileLimits", "max_samples", &L::max_samples, 0L, R));

  using J = JoinOptions;
  J join;
  join.turning_radius = 2.0;  // the one field without a valid default
  boundaries(c, "JoinOptions", "turning_radius", &J::turning_radius, R, R, R, R, join);
  boundaries(c, "JoinOptions", "first_cusp_min", &J::first_cusp_min, A, R, R, R, join);
  boundaries(c, "JoinOptions", "step", &J::step, A, R, R, R, join);  // <= 0: the default
  boundaries(c, "JoinOptions", "reverse_factor", &J::reverse_factor, R, R, R, R, join);
  boundaries(c, "JoinOptions", "cusp_penalty_m", &J::cusp_penalty_m, A, R, R, R, join);
  boundaries(c, "JoinOptions", "margin", &J::margin, A, R, R, R, join);
  boundaries(c, "JoinOptions", "analytic_reach", &J::analytic_reach, A, R, R, R, join);
  boundaries(c, "JoinOptions", "max_seconds", &J::max_seconds, A, R, A, R, join);  // <= 0: no budget
  c.push_back(field_case("JoinOptions", "start_direction", &J::start_direction, 0, A, join));
  c.push_back(field_case("JoinOptions", "start_direction", &J::start_direction, 2, R, join));
  c.push_back(field_case("JoinOptions", "start_direction", &J::start_direction, -2, R, join));
  c.push_back(field_case("JoinOptions", "heading_bins", &J::heading_bins, 3, R, join));
  c.push_back(field_case("JoinOptions", "heading_bins", &J::heading_bins, 7200, A, join));
  c.push_back(field_case("JoinOptions", "heading_bins", &J::heading_bins, 7201, R, join));
  c.push_back(field_case("JoinOptions", "max_expansions", &J::max_expansions, 0L, R, join));
  c.push_back(field_case("JoinOptions", "analytic_targets", &J::analytic_targets, 0, R, join));
  c.push_back(field_case("JoinOptions", "analytic_every", &J::analytic_every, 0, R, join));
  c.push_back(field_case("JoinOptions", "analytic_candidates", &J::analytic_candidates, 0, R, join));
  c.push_back(field_case("JoinOptions", "improve_expansions", &J::improve_expansions, 0L, A, join));
  c.push_back(field_case("JoinOptions", "improve_expansions", &J::improve_expansions, -1L, R, join));

  boundaries(c, "RepairOptions", "max_fraction", &RepairOptions::max_fraction, A, R, R, R);
  c.push_back(field_case("RepairOptions", "max_fraction", &RepairOptions::max_fraction, 1.0, A));
  return c;
}

}  // namespace

TEST_CASE("the defaults pass validate() (JoinOptions with its turning radius)") {
  CHECK_NOTHROW(validate(VehicleParams{}));
  CHECK_NOTHROW(validate(ControlGains{}));
  CHECK_NOTHROW(validate(ActuatorLimits{}));
  CHECK_NOTHROW(validate(SimulationOptions{}));
  CHECK_NOTHROW(validate(ProfileLimits{}));
  CHECK_NOTHROW(validate(RepairOptions{}));
  JoinOptions j;
  CHECK(message_of([&] { validate(j); }) == "JoinOptions.turning_radius = 0: expected a finite radius > 0 m");
  j.turning_radius = 2.0;
  CHECK_NOTHROW(validate(j));
}

TEST_CASE("every field at its boundary values: accepted or refused with Struct.field = value: expected rule") {
  for (const Case& c : cases()) {
    CAPTURE(c.field);
    CAPTURE(c.value);
    const std::string m = message_of(c.validate);
    if (c.accepted) {
      CHECK(m.empty());
    } else {
      CHECK(m.find(c.field + " = " + c.value + ": expected ") == 0);
      CHECK(m.size() > (c.field + " = " + c.value + ": expected ").size());  // a rule follows
    }
  }
}

TEST_CASE("the rules that combine fields name the combination and its value") {
  VehicleParams p;
  p.mass = 1e300;
  p.gravity = 1e10;
  CHECK(message_of([&] { validate(p); }) == "VehicleParams.mass * gravity = inf: expected finite (the weight m g [N])");
  ProfileLimits l;
  l.mass = 1e300;
  l.gravity = 1e10;
  CHECK(message_of([&] { validate(l); }).find("ProfileLimits.mass * gravity = inf: expected finite") == 0);
  l = ProfileLimits{};
  l.v0 = 1e200;  // finite, but its square is not
  CHECK(message_of([&] { validate(l); }).find("ProfileLimits.v0 = 1e+200: expected") == 0);

  SimulationOptions o;
  o.t_start = 2.0;
  o.t_end = 1.0;
  CHECK(message_of([&] { validate(o); }).find("SimulationOptions.t_end = 1: expected a time > t_start") == 0);
  o = SimulationOptions{};
  o.initial_offset = Eigen::Vector2d(kNaN, 0.0);
  CHECK(message_of([&] { validate(o); }).find("SimulationOptions.initial_offset = (nan, 0): expected finite") == 0);
  o.initial_offset = Eigen::Vector2d(0.1, 0.0);
  o.initial_state = VehicleState{0, 0, 0, 1.0, 0};
  CHECK(message_of([&] { validate(o); }).find("SimulationOptions.initial_offset = (0.1, 0): expected (0, 0) when "
                                              "initial_state is given") == 0);
  o.initial_offset = Eigen::Vector2d(0.0, 0.0);
  CHECK_NOTHROW(validate(o));
  o.initial_state->psi = kInf;
  CHECK(message_of([&] { validate(o); }).find("SimulationOptions.initial_state = (0, 0, inf, 1, 0): expected finite") == 0);
  o.initial_state->psi = 0.0;
  o.initial_state->v = o.min_speed;  // the run ends at min_speed: a start there is refused
  CHECK(message_of([&] { validate(o); }).find("SimulationOptions.initial_state.v = 0.05: expected > min_speed") == 0);
  o.reverse = true;
  o.initial_state->v = -o.min_speed;
  CHECK(message_of([&] { validate(o); }).find("SimulationOptions.initial_state.v = -0.05: expected < -min_speed") == 0);
  o.initial_state->v = -0.06;
  CHECK_NOTHROW(validate(o));
  o = SimulationOptions{};
  o.output_times = {0.0, kNaN};
  CHECK(message_of([&] { validate(o); }) == "SimulationOptions.output_times[1] = nan: expected a finite time [s]");
}

TEST_CASE("speed limits: finite s0 < s1 and a finite v >= 0, named by their index") {
  const auto message = [](SpeedLimit q) {
    ProfileLimits l;
    l.speed_limits = {{0.0, 1.0, 1.0}, q};
    return message_of([&] { validate(l); });
  };
  CHECK(message({1.0, 1.0, 1.0}) == "ProfileLimits.speed_limits[1] = (1, 1, 1): expected (s0, s1, v) with finite arc "
                                    "lengths s0 < s1 [m]");
  CHECK(message({0.0, kInf, 1.0}).find("ProfileLimits.speed_limits[1] = (0, inf, 1): expected") == 0);
  CHECK(message({kNaN, 1.0, 1.0}).find("ProfileLimits.speed_limits[1] = (nan, 1, 1): expected") == 0);
  CHECK(message({0.0, 1.0, kNaN}).find("ProfileLimits.speed_limits[1] = (0, 1, nan): expected (s0, s1, v) with a "
                                       "speed v >= 0 m/s") == 0);
  CHECK(message({0.0, 1.0, -kInf}).find("ProfileLimits.speed_limits[1] = (0, 1, -inf): expected") == 0);
  CHECK(message({0.0, 1.0, 0.0}).empty());  // a stop: refused by the Trajectory where it overlaps the path
}

TEST_CASE("the users of the structs call validate(): the same message") {
  ProfileLimits l;
  l.decel_max = 0.0;
  CHECK(message_of([&] { Trajectory(FilletPath({Vec2(0, 0), Vec2(10, 0)}, 1.0), l); }) ==
        message_of([&] { validate(l); }));
  const Trajectory line(FilletPath({Vec2(0, 0), Vec2(10, 0)}, 1.0), ProfileLimits{});
  const Surface flat = Surface::plane(0.0, 0.0, 0.0);
  VehicleParams p;
  p.wheelbase = kNaN;
  CHECK(message_of([&] { simulate(line, flat, p, {}, {}, {}); }) == "VehicleParams.wheelbase = nan: expected a finite "
                                                                    "length > 0 m");
  ActuatorLimits a;
  a.accel_min = 0.0;
  CHECK(message_of([&] { simulate(line, flat, {}, {}, a, {}); }).find("ActuatorLimits.accel_min = 0: expected") == 0);
  SimulationOptions o;
  o.min_speed = -kInf;
  CHECK(message_of([&] { simulate(line, flat, {}, {}, {}, o); }).find("SimulationOptions.min_speed = -inf: expected") == 0);
  RepairOptions r;
  r.max_fraction = 2.0;
  CHECK(message_of([&] { Replanner(RowMatrixXd::Zero(3, 3), 1.0, 1.0, RowMatrixXu8(), kInf, {0, 0}, {}, Method::Dijkstra, r); })
            .find("RepairOptions.max_fraction = 2: expected in [0, 1]") == 0);
}
