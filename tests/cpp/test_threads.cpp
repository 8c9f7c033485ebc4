#include "offroad/threads.hpp"

#include "offroad/route_planner.hpp"
#include "test_helpers.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <thread>

using namespace offroad;

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Restores the environment's default when a test case ends, however it ends.
struct DefaultThreadsAfter {
  ~DefaultThreadsAfter() { set_max_threads(0); }
};

}  // namespace

TEST_CASE("max_threads is at least one and never more than the hardware's") {
  DefaultThreadsAfter restore;
  const int hw = std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  CHECK(max_threads() >= 1);
  CHECK(max_threads() <= hw);
  set_max_threads(1);
  CHECK(max_threads() == 1);
  set_max_threads(1000000);
  CHECK(max_threads() == hw);
  set_max_threads(0);
  const int fallback = max_threads();
  CHECK(fallback >= 1);
  CHECK_THROWS_AS(set_max_threads(-1), std::invalid_argument);
  CHECK(max_threads() == fallback);  // a refused value changes nothing
}

TEST_CASE("one thread and two give the same values and policy, bit for bit, on a grid that splits") {
  DefaultThreadsAfter restore;
  // >= 2^18 cells: with two threads allowed, the tile sweeps, the closing pass and the edge statistics split.
  auto g = testing::random_grid(520, 530, 2.0, 1.5, 0.1, 0.05, 78);
  const Cell goal{100, 400};
  g.obstacles(goal.row, goal.col) = 0;
  set_max_threads(1);
  const GridGraph one_graph(g, kWetSlopeLimit);
  const CostWeights w1 = resolve_weights(one_graph, {WeightRule::Paper, {}});
  const Solution one = solve(one_graph, goal, w1, Method::ValueIteration);
  set_max_threads(2);
  const GridGraph two_graph(g, kWetSlopeLimit);
  const CostWeights w2 = resolve_weights(two_graph, {WeightRule::Paper, {}});
  const Solution two = solve(two_graph, goal, w2, Method::ValueIteration);
  CHECK(w1.alpha_m == w2.alpha_m);
  CHECK(w1.alpha_d == w2.alpha_d);
  CHECK((one.values.array() == two.values.array()).all());
  CHECK((one.policy.array() == two.policy.array()).all());
  CHECK((one.values.array() < kInf).count() > g.size() / 10);
}
