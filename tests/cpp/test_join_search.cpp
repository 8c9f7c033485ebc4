// The hybrid-A* join search: scenes with known answers, an independent
// collision check of the returned samples, and the fillet waypoints rebuilt
// with FilletPath.

#include "test_helpers.hpp"
#include "offroad/join_search.hpp"
#include "offroad/local_path.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <queue>
#include <vector>

using namespace offroad;

namespace {

const double kPi = std::acos(-1.0);
const double kInf = std::numeric_limits<double>::infinity();

// A flat scene: cells (row, col), centre x = col dx, y = (rows - 1 - row) dy.
struct Scene {
  Index rows, cols;
  double d;  // cell size
  std::vector<std::uint8_t> blocked;
  std::vector<double> elevation, values;
  Scene(Index r, Index c, double cell) : rows(r), cols(c), d(cell), blocked(r * c, 0), elevation(r * c, 0.0) {}
  Index row_of(double y) const { return rows - 1 - static_cast<Index>(std::floor(y / d + 0.5)); }
  Index col_of(double x) const { return static_cast<Index>(std::floor(x / d + 0.5)); }
  // blocks every cell whose centre lies in the rectangle
  void block(double x0, double y0, double x1, double y1) {
    for (Index r = 0; r < rows; ++r)
      for (Index c = 0; c < cols; ++c) {
        const double x = c * d, y = (rows - 1 - r) * d;
        if (x >= x0 && x <= x1 && y >= y0 && y <= y1) blocked[r * cols + c] = 1;
      }
  }
  // 8-connected Dijkstra towards the goal point with cost = distance (alpha_d = 1, alpha_m = 0),
  // on the cells blocked when it is called: an independent V.
  void solve(double gx, double gy) {
    values.assign(rows * cols, kInf);
    using E = std::pair<double, Index>;
    std::priority_queue<E, std::vector<E>, std::greater<E>> q;
    const Index g = row_of(gy) * cols + col_of(gx);
    values[g] = 0;
    q.push({0, g});
    while (!q.empty()) {
      auto [v, i] = q.top();
      q.pop();
      if (v > values[i]) continue;
      const Index r = i / cols, c = i % cols;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          if (!dr && !dc) continue;
          const Index rr = r + dr, cc = c + dc;
          if (rr < 0 || cc < 0 || rr >= rows || cc >= cols || blocked[rr * cols + cc]) continue;
          const double nv = v + d * std::hypot(dr, dc);
          if (nv < values[rr * cols + cc]) values[rr * cols + cc] = nv, q.push({nv, rr * cols + cc});
        }
    }
  }
  JoinMap map() const {
    JoinMap m;
    m.blocked = blocked.data();
    m.elevation = elevation.data();
    m.rows = rows, m.cols = cols, m.dx = m.dy = d;
    return m;
  }
  double value(double x, double y) const { return values[row_of(y) * cols + col_of(x)]; }
  // Independent check of a sample: on the grid, and no blocked cell within `clear` (Euclidean, to the cell's square).
  bool clear_of_obstacles(double x, double y, double clear) const {
    if (x < -d / 2 + clear || y < -d / 2 + clear || x > (cols - 0.5) * d - clear || y > (rows - 0.5) * d - clear) return false;
    for (Index r = 0; r < rows; ++r)
      for (Index c = 0; c < cols; ++c) {
        if (!blocked[r * cols + c]) continue;
        const double cx = c * d, cy = (rows - 1 - r) * d;
        const double ex = std::max(0.0, std::fabs(x - cx) - d / 2), ey = std::max(0.0, std::fabs(y - cy) - d / 2);
        if (std::hypot(ex, ey) < clear) return false;
      }
    return true;
  }
};

// Targets on a straight route from (x0, y) to (x1, y), heading along it, every `every` m.
void straight_targets(const Scene& s, double x0, double x1, double y, double every, std::vector<Pose2>& t,
                      std::vector<double>& c) {
  const double dir = x1 > x0 ? 1 : -1;
  for (double x = x0; dir * (x1 - x) >= -1e-9; x += dir * every) {
    t.push_back(Pose2{x, y, dir > 0 ? 0.0 : kPi});
    c.push_back(s.value(x, y));
  }
}

