// Path slices and the caller's speed limits in the profile.

#include "test_helpers.hpp"
#include "offroad/offroad.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <string>

using namespace offroad;
using offroad::testing::message_of;

namespace {
// Lines and arcs of both signs, two arcs meeting without a line between them (a leg too short for rho).
FilletPath mixed_path() {
  return FilletPath({Vec2(0, 0), Vec2(20, 0), Vec2(30, 12), Vec2(34, 4), Vec2(50, 10)}, 6.0);
}

void check_same_geometry(const FilletPath& full, const FilletPath& cut, double s0, double s1) {
  CHECK(cut.length() == doctest::Approx(s1 - s0).epsilon(1e-14));
  for (int i = 0; i <= 2000; ++i) {
    const double s = s0 + (s1 - s0) * i / 2000.0;
    const PathPoint a = full.at(s), b = cut.at(s - s0);
    CHECK((a.position - b.position).norm() < 1e-12);
    CHECK(std::fabs(std::remainder(a.heading - b.heading, 2 * 3.14159265358979323846)) < 1e-12);
    // at a joint the path gives the later piece's curvature: at the slice's end there is none
    if (i < 2000) CHECK(std::fabs(a.curvature - b.curvature) < 1e-12);
  }
  // waypoints and radii consistent: the ends, one corner per arc with its radius
  CHECK((cut.waypoints().front() - full.at(s0).position).norm() < 1e-12);
  CHECK((cut.waypoints().back() - full.at(s1).position).norm() < 1e-12);
  std::size_t arcs = 0;
  for (const PathPiece& p : cut.pieces())
    if (p.kind == PathPiece::Kind::Arc) {
      ++arcs;
      REQUIRE(p.corner >= 1);
      CHECK(cut.corner_radii()[static_cast<std::size_t>(p.corner - 1)] == doctest::Approx(1 / std::fabs(p.curvature)));
      // the corner is on the tangents at both ends of the arc
      const PathPoint st = cut.at(p.s0), en = cut.at(p.s0 + p.length);
      const Vec2 w = cut.waypoints()[static_cast<std::size_t>(p.corner)];
      const auto cross = [](const Vec2& u, const Vec2& v) { return u.x() * v.y() - u.y() * v.x(); };
      CHECK(std::fabs(cross(st.tangent, w - st.position)) < 1e-9);
      CHECK(std::fabs(cross(en.tangent, w - en.position)) < 1e-9);
    }
  CHECK(cut.waypoints().size() == arcs + 2);
  CHECK(cut.corner_radii().size() == arcs);
  CHECK(cut.nominal_radius() == full.nominal_radius());
  CHECK(cut.pieces().front().s0 == 0.0);
}
}  // namespace

TEST_CASE("a slice has the same geometry: cuts on lines, mid-arc and at joints") {
  const FilletPath full = mixed_path();
  const std::vector<double> bp = full.breakpoints();
  REQUIRE(bp.size() >= 5);
  const PathPiece& arc = full.pieces()[1];
  REQUIRE(arc.kind == PathPiece::Kind::Arc);
  const double mid_arc = arc.s0 + 0.37 * arc.length;
  const double cuts[][2] = {{0.0, full.length()},  // the whole path
                            {3.0, 11.0},           // inside a line
                            {5.0, mid_arc},        // a line into mid-arc
                            {mid_arc, bp[3] + 1.0},// mid-arc on
                            {bp[0], bp[2]},        // joint to joint
                            {bp[1], full.length()},
                            {arc.s0 + 0.1 * arc.length, arc.s0 + 0.2 * arc.length}};  // within one arc
  for (const auto& c : cuts) {
    INFO("slice " << c[0] << " .. " << c[1]);
    check_same_geometry(full, full.slice(c[0], c[1]), c[0], c[1]);
  }
  // a slice of a slice
  const FilletPath a = full.slice(2.0, full.length() - 1.0);
  check_same_geometry(full, a.slice(10.0, 30.0), 12.0, 32.0);
}

TEST_CASE("slice refuses bad bounds") {
  const FilletPath full = mixed_path();
  for (const auto& c : {std::pair{-1.0, 5.0}, std::pair{5.0, 5.0}, std::pair{6.0, 5.0}, std::pair{0.0, full.length() + 1},
                        std::pair{std::nan(""), 5.0}})
    CHECK(message_of([&] { full.slice(c.first, c.second); }).find("slice(s0, s1) needs 0 <= s0 < s1") !=
          std::string::npos);
  CHECK(full.slice(1.0, full.length() * (1 + 1e-15)).length() == doctest::Approx(full.length() - 1.0));
}

