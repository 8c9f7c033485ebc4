#include "offroad/route_planner.hpp"

#include "offroad/errors.hpp"
#include "test_helpers.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>

using namespace offroad;

namespace {
const double kInf = std::numeric_limits<double>::infinity();

bool same_values(const RowMatrixXd& a, const std::vector<double>& b, double rel) {
  for (Index i = 0; i < a.size(); ++i) {
    const double x = a.data()[i], y = b[static_cast<std::size_t>(i)];
    if (std::isinf(x) || std::isinf(y)) {
      if (x != y) return false;
    } else if (std::abs(x - y) > rel * std::max(1.0, std::abs(y))) {
      return false;
    }
  }
  return true;
}
}  // namespace

TEST_CASE("flat ground: V is the octile distance to the goal") {
  TerrainGrid g;
  g.elevation = RowMatrixXd::Constant(40, 60, 100.0);
  g.dx = g.dy = 2.0;
  const GridGraph graph(g, kWetSlopeLimit);
  const Cell goal{13, 41};
  for (Method m : {Method::ValueIteration, Method::Dijkstra}) {
    const Solution s = solve(graph, goal, CostWeights{0.3, 1.0}, m);
    for (Index r = 0; r < g.rows(); ++r)
      for (Index c = 0; c < g.cols(); ++c) {
        const double a = std::abs(double(r - goal.row)), b = std::abs(double(c - goal.col));
        const double expected = 2.0 * (std::max(a, b) - std::min(a, b)) + 2.0 * std::sqrt(2.0) * std::min(a, b);
        CHECK(s.values(r, c) == doctest::Approx(expected).epsilon(1e-12));
      }
    CHECK(s.full_passes == 1);
    CHECK(s.policy(goal.row, goal.col) == kStay);
    CHECK(s.policy(goal.row, goal.col + 5) == kWest);
    CHECK(s.policy(goal.row + 3, goal.col - 3) == kNorthEast);
  }
}

TEST_CASE("value iteration equals Dijkstra and Bellman-Ford on random terrains") {
  unsigned seed = 0;
  for (double dx : {1.0, 2.5})
    for (double dy : {1.0, 0.7})
      for (double limit : {kDrySlopeLimit, kWetSlopeLimit}) {
        ++seed;
        auto g = testing::random_grid(37 + seed, 71 - seed, dx, dy, 0.08, 0.15, seed);
        const Cell goal{g.rows() / 2, g.cols() / 3};
        g.obstacles(goal.row, goal.col) = 0;
        const GridGraph graph(g, limit);
        const CostWeights w{0.4, 0.6};
        const Solution vi = solve(graph, goal, w, Method::ValueIteration);
        const Solution dj = solve(graph, goal, w, Method::Dijkstra);
        const auto bf = testing::bellman_ford(g, goal, limit, w);
        CAPTURE(seed);
        CHECK(same_values(vi.values, bf, 1e-12));
        std::vector<double> dv(dj.values.data(), dj.values.data() + dj.values.size());
        CHECK(same_values(vi.values, dv, 1e-12));
        CHECK(vi.iterations >= 1);
        CHECK(vi.full_passes == 1);  // the tile sweeps reach the fixed point themselves
        // every finite cell but the goal has a move; infinite cells none
        for (Index i = 0; i < g.size(); ++i) {
          const bool finite = std::isfinite(vi.values.data()[i]);
          CHECK((vi.policy.data()[i] != kNoAction) == finite);
        }
      }
}

TEST_CASE("routes follow the policy, cost V(start), stay within the limit and off obstacles") {
  const auto g = testing::random_grid(80, 90, 1.5, 1.5, 0.1, 0.1, 42);
  TerrainGrid grid = g;
  grid.obstacles(40, 45) = 0;
  const GridGraph graph(grid, kDrySlopeLimit);
  const CostWeights w = resolve_weights(graph, {WeightRule::Paper, {}});
  const Solution s = solve(graph, {40, 45}, w);
  int reachable = 0;
  for (Index r = 0; r < grid.rows(); r += 7)
    for (Index c = 0; c < grid.cols(); c += 5) {
      const Route route = follow_policy(graph, s, {r, c});
      if (!route.reachable()) {
        CHECK_FALSE(route.reason.empty());
        CHECK(route.cells.empty());
        continue;
      }
      ++reachable;
      CHECK(route.reason.empty());
      CHECK(route.cells.front() == Cell{r, c});
      CHECK(route.cells.back() == Cell{40, 45});
      CHECK(route.cost == doctest::Approx(s.values(r, c)).epsilon(1e-12));
      CHECK(route.actions.size() + 1 == route.cells.size());
      double length = 0.0, max_deg = 0.0;
      for (std::size_t k = 0; k + 1 < route.cells.size(); ++k) {
        const Cell a = route.cells[k], b = route.cells[k + 1];
        CHECK(std::abs(a.row - b.row) <= 1);
        CHECK(std::abs(a.col - b.col) <= 1);
        CHECK(grid.obstacles(b.row, b.col) == 0);
        const double d = std::hypot((a.row - b.row) * grid.dy, (a.col - b.col) * grid.dx);
        const double m = std::abs(grid.elevation(b.row, b.col) - grid.elevation(a.row, a.col)) / d;
        CHECK(m <= kDrySlopeLimit);
        length += d;
        max_deg = std::max(max_deg, std::atan(m) * 180 / M_PI);
      }
      CHECK(route.length_m == doctest::Approx(length));
      CHECK(route.max_slope_deg == doctest::Approx(max_deg));
      CHECK(route.mean_slope_deg <= route.max_slope_deg + 1e-12);
      CHECK(route.elevation_gain_m - route.elevation_loss_m ==
            doctest::Approx(grid.elevation(40, 45) - grid.elevation(r, c)));
    }
  CHECK(reachable > 20);
}