// A route of straight_targets, its V from s.solve (alpha_m = 0, alpha_d = 1), joined from `start`.
struct StraightJoin {
  std::vector<Pose2> targets;
  std::vector<double> costs;
  JoinOptions options;
  StraightJoin(const Scene& s, double x0, double x1, double y, double every, double turning_radius) {
    straight_targets(s, x0, x1, y, every, targets, costs);
    options.turning_radius = turning_radius;
  }
  JoinResult run(const Scene& s, const Pose2& start) const {
    return join_search(s.map(), s.values.data(), 0.0, 1.0, start, targets, costs, options);
  }
};

// The fillet waypoints rebuilt with FilletPath give the returned samples.
void check_fillets(const JoinResult& r, double radius, double margin) {
  std::size_t at = 0;
  for (const JoinSegment& g : r.segments) {
    const FilletPath fp(g.waypoints, radius);
    CHECK(fp.length() == doctest::Approx(g.length).epsilon(1e-9));
    for (double rad : fp.corner_radii())
      if (rad != 0.0) CHECK(rad == doctest::Approx(radius).epsilon(1e-9));
    const int n = std::max(1, static_cast<int>(std::ceil(g.length / margin - 1e-9)));
    for (int k = 0; k <= n; ++k, ++at) {
      REQUIRE(at < r.path.size());
      const JoinSample& q = r.path[at];
      const PathPoint p = fp.at(g.length * k / n);
      CHECK(q.direction == g.direction);
      CHECK(std::fabs(p.position.x() - q.x) <= 1e-6);
      CHECK(std::fabs(p.position.y() - q.y) <= 1e-6);
      CHECK(std::fabs(std::remainder(p.heading - q.travel_heading, 2 * kPi)) <= 1e-6);
    }
  }
  CHECK(at == r.path.size());
  for (std::size_t k = 1; k < r.path.size(); ++k)
    CHECK(std::hypot(r.path[k].x - r.path[k - 1].x, r.path[k].y - r.path[k - 1].y) <= margin * (1 + 1e-9));
}

void check_clear(const Scene& s, const JoinResult& r, double margin) {
  int bad = 0;
  for (const JoinSample& q : r.path)
    if (!s.clear_of_obstacles(q.x, q.y, 0.49 * margin)) ++bad;
  CHECK(bad == 0);
}

// Both checks of a returned path (the turning radius 3 m and the margin 0.05 m of the scenes below).
void check_path(const Scene& s, const JoinResult& r) {
  check_fillets(r, 3.0, 0.05);
  check_clear(s, r, 0.05);
}

}  // namespace

TEST_CASE("join search: open field, target ahead: joined forward, no cusp") {
  Scene s(80, 80, 0.5);
  s.solve(35, 20);
  const StraightJoin j(s, 8, 30, 20, 2, 3.0);
  const JoinResult r = j.run(s, Pose2{5, 20, 0});
  REQUIRE_MESSAGE(r.ok, r.reason);
  CHECK(r.cusps.empty());
  CHECK(r.reverse_length == 0.0);
  CHECK(r.segments.size() == 1);
  CHECK(r.segments[0].direction == 1);
  CHECK(r.cost == doctest::Approx(30.0).epsilon(1e-6));  // straight on: 30 m to the goal
  const Pose2& goal = j.targets[static_cast<std::size_t>(r.target)];
  CHECK(std::hypot(r.path.back().x - goal.x, r.path.back().y - goal.y) <= 1e-5);
  check_path(s, r);
  MESSAGE("open field: " << r.expansions << " expansions, " << r.seconds * 1e3 << " ms");
}