TEST_CASE("a known speed limit: the profile stays under it and brakes to it at decel_max") {
  ProfileLimits l;
  l.v0 = 2.0;
  l.decel_max = 2.0;
  l.speed_limits = {{20.0, 25.0, 0.5}};
  const Trajectory tr(FilletPath({Vec2(0, 0), Vec2(60, 0)}, 6.0), l);
  bool found = false;
  for (const auto& c : tr.caps())
    if (c.source == SpeedCap::Known) {
      found = true;
      CHECK(c.s0 == 20.0);
      CHECK(c.s1 == 25.0);
      CHECK(c.cap == 0.5);
    }
  CHECK(found);
  CHECK(std::string(to_string(SpeedCap::Known)) == "known space");
  const double s_brake = 20.0 - (2.0 * 2.0 - 0.5 * 0.5) / (2 * l.decel_max);
  int in_limit = 0, braking = 0, cruising = 0;  // samples checked in each stretch
  for (int i = 0; i <= 6000; ++i) {
    const double t = tr.duration() * i / 6000.0;
    const TrajectorySample q = tr.at(t);
    if (q.s >= 20.0 && q.s <= 25.0) {
      ++in_limit;
      CHECK(q.speed <= 0.5 + 1e-12);
    }
    if (q.s >= s_brake && q.s <= 20.0) {
      ++braking;
      CHECK(q.speed == doctest::Approx(std::sqrt(0.25 + 2 * l.decel_max * (20.0 - q.s))).epsilon(1e-9));
    }
    if (q.s < s_brake - 1e-9 && q.s > 2.0) {
      ++cruising;
      CHECK(q.speed == doctest::Approx(2.0));
    }
  }
  CHECK(in_limit > 100);
  CHECK(braking > 100);
  CHECK(cruising > 100);
  bool dec = false;
  for (const TrajectoryPhase& p : tr.phases())
    if (p.output == TpsmOutput::DEC && p.cap == SpeedCap::Known) {
      dec = true;
      CHECK(p.s0 == doctest::Approx(s_brake));
      CHECK(p.s1 == doctest::Approx(20.0));
      CHECK(p.rule == 3);
    }
  CHECK(dec);
  // the car drives it (0.5 m/s is above min_speed)
  const SimulationResult r = simulate(tr, Surface::plane(0, 0, 0), VehicleParams{}, ControlGains{}, ActuatorLimits{},
                                      SimulationOptions{});
  INFO(r.message);
  CHECK(r.ok);
  CHECK(r.max_error < 1e-8);
}

TEST_CASE("known speed limits: overlaps take the lowest, limits beyond the path are ignored, bad ones refused") {
  ProfileLimits l;
  l.speed_limits = {{15.0, 30.0, 1.0}, {10.0, 20.0, 1.5}, {100.0, 120.0, 0.0}, {-5.0, 2.0, 0.8}};
  const Trajectory tr(FilletPath({Vec2(0, 0), Vec2(40, 0)}, 6.0), l);
  const auto cap_at = [&](double s) {
    for (const auto& c : tr.caps())
      if (c.s0 <= s && s < c.s1) return c;
    return tr.caps().back();
  };
  CHECK(cap_at(1.0).cap == 0.8);
  CHECK(cap_at(12.0).cap == 1.5);
  CHECK(cap_at(17.0).cap == 1.0);
  CHECK(cap_at(25.0).cap == 1.0);
  CHECK(cap_at(35.0).cap == 2.0);
  CHECK(cap_at(17.0).source == SpeedCap::Known);
  CHECK(cap_at(35.0).source == SpeedCap::Nominal);
  CHECK(tr.phases().front().v0 == doctest::Approx(0.8));  // the start as fast as allowed: the limit
  const FilletPath line({Vec2(0, 0), Vec2(40, 0)}, 6.0);
  for (const SpeedLimit& bad : {SpeedLimit{5, 5, 1}, SpeedLimit{6, 5, 1}, SpeedLimit{std::nan(""), 5, 1},
                                SpeedLimit{0, 5, -1}, SpeedLimit{0, 5, std::nan("")}}) {
    ProfileLimits b;
    b.speed_limits = {bad};
    CHECK(message_of([&] { Trajectory(line, b); }).find("speed_limits[0]") != std::string::npos);
  }
  ProfileLimits stop;
  stop.speed_limits = {{20.0, 25.0, 0.0}};
  CHECK(message_of([&] { Trajectory(line, stop); }).find("a limit of 0 m/s is a stop before s0") != std::string::npos);
  // ... planned instead as the path up to the stop, with v_end = 0
  ProfileLimits to_stop;
  to_stop.v_end = 0.0;
  const Trajectory part(line.slice(0.0, 20.0), to_stop);
  CHECK(part.length() == doctest::Approx(20.0));
  CHECK(part.phases().back().v1 == doctest::Approx(0.0).epsilon(1e-9));
}

TEST_CASE("a slow known limit names itself as the cause of a slow stretch") {
  ProfileLimits l;
  l.speed_limits = {{10.0, 12.0, 0.01}};
  const Trajectory tr(FilletPath({Vec2(0, 0), Vec2(30, 0)}, 6.0), l);
  const auto slow = tr.slow_stretches(0.05);
  REQUIRE(slow.size() == 1);
  CHECK(slow[0].source == SpeedCap::Known);
  CHECK(slow[0].cause.find("a known speed limit of 0.01 m/s from s = 10 to 12 m") != std::string::npos);
}
