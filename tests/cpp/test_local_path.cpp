// Fillet paths, shortcuts, the speed profile and the TPSM table.

#include "test_helpers.hpp"
#include "offroad/offroad.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <functional>
#include <string>
#include <set>

using namespace offroad;

namespace {
const double kPi = std::acos(-1.0);
std::vector<Vec2> paper_waypoints() { return {Vec2(885, 418.5), Vec2(892.5, 411), Vec2(885, 403.5)}; }
}  // namespace

TEST_CASE("the paper's LPP example: breakpoints for rho = 6 m and rho = 4 m") {
  const FilletPath six(paper_waypoints(), 6.0);
  const auto b6 = six.breakpoints();
  REQUIRE(b6.size() == 3);
  const double leg = std::hypot(7.5, 7.5);
  CHECK(b6[0] == doctest::Approx(leg - 6).epsilon(1e-14));
  CHECK(b6[1] == doctest::Approx(leg - 6 + 3 * kPi).epsilon(1e-14));
  CHECK(b6[2] == doctest::Approx(2 * (leg - 6) + 3 * kPi).epsilon(1e-14));
  CHECK(std::round(b6[0] * 1e4) / 1e4 == doctest::Approx(4.6066));  // the paper's printed figures
  CHECK(std::round(b6[1] * 1e4) / 1e4 == doctest::Approx(14.0314));
  CHECK(std::round(b6[2] * 1e4) / 1e4 == doctest::Approx(18.6380));
  const auto b4 = FilletPath(paper_waypoints(), 4.0).breakpoints();
  CHECK(std::round(b4[0] * 1e4) / 1e4 == doctest::Approx(6.6066));
  CHECK(std::round(b4[1] * 1e4) / 1e4 == doctest::Approx(12.8898));
  CHECK(std::round(b4[2] * 1e4) / 1e4 == doctest::Approx(19.4964));
  // a right turn: negative curvature 1/6 on the arc, 0 on the lines
  CHECK(six.at(1.0).curvature == 0.0);
  CHECK(six.at(8.0).curvature == doctest::Approx(-1.0 / 6));
  CHECK(six.corner_radii() == std::vector<double>{6.0});
}

TEST_CASE("fillet paths are C1: position and tangent continuous at every joint") {
  const std::vector<Vec2> w{Vec2(0, 0), Vec2(10, 0), Vec2(14, 6), Vec2(4, 9), Vec2(-3, 2)};
  const FilletPath p(w, 3.0);
  for (double b : p.breakpoints()) {
    const double h = 1e-9;
    const PathPoint l = p.at(b - h), r = p.at(b + h);
    CHECK((l.position - r.position).norm() < 1e-8);
    CHECK((l.tangent - r.tangent).norm() < 1e-8);
  }
  // the path ends at the waypoints and passes each interior corner at distance r (1/cos(theta/2) - 1)
  CHECK((p.at(0).position - w.front()).norm() < 1e-12);
  CHECK((p.at(p.length()).position - w.back()).norm() < 1e-9);
  int arcs = 0;
  for (const PathPiece& piece : p.pieces()) {
    if (piece.kind != PathPiece::Kind::Arc) continue;
    const double r = 1.0 / std::fabs(piece.curvature), theta = piece.length / r;
    const Vec2 mid = p.at(piece.s0 + piece.length / 2).position;
    CHECK((mid - w[static_cast<std::size_t>(piece.corner)]).norm() ==
          doctest::Approx(r * (1.0 / std::cos(theta / 2) - 1.0)).epsilon(1e-12));
    ++arcs;
  }
  CHECK(arcs == 3);
}

TEST_CASE("close corners get smaller radii instead of overlapping arcs") {
  const std::vector<Vec2> w{Vec2(0, 0), Vec2(10, 0), Vec2(10, 2), Vec2(20, 2)};  // two 90 deg turns 2 m apart
  const FilletPath p(w, 5.0);
  REQUIRE(p.corner_radii().size() == 2);
  CHECK(p.corner_radii()[0] == doctest::Approx(1.0));  // tangents 5 + 5 scaled to the 2 m leg
  CHECK(p.corner_radii()[1] == doctest::Approx(1.0));
  for (const PathPiece& piece : p.pieces()) CHECK(piece.length > 0);
}