TEST_CASE("join search: 1 m in front of a long wall with the route behind: a cusp, collision-free") {
  Scene s(80, 80, 0.5);
  s.solve(5, 20);  // the route runs west, behind the car
  s.block(21, 2, 21.5, 38);  // the wall, sensed after the route was planned
  StraightJoin j(s, 18, 8, 20, 1, 3.0);
  JoinOptions& o = j.options;
  const JoinResult r = j.run(s, Pose2{20, 20, 0});
  REQUIRE_MESSAGE(r.ok, r.reason);
  CHECK(r.cusps.size() >= 1);
  CHECK(r.reverse_length > 0.0);
  CHECK(r.segments.back().direction == 1);
  CHECK(r.path.back().direction == 1);
  check_path(s, r);
  MESSAGE("wall: " << r.segments.size() << " segments, " << r.cusps.size() << " cusps, " << r.expansions
                   << " expansions, " << r.seconds * 1e3 << " ms");

  SUBCASE("rolling forward: the first segment is at least first_cusp_min") {
    o.start_direction = 1;
    o.first_cusp_min = 0.5;
    const JoinResult f = j.run(s, Pose2{20, 20, 0});
    REQUIRE_MESSAGE(f.ok, f.reason);
    CHECK(f.segments.front().direction == 1);
    CHECK(f.segments.front().length >= 0.5 - 1e-9);
    CHECK(f.cusps.size() >= 1);
    check_path(s, f);
    // braking takes 2 m but the wall is 1 m ahead: no join
    o.first_cusp_min = 2.0;
    const JoinResult g = j.run(s, Pose2{20, 20, 0});
    CHECK(!g.ok);
    CHECK(g.reason.find("boxed in") != std::string::npos);
  }
  SUBCASE("rolling in reverse: no cusp needed before going forward is allowed only after first_cusp_min") {
    o.start_direction = -1;
    o.first_cusp_min = 1.0;
    const JoinResult f = j.run(s, Pose2{20, 20, 0});
    REQUIRE_MESSAGE(f.ok, f.reason);
    CHECK(f.segments.front().direction == -1);
    CHECK(f.segments.front().length >= 1.0 - 1e-9);
  }
  SUBCASE("without reverse the car cannot turn") {
    o.allow_reverse = false;
    const JoinResult f = j.run(s, Pose2{20, 20, 0});
    CHECK(!f.ok);
  }
}

TEST_CASE("join search: a car closer to a wall than the margin, or slower than a primitive is long") {
  Scene s(80, 80, 0.5);
  s.solve(5, 20);  // the route runs west, behind the car
  s.block(21, 2, 21.5, 38);  // the wall's face at x = 20.75
  StraightJoin j(s, 18, 8, 20, 1, 3.0);
  JoinOptions& o = j.options;
  const auto never_inside = [&](const JoinResult& r) {
    int bad = 0;
    for (const JoinSample& q : r.path)
      if (!s.clear_of_obstacles(q.x, q.y, 0.0)) ++bad;
    CHECK(bad == 0);
  };
  SUBCASE("at rest 0.03 m from the wall (margin 0.05 m): the search keeps the clearance the car has") {
    const JoinResult r = j.run(s, Pose2{20.72, 20, 0});
    REQUIRE_MESSAGE(r.ok, r.reason);  // was: "the start pose ... is blocked"
    CHECK(r.segments.front().direction == -1);
    check_fillets(r, 3.0, 0.025);  // the margin halved once: the car's box of 0.025 m is clear
    never_inside(r);
  }
  SUBCASE("rolling forward 0.15 m from the wall with a braking distance of 0.05 m: stops, then backs up") {
    o.start_direction = 1;
    o.first_cusp_min = 0.05;
    const JoinResult r = j.run(s, Pose2{20.6, 20, 0});
    REQUIRE_MESSAGE(r.ok, r.reason);  // was: boxed in (every forward primitive, 0.75 m, meets the wall)
    CHECK(r.segments.front().direction == 1);
    CHECK(r.segments.front().length == doctest::Approx(0.05).epsilon(1e-9));
    CHECK(r.cusps.size() >= 1);
    check_path(s, r);
  }
}

TEST_CASE("join search: boxed in a pen smaller than a turn") {
  Scene s(60, 60, 0.5);
  s.solve(25, 5);
  // a closed pen 3 m x 3 m inside, around the car at (15, 15)
  s.block(13, 13, 17, 13.4);
  s.block(13, 16.6, 17, 17);
  s.block(13, 13, 13.4, 17);
  s.block(16.6, 13, 17, 17);
  const StraightJoin j(s, 20, 25, 5, 1, 3.0);
  const JoinResult r = j.run(s, Pose2{15, 15, 0.3});
  CHECK(!r.ok);
  CHECK_MESSAGE(r.reason.find("boxed in on the known map") != std::string::npos, r.reason);
  CHECK(r.expansions > 1);
  CHECK(r.expansions < j.options.max_expansions);
}