TEST_CASE("unreachable starts say why") {
  TerrainGrid g;
  g.elevation = RowMatrixXd::Zero(5, 9);
  g.obstacles = RowMatrixXu8::Zero(5, 9);
  g.obstacles.col(4).setOnes();  // a wall splits the map
  g.elevation(0, 0) = 50.0;      // a pillar: no move out of (0, 0)
  const GridGraph graph(g, kDrySlopeLimit);
  const Solution s = solve(graph, {2, 7}, CostWeights{0.0, 1.0});
  CHECK(follow_policy(graph, s, {2, 8}).reachable());
  const Route across = follow_policy(graph, s, {2, 1});
  CHECK(across.status == RouteStatus::NoConnection);
  CHECK(across.reason.find("no connection") != std::string::npos);
  const Route wall = follow_policy(graph, s, {2, 4});
  CHECK(wall.status == RouteStatus::StartBlocked);
  CHECK(wall.reason.find("obstacle") != std::string::npos);
  const Route pillar = follow_policy(graph, s, {0, 0});
  CHECK(pillar.status == RouteStatus::StartBlocked);
  CHECK(pillar.reason.find("no allowed move") != std::string::npos);

  const Solution at_pillar = solve(graph, {0, 0}, CostWeights{0.0, 1.0});
  const Route to_pillar = follow_policy(graph, at_pillar, {3, 2});
  CHECK(to_pillar.status == RouteStatus::GoalBlocked);
  CHECK(to_pillar.reason.find("goal (0, 0)") != std::string::npos);

  CHECK_THROWS_AS(solve(graph, {2, 4}, CostWeights{0.0, 1.0}), std::invalid_argument);  // goal on obstacle
  CHECK_THROWS_AS(solve(graph, {5, 0}, CostWeights{0.0, 1.0}), std::invalid_argument);  // off grid
  CHECK_THROWS_AS(follow_policy(graph, s, {0, 9}), std::invalid_argument);
  const Route home = follow_policy(graph, s, {2, 7});
  CHECK(home.reachable());
  CHECK(home.cells.size() == 1);
  CHECK(home.length_m == 0.0);
}

TEST_CASE("weight rules") {
  TerrainGrid g = testing::random_grid(30, 30, 2.0, 2.0, 0.1, 0.0, 3);
  const GridGraph graph(g, kDrySlopeLimit);
  const EdgeStats& st = graph.edge_stats();
  const CostWeights paper = resolve_weights(graph, {WeightRule::Paper, {}});
  CHECK(paper.alpha_m * st.mean_slope + paper.alpha_d * st.mean_length == doctest::Approx(1.0));
  CHECK(paper.alpha_m + paper.alpha_d == doctest::Approx(1.0));
  CHECK(paper.alpha_m > 0);
  const CostWeights bal = resolve_weights(graph, {WeightRule::Balanced, {}});
  CHECK(bal.alpha_m * st.mean_slope == doctest::Approx(0.5));
  CHECK(bal.alpha_d * st.mean_length == doctest::Approx(0.5));
  CHECK(resolve_weights(graph, {WeightRule::Explicit, {0.25, 2.0}}).alpha_d == 2.0);
  CHECK_THROWS_AS(resolve_weights(graph, {WeightRule::Explicit, {-1.0, 1.0}}), std::invalid_argument);
  CHECK_THROWS_AS(resolve_weights(graph, {WeightRule::Explicit, {1.0, 0.0}}), std::invalid_argument);

  // 0.5 m cells: the mean move is under 1 m and the paper's rule turns negative
  g.dx = g.dy = 0.5;
  const GridGraph fine(g, kDrySlopeLimit);
  try {
    resolve_weights(fine, {WeightRule::Paper, {}});
    FAIL("expected offroad::Error");
  } catch (const Error& e) {
    const std::string m = e.what();
    CHECK(m.find("alpha_m = -") != std::string::npos);
    CHECK(m.find("balanced") != std::string::npos);
  }
  CHECK(resolve_weights(fine, {WeightRule::Balanced, {}}).alpha_m > 0);
}