TEST_CASE("bad waypoints are refused with the value") {
  CHECK_THROWS_WITH_AS(FilletPath({Vec2(0, 0)}, 1.0), doctest::Contains("at least two waypoints"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(FilletPath({Vec2(0, 0), Vec2(0, 0)}, 1.0), doctest::Contains("same point"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(FilletPath({Vec2(0, 0), Vec2(1, 0)}, 0.0), doctest::Contains("rho"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(FilletPath({Vec2(0, 0), Vec2(NAN, 0)}, 1.0), doctest::Contains("not finite"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(FilletPath({Vec2(0, 0), Vec2(1, 0), Vec2(0, 0)}, 1.0), doctest::Contains("reverses"),
                       std::invalid_argument);
}

TEST_CASE("the paper's example at v_T = v0: CV throughout at 2 m/s") {
  ProfileLimits l;
  l.v0 = 2.0;
  l.psi_dot_max = 1.0;
  for (double rho : {6.0, 4.0}) {
    const Trajectory t(FilletPath(paper_waypoints(), rho), l);
    REQUIRE(t.phases().size() == 1);
    const TrajectoryPhase& p = t.phases()[0];
    CHECK(p.output == TpsmOutput::CV);
    CHECK(p.rule == 5);
    CHECK(p.p[3]);
    CHECK(p.p[4]);
    CHECK(t.duration() == doctest::Approx(t.length() / 2.0));
  }
}

TEST_CASE("a sharp turn: brake for it, hold the turn speed, accelerate after") {
  ProfileLimits l;
  l.v0 = 4.0;
  l.psi_dot_max = 0.5;  // the 6 m arc allows 3 m/s
  l.accel_max = 1.0;
  l.decel_max = 2.0;
  const std::vector<Vec2> w{Vec2(0, 0), Vec2(30, 0), Vec2(30, 30)};
  const Trajectory t(FilletPath(w, 6.0), l);
  std::set<int> rules;
  for (const TrajectoryPhase& p : t.phases()) rules.insert(p.rule);
  CHECK(rules == std::set<int>{2, 4, 5});
  const auto& ph = t.phases();
  REQUIRE(ph.size() == 5);  // CV v0, DEC for the turn, CV at 3 m/s on the arc, ACC back to v0, CV
  CHECK(ph[1].output == TpsmOutput::DEC);
  CHECK(ph[1].v1 == doctest::Approx(3.0));
  CHECK(!ph[1].p[4]);
  CHECK(ph[2].output == TpsmOutput::CV);
  CHECK(ph[2].v0 == doctest::Approx(3.0));
  CHECK(ph[3].output == TpsmOutput::ACC);
  CHECK(ph[4].output == TpsmOutput::CV);
  CHECK(ph[4].v0 == doctest::Approx(4.0));
  CHECK(ph[1].s1 == doctest::Approx(t.path().breakpoints()[0]));  // braking ends where the arc starts
  // the yaw rate on the arc never exceeds the limit
  for (double time = 0; time < t.duration(); time += 0.01) {
    const TrajectorySample s = t.at(time);
    const double kappa = std::fabs(t.path().at(s.s).curvature);
    CHECK(s.speed * kappa <= l.psi_dot_max * (1 + 1e-9));
  }
}

TEST_CASE("stopping at the end and braking for the normal force on a crest") {
  ProfileLimits l;
  l.v0 = 10.0;
  l.accel_max = 2.0;
  l.decel_max = 3.0;
  l.v_end = 0.0;
  const Trajectory stop(FilletPath({Vec2(0, 0), Vec2(100, 0)}, 1.0), l);
  CHECK(stop.phases().back().rule == 3);
  CHECK(stop.phases().back().v1 == doctest::Approx(0.0).epsilon(1e-9));
  // z = -0.05 (x - 50)^2: t'Ht = -0.1, F_N >= 0.1 m g needs v^2 <= g (1 - 0.1 N) / 0.1
  l.v_end = std::numeric_limits<double>::quiet_NaN();
  const SurfaceDerivatives crest = [](double x, double) {
    return std::array<double, 5>{-0.1 * (x - 50), 0.0, -0.1, 0.0, 0.0};
  };
  const Trajectory t(FilletPath({Vec2(0, 0), Vec2(100, 0)}, 1.0), l, crest);
  bool braked_for_fn = false;
  for (const TrajectoryPhase& p : t.phases()) braked_for_fn |= p.rule == 1 && !p.p[0];
  CHECK(braked_for_fn);
  const double v_crest = t.at(t.time_at(50.0)).speed;
  CHECK(v_crest < 10.0);
  CHECK(t.normal_force(50.0, v_crest) >= 0.1 * l.mass * l.gravity * (1 - 1e-9));
  CHECK(t.normal_force(50.0, 10.0) < 0.0);  // at v0 the car would leave the ground
}

TEST_CASE("r_d(t) derivatives match finite differences away from breakpoints") {
  ProfileLimits l;
  l.v0 = 3.0;
  l.psi_dot_max = 0.4;
  l.v_start = 0.0;
  l.v_end = 0.0;
  const Trajectory t(FilletPath({Vec2(0, 0), Vec2(20, 0), Vec2(25, 15), Vec2(5, 25)}, 4.0), l);
  const auto& bp = t.breakpoints_t();
  const double h = 1e-5;
  int checked = 0;
  for (double time = 0.05; time < t.duration() - 0.05; time += 0.037) {
    bool near = false;
    for (double b : bp) near |= std::fabs(b - time) < 3 * h;
    if (near) continue;
    const auto a = t.at(time - h), c = t.at(time + h), m = t.at(time);
    CHECK(((c.position - a.position) / (2 * h) - m.velocity).norm() < 1e-6);
    CHECK(((c.velocity - a.velocity) / (2 * h) - m.acceleration).norm() < 1e-5);
    ++checked;
  }
  CHECK(checked > 100);
}

TEST_CASE("shortcuts never cross an obstacle or a too-steep stretch") {
  TerrainGrid g;
  g.dx = g.dy = 1.0;
  g.elevation = RowMatrixXd::Zero(9, 9);
  g.obstacles = RowMatrixXu8::Zero(9, 9);
  for (Index r = 2; r < 7; ++r) g.obstacles(r, 4) = 1;  // a wall in column 4, open at the top and bottom
  CHECK(!segment_feasible(g, Cell{4, 0}, Cell{4, 8}, 1.0));
  CHECK(segment_feasible(g, Cell{0, 0}, Cell{0, 8}, 1.0));
  CHECK(!segment_feasible(g, Cell{1, 3}, Cell{2, 5}, 1.0));  // passes through the wall's end cell
  CHECK(!segment_feasible(g, Cell{1, 3}, Cell{3, 5}, 1.0));  // touches the wall's corner: counted
  // a ramp: 0.2 per cell is over a 0.1 limit
  RowMatrixXd ramp = RowMatrixXd::Zero(9, 9);
  for (Index c = 0; c < 9; ++c) ramp.col(c).setConstant(0.2 * static_cast<double>(c));
  g.elevation = ramp;
  g.obstacles.setZero();
  CHECK(!segment_feasible(g, Cell{0, 0}, Cell{0, 5}, 0.1));
  CHECK(segment_feasible(g, Cell{0, 0}, Cell{8, 0}, 0.1));  // along the contour
  // the route around the wall, shortcut: each kept segment feasible
  g.elevation.setZero();
  for (Index r = 2; r < 7; ++r) g.obstacles(r, 4) = 1;
  const std::vector<Cell> route = {Cell{4, 0}, Cell{4, 1}, Cell{4, 2}, Cell{3, 3}, Cell{2, 3}, Cell{1, 4}, Cell{2, 5}, Cell{3, 5}, Cell{4, 6},
           Cell{4, 7}, Cell{4, 8}};
  const auto cut = shortcut_route(g, route, 1.0);
  CHECK(cut.size() < route.size());
  CHECK(cut.front() == route.front());
  CHECK(cut.back() == route.back());
  for (std::size_t k = 1; k < cut.size(); ++k) {
    const bool neighbours = std::abs(cut[k].row - cut[k - 1].row) <= 1 && std::abs(cut[k].col - cut[k - 1].col) <= 1;
    CHECK((neighbours || segment_feasible(g, cut[k - 1], cut[k], 1.0)));
    for (int i = 0; i <= 1000; ++i) {  // independently: the cells under 1001 points of the segment are free
      const double f = i / 1000.0;
      const auto row = static_cast<Index>(std::floor(cut[k - 1].row + f * (cut[k].row - cut[k - 1].row) + 0.5));
      const auto col = static_cast<Index>(std::floor(cut[k - 1].col + f * (cut[k].col - cut[k - 1].col) + 0.5));
      CHECK(g.obstacles(row, col) == 0);
    }
  }
  CHECK(merge_straight_moves(route).size() < route.size());
}

TEST_CASE("unset v_start starts at the lowest of v0, the first cap and the speed that can brake in time") {
  // A tight corner 1 m after the start: radius 0.5 m at 0.1 rad/s allows 0.05 m/s.
  ProfileLimits l;
  l.v0 = 5.0;
  l.psi_dot_max = 0.1;
  const FilletPath path({Vec2(0, 0), Vec2(1, 0), Vec2(1, 1)}, 0.5);
  const Trajectory t(path, l);
  const double line = path.pieces().front().length, cap = 0.1 * path.corner_radii()[0];
  const double room = std::sqrt(cap * cap + 2 * l.decel_max * line);  // closed form: brake to the cap by the arc
  CHECK(t.phases().front().v0 == doctest::Approx(room).epsilon(1e-12));
  CHECK(t.phases().front().output == TpsmOutput::DEC);
  CHECK(t.at(t.time_at(line)).speed == doctest::Approx(cap).epsilon(1e-9));
  // a v_start the path cannot allow is still refused, naming v_start
  l.v_start = 5.0;
  CHECK(offroad::testing::message_of([&] { Trajectory(path, l); }).find("v_start 5 m/s is above what the path allows") == 0);
  l.v_start = room;  // exactly the limit is fine
  CHECK_NOTHROW(Trajectory(path, l));
}

TEST_CASE("amounts of work are bounded before the work: normal-force samples and arc samples") {
  ProfileLimits l;
  l.normal_force_step = 1e-9;
  const SurfaceDerivatives flat = [](double, double) { return std::array<double, 5>{0, 0, 0, 0, 0}; };
  const FilletPath path(paper_waypoints(), 6.0);
  const std::string m = offroad::testing::message_of([&] { Trajectory(path, l, flat); });
  CHECK(m.find("normal_force_step 1e-09 m gives") == 0);
  CHECK(m.find("above max_samples 10000000") != std::string::npos);
  l.normal_force_step = 0.25;
  l.max_samples = 10;  // the paper's 18.6 m path needs 76 samples
  CHECK(offroad::testing::message_of([&] { Trajectory(path, l, flat); }).find("normal_force_step 0.25 m gives") == 0);
  l.max_samples = 100;
  CHECK_NOTHROW(Trajectory(path, l, flat));
  int calls = 0;
  const FilletPath::BlockedFn never = [&](const Vec2&) { return ++calls, false; };
  CHECK(offroad::testing::message_of([&] { FilletPath(paper_waypoints(), 6.0, never, 1e-12); }).find("sample_step 1e-12 m gives") == 0);
  CHECK(calls == 0);  // refused before any sample was tested
  CHECK(offroad::testing::message_of([&] { FilletPath(paper_waypoints(), 6.0, never, std::nan("")); }).find("sample_step must be") == 0);
  CHECK_NOTHROW(FilletPath(paper_waypoints(), 6.0, never, 0.1));
  CHECK(calls > 90);  // 3 pi * 6 / 0.1 = 94.2 samples on the arc
}

TEST_CASE("waypoints far apart, close together and profiles that overflow") {
  CHECK(offroad::testing::message_of([] { FilletPath({Vec2(0, 0), Vec2(1e300, 0)}, 1.0); }).find("waypoint 1 (1e+300, 0) is out of range") ==
        0);
  const FilletPath far({Vec2(-1e150, 0), Vec2(1e150, 0), Vec2(1e150, 1e150)}, 6.0);
  CHECK(std::isfinite(far.length()));
  CHECK(far.length() == doctest::Approx(3e150 - 12 + 3 * kPi).epsilon(1e-12));
  // 2e-9 m apart: a valid, tiny path whose corner allows 2e-9 m/s
  const FilletPath tiny({Vec2(0, 0), Vec2(2e-9, 0), Vec2(2e-9, 2e-9)}, 6.0);
  ProfileLimits l;
  const Trajectory t(tiny, l);
  CHECK(t.slow_stretches(0.05).size() == 1);
  // v0 of 1e-320 m/s: a duration that overflows is refused, not handed out as inf
  l.v0 = 1e-320;
  CHECK(offroad::testing::message_of([&] { Trajectory(FilletPath(paper_waypoints(), 6.0), l); }).find("overflows (duration inf s)") !=
        std::string::npos);
  l.v0 = 1e200;  // its square overflows
  CHECK(offroad::testing::message_of([&] { validate(l); }).find("ProfileLimits.v0 = 1e+200: expected a finite speed > 0 m/s whose square is finite") == 0);
}

TEST_CASE("slow stretches: where the plan is slower than a speed, and which cap makes it so") {
  ProfileLimits l;
  l.v0 = 2.0;
  l.psi_dot_max = 0.5;
  l.v_end = 0.0;
  const FilletPath path({Vec2(0, 0), Vec2(10, 0), Vec2(10, 10)}, 0.01);
  const Trajectory t(path, l);
  const auto st = t.slow_stretches(0.05);
  REQUIRE(st.size() == 2);
  // the corner: the turn cap psi_dot_max * r = 0.005 m/s over the arc (s from 9.99 to 10.0057)
  CHECK(st[0].source == SpeedCap::Turn);
  CHECK(st[0].corner == 1);
  CHECK(st[0].radius == doctest::Approx(0.01));
  CHECK(st[0].lowest == doctest::Approx(0.005).epsilon(1e-9));
  CHECK(st[0].cap == doctest::Approx(0.005).epsilon(1e-9));
  CHECK(!st[0].at_end);
  CHECK(st[0].cause.find("psi_dot_max 0.5 rad/s x radius = 0.005 m/s") != std::string::npos);
  // braking at 2 m/s^2 from 0.05 m/s to the cap: (0.05^2 - 0.005^2) / 4 before the arc
  CHECK(st[0].s0 == doctest::Approx(path.pieces()[0].length - (0.05 * 0.05 - 0.005 * 0.005) / 4).epsilon(1e-9));
  // the planned stop at the end
  CHECK(st[1].at_end);
  CHECK(st[1].source == SpeedCap::End);
  CHECK(st[1].t1 == doctest::Approx(t.duration()));
  CHECK(st[1].t1 - st[1].t0 == doctest::Approx(0.05 / l.decel_max).epsilon(1e-9));
  CHECK(t.max_speed(st[0].t0, st[0].t1) <= 0.05 * (1 + 1e-9));
  CHECK(t.slow_stretches(0.001).size() == 1);  // the stop is below every speed
}

TEST_CASE("slow stretches at two corners: each names its own turn, at the lowest phase boundary inside it") {
  // Two tight corners, each 0.4 rad/s x 0.01 m = 0.004 m/s; the lowest point is where the line's cap
  // (v0) meets the arc's, and the lower of the two caps is named.
  ProfileLimits l;
  l.v0 = 2.0;
  l.psi_dot_max = 0.4;
  const FilletPath path({Vec2(0, 0), Vec2(10, 0), Vec2(10, 10), Vec2(20, 10)}, 0.01);
  const Trajectory t(path, l);
  const auto st = t.slow_stretches(0.05);
  REQUIRE(st.size() == 2);
  for (std::size_t k = 0; k < 2; ++k) {
    CHECK(st[k].source == SpeedCap::Turn);
    CHECK(st[k].corner == static_cast<int>(k + 1));
    CHECK(st[k].lowest == doctest::Approx(0.004).epsilon(1e-9));  // 0.4 rad/s x 0.01 m
    // the lowest speed is the minimum over the phases inside the stretch
    double lowest = 1e300;
    for (const TrajectoryPhase& p : t.phases())
      if (p.t0 >= st[k].t0 && p.t0 <= st[k].t1) lowest = std::min(lowest, p.v0);
    CHECK(st[k].lowest == doctest::Approx(lowest).epsilon(1e-12));
  }
}

TEST_CASE("normal_force refuses a speed whose square overflows, naming v") {
  ProfileLimits l;
  const FilletPath path({Vec2(0, 0), Vec2(10, 0), Vec2(10, 10)}, 6.0);
  const SurfaceDerivatives crest = [](double, double) { return std::array<double, 5>{0, 0, -0.01, 0, -0.01}; };
  for (const Trajectory& t : {Trajectory(path, l), Trajectory(path, l, crest)}) {
    CHECK(offroad::testing::message_of([&] { t.normal_force(1.0, 1e160); })
              .find("v must be a finite speed whose square is finite (|v| below 1e154 m/s), got 1e+160") == 0);
    CHECK(offroad::testing::message_of([&] { t.normal_force(1.0, std::nan("")); }).find("v must be") == 0);
    CHECK(offroad::testing::message_of([&] { t.normal_force(std::nan(""), 1.0); }).find("s must be a finite arc length") == 0);
    CHECK(std::isfinite(t.normal_force(1.0, 1e150)));  // a square of 1e300 is finite: a (huge, negative) force
  }
  // m (g + v^2 t'Ht) / sqrt(1 + |grad|^2) with t'Ht = -0.01 on the first leg
  CHECK(Trajectory(path, l, crest).normal_force(1.0, 10.0) == doctest::Approx(l.mass * (l.gravity - 1.0)).epsilon(1e-14));
}

TEST_CASE("segments and shortcuts on a view of a window of a larger array equal those on a copy of it") {
  const auto big = testing::random_grid(30, 40, 1.5, 2.0, 0.4, 0.1, 11);
  const Index r0 = 4, c0 = 7, rows = 20, cols = 25;
  TerrainGrid copy;
  copy.elevation = big.elevation.block(r0, c0, rows, cols);
  copy.obstacles = big.obstacles.block(r0, c0, rows, cols);
  copy.dx = big.dx;
  copy.dy = big.dy;
  const TerrainView window(
      TerrainView::Elevation(&big.elevation(r0, c0), rows, cols, Eigen::OuterStride<>(big.elevation.cols())), big.dx,
      big.dy, TerrainView::Obstacles(&big.obstacles(r0, c0), rows, cols, Eigen::OuterStride<>(big.obstacles.cols())));
  int feasible = 0, infeasible = 0;
  for (Index a = 0; a < rows * cols; a += 7)
    for (Index b = 3; b < rows * cols; b += 11) {
      const Cell ca{a / cols, a % cols}, cb{b / cols, b % cols};
      const bool f = segment_feasible(window, ca, cb, 0.3);
      CHECK(f == segment_feasible(copy, ca, cb, 0.3));
      (f ? feasible : infeasible) += 1;
    }
  CHECK(feasible > 0);  // both answers occur: the comparison can fail
  CHECK(infeasible > 0);
  std::vector<Cell> route;
  for (Index c = 0; c < cols; ++c) route.push_back(Cell{rows / 2, c});
  CHECK(shortcut_route(window, route, 10.0) == shortcut_route(copy, route, 10.0));
}