TEST_CASE("join search: reasons and bad inputs") {
  Scene s(40, 40, 0.5);
  s.solve(15, 10);
  std::vector<Pose2> t{{15, 10, 0}};
  std::vector<double> c{0.0};
  JoinOptions o;
  o.turning_radius = 2.0;
  s.block(4.5, 4.5, 5.5, 5.5);
  const JoinResult b = join_search(s.map(), s.values.data(), 0.0, 1.0, Pose2{5, 5, 0}, t, c, o);
  CHECK(!b.ok);
  CHECK(b.reason.find("start pose") != std::string::npos);
  o.max_expansions = 1;
  const JoinResult m = join_search(s.map(), s.values.data(), 0.0, 1.0, Pose2{2, 15, kPi}, t, c, o);
  CHECK(!m.ok);
  CHECK(m.reason == "no join within 1 expansions");
  using testing::message_of;
  o.max_expansions = 100;
  o.turning_radius = 0.0;
  CHECK(message_of([&] { join_search(s.map(), s.values.data(), 0.0, 1.0, Pose2{2, 15, 0}, t, c, o); }).find("turning_radius") != std::string::npos);
  o.turning_radius = 2.0;
  CHECK(message_of([&] { join_search(s.map(), s.values.data(), 0.0, 1.0, Pose2{NAN, 15, 0}, t, c, o); }).find("start pose") != std::string::npos);
  CHECK(message_of([&] { join_search(s.map(), s.values.data(), 0.0, 1.0, Pose2{2, 15, 0}, t, {}, o); }).find("target_costs") != std::string::npos);
  CHECK(message_of([&] { join_search(s.map(), s.values.data(), 0.0, 0.0, Pose2{2, 15, 0}, t, c, o); }).find("alpha_d") != std::string::npos);
}

TEST_CASE("FilletPath: tangents that exactly fill a leg (zero-length straight between two fillets)") {
  const double R = 2.0;
  // an S: left quarter turn then right quarter turn, corners R apart along their shared leg (tan 45 = 1)
  const std::vector<Vec2> w{Vec2(0, 0), Vec2(R, 0), Vec2(R, 2 * R), Vec2(2 * R, 2 * R)};
  const FilletPath fp(w, R);
  CHECK(fp.corner_radii() == std::vector<double>{R, R});
  REQUIRE(fp.pieces().size() == 2);
  CHECK(fp.length() == doctest::Approx(R * kPi).epsilon(1e-14));
  const PathPoint mid = fp.at(R * kPi / 2);
  CHECK(mid.position.x() == doctest::Approx(R));
  CHECK(mid.position.y() == doctest::Approx(R));
}

TEST_CASE("free_run: the free length along a straight and an arc") {
  Scene s(40, 40, 0.5);
  s.block(10, 0, 10.5, 19.5);  // a wall at x = 10 (cells from x = 9.75)
  const JoinMap m = s.map();
  const double run = free_run(m, Pose2{5, 10, 0}, 1, 0.0, 20.0, 0.05);
  CHECK(run >= 9.75 - 0.05 - 5 - 0.05 - 1e-9);  // the last sample (0.05 m apart) whose box stays off x = 9.75
  CHECK(run <= 9.75 - 0.05 - 5 + 1e-9);
  CHECK(free_run(m, Pose2{5, 10, 0}, -1, 0.0, 3.0, 0.05) == doctest::Approx(3.0));
  CHECK(free_run(m, Pose2{5, 10, 0}, 1, 0.0, 2.0, 0.05) == doctest::Approx(2.0));
  // a left arc of radius 2 away from the wall: a full circle fits
  CHECK(free_run(m, Pose2{5, 10, kPi / 2}, 1, 0.5, 4 * kPi, 0.05) == doctest::Approx(4 * kPi));
  CHECK(free_run(m, Pose2{10, 10, 0}, 1, 0.0, 2.0, 0.05) == 0.0);
}