TEST_CASE("wet values are never below dry values under the same weights") {
  const auto g = testing::random_grid(60, 60, 2.0, 2.0, 0.1, 0.05, 11);
  TerrainGrid grid = g;
  grid.obstacles(30, 30) = 0;
  const GridGraph dry(grid, kDrySlopeLimit), wet(grid, kWetSlopeLimit);
  const CostWeights w{0.5, 0.5};
  const Solution sd = solve(dry, {30, 30}, w), sw = solve(wet, {30, 30}, w);
  for (Index i = 0; i < grid.size(); ++i) CHECK(sw.values.data()[i] >= sd.values.data()[i]);
  CHECK((sw.values.array() == kInf).count() > (sd.values.array() == kInf).count());
}

TEST_CASE("a grid large enough for the two-thread closing pass") {
  // >= 2^18 cells: the closing Bellman pass splits the rows between two threads.
  auto g = testing::random_grid(520, 530, 2.0, 1.5, 0.1, 0.05, 77);
  const Cell goal{260, 100};
  g.obstacles(goal.row, goal.col) = 0;
  const GridGraph graph(g, kWetSlopeLimit);
  const CostWeights w = resolve_weights(graph, {WeightRule::Balanced, {}});
  const Solution vi = solve(graph, goal, w, Method::ValueIteration);
  const Solution dj = solve(graph, goal, w, Method::Dijkstra);
  CHECK(vi.full_passes == 1);
  std::vector<double> dv(dj.values.data(), dj.values.data() + dj.values.size());
  CHECK(same_values(vi.values, dv, 1e-12));
  CHECK((vi.values.array() < kInf).count() > g.size() / 10);
  CHECK(vi.policy(goal.row, goal.col) == kStay);
  // every reachable cell's policy leads one step down the value function
  Index checked = 0;
  for (Index i = 0; i < g.size(); ++i) {
    const std::uint8_t a = vi.policy.data()[i];
    if (a < 1 || a > 8) continue;
    CHECK(vi.values.data()[i + graph.offset(a)] < vi.values.data()[i]);
    ++checked;
  }
  CHECK(checked > g.size() / 10);
}

TEST_CASE("several goals: the cost to the nearest, by both solvers, and the goal each cell's policy reaches") {
  auto g = testing::random_grid(70, 90, 2.0, 1.5, 0.1, 0.05, 91);
  const std::vector<Cell> goals{{5, 5}, {60, 80}, {35, 45}, {35, 45}};
  for (const Cell& c : goals) g.obstacles(c.row, c.col) = 0;
  const GridGraph graph(g, kWetSlopeLimit);
  const CostWeights w{0.5, 0.5};
  const Solution vi = solve(graph, goals, w, Method::ValueIteration);
  const Solution dj = solve(graph, goals, w, Method::Dijkstra);
  CHECK((vi.values.array() == dj.values.array()).all());
  CHECK((vi.policy.array() == dj.policy.array()).all());
  CHECK(vi.goals.size() == 4);
  CHECK(vi.goal == goals.front());
  // the minimum over single-goal solves, bit for bit
  RowMatrixXd best = RowMatrixXd::Constant(g.rows(), g.cols(), kInf);
  std::vector<RowMatrixXd> single;
  for (std::size_t k = 0; k < 3; ++k) {
    single.push_back(solve(graph, goals[k], w).values);
    best = best.cwiseMin(single.back());
  }
  CHECK((best.array() == vi.values.array()).all());
  const auto near = nearest_goal(vi, graph);
  Index reached = 0;
  for (Index i = 0; i < graph.size(); ++i) {
    const std::int32_t k = near.data()[i];
    if (!(vi.values.data()[i] < kInf)) {
      CHECK(k == -1);
      continue;
    }
    REQUIRE(k >= 0);
    REQUIRE(k <= 2);  // the repeated goal keeps its first index, 2
    CHECK(single[static_cast<std::size_t>(k)].data()[i] == vi.values.data()[i]);
    ++reached;
  }
  CHECK(reached > graph.size() / 2);
  const Route r = follow_policy(graph, vi, Cell{30, 60});
  REQUIRE(r.reachable());
  CHECK(r.cells.back() == goals[static_cast<std::size_t>(near(30, 60))]);
  CHECK_THROWS_AS(solve(graph, std::vector<Cell>{}, w), std::invalid_argument);
}
