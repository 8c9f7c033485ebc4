// Incremental repair of the value function (Replanner, repair) against full
// solves on the changed graph, and the graph's mutable cells.

#include "offroad/replanner.hpp"

#include "offroad/errors.hpp"
#include "test_helpers.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

using namespace offroad;

namespace {

// Bit-for-bit equality of two value arrays and of two policies.
bool same_bits(const RowMatrixXd& a, const RowMatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0;
}
bool same_policy(const RowMatrixXu8& a, const RowMatrixXu8& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() && (a.array() == b.array()).all();
}

// The reference: a fresh graph of the current obstacles, solved with the kept weights.
Solution fresh_solve(const TerrainGrid& grid, const RowMatrixXu8& obstacles, double limit, const Replanner& rp,
                     Method method = Method::ValueIteration) {
  const GridGraph g(grid.elevation, grid.dx, grid.dy, obstacles, limit);
  return solve(g, rp.goal(), rp.weights(), method);
}

// Cells on the optimal route from `start` (the policy tree's branch), and random others.
std::vector<Cell> route_cells(const Replanner& rp, const Cell& start) {
  const Route r = rp.route(start);
  return r.cells;
}

}  // namespace

TEST_CASE("set_cell changes the moves as a rebuilt graph would, and flags the edge statistics") {
  auto g = testing::random_grid(20, 30, 2.0, 1.5, 0.1, 0.1, 5);
  GridGraph graph(g, kDrySlopeLimit);
  CHECK(graph.edge_stats_current());
  const Index i = g.index({7, 11});
  g.obstacles(7, 11) = 3;
  graph.set_cell(i, 3, g.elevation(7, 11));
  CHECK_FALSE(graph.edge_stats_current());
  CHECK(graph.obstacle(i) == 3);
  CHECK_FALSE(graph.is_free(i));
  g.obstacles(2, 2) = 0;
  graph.set_cell(g.index({2, 2}), 0, g.elevation(2, 2));
  const GridGraph rebuilt(g, kDrySlopeLimit);
  for (Index k = 0; k < g.size(); ++k) {
    CHECK(graph.moves(k) == rebuilt.moves(k));
    CHECK(graph.is_free(k) == rebuilt.is_free(k));
  }
  CHECK_THROWS_AS(resolve_weights(graph, {WeightRule::Paper, {}}), Error);
  CHECK(resolve_weights(graph, {WeightRule::Explicit, {0.2, 0.8}}).alpha_m == 0.2);
  graph.recompute_edge_stats();
  CHECK(graph.edge_stats_current());
  CHECK(graph.edge_stats().count == rebuilt.edge_stats().count);
  CHECK(graph.edge_stats().mean_slope == rebuilt.edge_stats().mean_slope);
  CHECK(graph.edge_stats().mean_length == rebuilt.edge_stats().mean_length);
  CHECK_THROWS_AS(graph.set_cell(-1, 1, 0.0), std::invalid_argument);
  CHECK_THROWS_AS(graph.set_cell(i, 0, std::nan("")), std::invalid_argument);
}

TEST_CASE("repair equals a full solve bit for bit: random cells blocked and freed, on and off the policy tree") {
  std::mt19937 rng(12345);
  for (unsigned seed = 1; seed <= 12; ++seed) {
    // no slope limit (seed 3, 6, ...): a move can cost without bound, and the
    // repair's propagation uses a heap instead of buckets
    const double limit = seed % 3 == 0 ? std::numeric_limits<double>::infinity() : seed % 2 ? kDrySlopeLimit : kWetSlopeLimit;
    auto g = testing::random_grid(30 + 3 * seed, 50 - seed, seed % 3 ? 2.0 : 1.3, 1.7, 0.09, 0.1, seed);
    const Cell goal{g.rows() / 2, g.cols() / 3};
    g.obstacles(goal.row, goal.col) = 0;
    const Method method = seed % 4 == 0 ? Method::Dijkstra : Method::ValueIteration;
    Replanner rp(g, limit, goal, {WeightRule::Balanced, {}}, method, RepairOptions{1.0});
    RowMatrixXu8 obstacles = g.obstacles;
    std::uniform_int_distribution<Index> row(0, g.rows() - 1), col(0, g.cols() - 1);
    for (int round = 0; round < 6; ++round) {
      std::vector<Cell> cells;
      std::vector<std::uint8_t> codes;
      // a stretch of the optimal route from a random start (on the tree) ...
      const auto on_route = route_cells(rp, {row(rng), col(rng)});
      for (std::size_t k = 1; k + 1 < on_route.size() && k < 6; ++k) cells.push_back(on_route[k]), codes.push_back(5);
      // ... random cells blocked and freed (off the tree, or anywhere)
      for (int k = 0; k < 8; ++k) {
        const Cell c{row(rng), col(rng)};
        cells.push_back(c);
        codes.push_back(rng() % 3 == 0 ? 0 : 2);
      }
      for (std::size_t k = 0; k < cells.size(); ++k)
        if (cells[k] == goal) codes[k] = 0;  // keep the goal free here (a blocked goal is tested below)
      const RepairStats st = rp.update(cells, codes);
      for (std::size_t k = 0; k < cells.size(); ++k) obstacles(cells[k].row, cells[k].col) = codes[k];
      const Solution ref = fresh_solve(g, obstacles, limit, rp);
      CAPTURE(seed);
      CAPTURE(round);
      CHECK(st.mode != RepairMode::FullSolve);
      CHECK(same_bits(rp.solution().values, ref.values));
      CHECK(same_policy(rp.solution().policy, ref.policy));
      // and the other solver agrees too
      CHECK(same_bits(ref.values, fresh_solve(g, obstacles, limit, rp, Method::Dijkstra).values));
      for (Index k = 0; k < g.size(); ++k) CHECK(rp.graph().obstacle(k) == obstacles.data()[k]);
    }
  }
}

TEST_CASE("a wall across the route: the subtree behind it is reset and repaired and the route detours") {
  TerrainGrid g;
  g.elevation = RowMatrixXd::Constant(40, 40, 10.0);
  g.dx = g.dy = 1.0;
  g.obstacles = RowMatrixXu8::Zero(40, 40);
  Replanner rp(g, kDrySlopeLimit, {5, 20}, {WeightRule::Explicit, {0.0, 1.0}}, Method::ValueIteration,
               RepairOptions{1.0});
  const Route before = rp.route({35, 20});
  CHECK(before.length_m == doctest::Approx(30.0));
  std::vector<Cell> wall;
  for (Index c = 10; c <= 30; ++c) wall.push_back({20, c});
  const RepairStats st = rp.update(wall, std::vector<std::uint8_t>(wall.size(), 8));
  CHECK(st.mode == RepairMode::Incremental);
  CHECK(st.blocked == 21);
  CHECK(st.freed == 0);
  CHECK(st.reset > 21);
  CHECK(st.values_changed > 0);
  CHECK(st.values_changed <= st.reset);
  const Route after = rp.route({35, 20});
  CHECK(after.reachable());
  CHECK(after.length_m > before.length_m);
  for (const Cell& c : after.cells) CHECK(rp.obstacle(c) == 0);
  RowMatrixXu8 obstacles = g.obstacles;
  for (const Cell& c : wall) obstacles(c.row, c.col) = 8;
  CHECK(same_bits(rp.solution().values, fresh_solve(g, obstacles, kDrySlopeLimit, rp).values));
  // opening the wall again gives back the first solution exactly
  const RepairStats open = rp.update(wall, std::vector<std::uint8_t>(wall.size(), 0));
  CHECK(open.mode == RepairMode::Incremental);
  CHECK(open.freed == 21);
  CHECK(same_bits(rp.solution().values, fresh_solve(g, g.obstacles, kDrySlopeLimit, rp).values));
  CHECK(rp.route({35, 20}).length_m == doctest::Approx(30.0));
}

TEST_CASE("a blocked goal: nothing reaches it, and freeing it solves again") {
  auto g = testing::random_grid(25, 25, 2.0, 2.0, 0.05, 0.0, 9);
  Replanner rp(g, kDrySlopeLimit, {12, 12}, {WeightRule::Paper, {}});
  const CostWeights w = rp.weights();
  RepairStats st = rp.update({{12, 12}}, {1});
  CHECK(st.mode == RepairMode::FullSolve);
  CHECK(st.reason.find("goal (12, 12) is blocked") != std::string::npos);
  CHECK((rp.solution().values.array() == std::numeric_limits<double>::infinity()).all());
  CHECK((rp.solution().policy.array() == 0).all());
  const Route r = rp.route({0, 0});
  CHECK_FALSE(r.reachable());
  CHECK(r.status == RouteStatus::GoalBlocked);
  CHECK(r.reason.find("goal (12, 12) is on an obstacle") != std::string::npos);
  // more cells while the goal is blocked: still nothing
  st = rp.update({{3, 3}}, {1});
  CHECK((rp.solution().values.array() == std::numeric_limits<double>::infinity()).all());
  st = rp.update({{12, 12}, {3, 3}}, {0, 0});
  CHECK(st.mode == RepairMode::FullSolve);
  CHECK(st.reason.find("was blocked before") != std::string::npos);
  CHECK(rp.weights().alpha_m == w.alpha_m);  // the weights are kept
  CHECK(same_bits(rp.solution().values, fresh_solve(g, g.obstacles, kDrySlopeLimit, rp).values));
}

TEST_CASE("the fall-back to a full solve and its reasons, and unchanged states do nothing") {
  auto g = testing::random_grid(30, 30, 2.0, 2.0, 0.05, 0.0, 4);
  Replanner rp(g, kDrySlopeLimit, {15, 15}, {WeightRule::Balanced, {}}, Method::ValueIteration, RepairOptions{0.01});
  // blocking the goal's neighbours cuts the optimal routes of nearly every cell
  std::vector<Cell> ring{{14, 14}, {14, 15}, {14, 16}, {15, 14}, {15, 16}, {16, 14}, {16, 15}};
  RepairStats st = rp.update(ring, std::vector<std::uint8_t>(ring.size(), 2));
  CHECK(st.mode == RepairMode::FullSolve);
  CHECK(st.reason.find("optimal routes of more than") != std::string::npos);
  RowMatrixXu8 obstacles = g.obstacles;
  for (const Cell& c : ring) obstacles(c.row, c.col) = 2;
  CHECK(same_bits(rp.solution().values, fresh_solve(g, obstacles, kDrySlopeLimit, rp).values));
  // freeing one of them lowers most of the grid: the propagation gives way
  st = rp.update({{14, 15}}, {0});
  CHECK(st.mode == RepairMode::FullSolve);
  CHECK(st.reason.find("settled more than") != std::string::npos);
  obstacles(14, 15) = 0;
  CHECK(same_bits(rp.solution().values, fresh_solve(g, obstacles, kDrySlopeLimit, rp).values));
  // a new code on a cell that stays blocked is no change
  st = rp.update({{14, 14}}, {7});
  CHECK(st.mode == RepairMode::Unchanged);
  CHECK(rp.obstacle({14, 14}) == 7);
  // a cell blocked and freed in one update is no change either
  st = rp.update({{3, 3}, {3, 3}}, {1, 0});
  CHECK(st.mode == RepairMode::Unchanged);
  rp.set_options(RepairOptions{0.0});
  st = rp.update({{3, 3}}, {1});
  CHECK(st.mode == RepairMode::FullSolve);
  CHECK(st.reason.find("max_fraction is 0") != std::string::npos);
  CHECK_THROWS_AS(rp.set_options(RepairOptions{1.5}), std::invalid_argument);
  CHECK(rp.solve_again().mode == RepairMode::FullSolve);
}

TEST_CASE("bad updates change nothing") {
  TerrainGrid g;
  g.elevation = RowMatrixXd::Constant(6, 6, 1.0);
  g.elevation(0, 0) = std::nan("");
  g.obstacles = RowMatrixXu8::Zero(6, 6);
  g.obstacles(0, 0) = 1;
  Replanner rp(g, kDrySlopeLimit, {3, 3}, {WeightRule::Explicit, {0.0, 1.0}});
  const RowMatrixXd before = rp.solution().values;
  CHECK_THROWS_AS(rp.update({{1, 1}}, {1, 2}), std::invalid_argument);
  CHECK_THROWS_AS(rp.update({{1, 1}, {6, 0}}, {1, 1}), std::invalid_argument);
  CHECK_THROWS_AS(rp.update({{1, 1}, {0, 0}}, {1, 0}), std::invalid_argument);  // no elevation to free it at
  CHECK(rp.obstacle({1, 1}) == 0);
  CHECK(same_bits(rp.solution().values, before));
  CHECK_THROWS_AS(rp.obstacle({-1, 0}), std::invalid_argument);
  CHECK_THROWS_AS(Replanner(g, kDrySlopeLimit, {0, 0}), std::invalid_argument);  // goal on an obstacle
}

TEST_CASE("repair on its own: a solution and the changed graph") {
  auto g = testing::random_grid(40, 40, 2.0, 2.0, 0.08, 0.05, 21);
  g.obstacles(20, 20) = 0;
  GridGraph graph(g, kDrySlopeLimit);
  Solution s = solve(graph, {20, 20}, CostWeights{0.3, 0.7});
  std::vector<Index> changed;
  for (Index c = 5; c < 15; ++c) {
    const Index i = g.index({30, c});
    graph.set_cell(i, g.obstacles(30, c) ? 0 : 4, g.elevation(30, c));
    g.obstacles(30, c) = g.obstacles(30, c) ? 0 : 4;
    changed.push_back(i);
  }
  const RepairStats st = repair(graph, s, changed, RepairOptions{1.0});
  CHECK(st.mode == RepairMode::Incremental);
  const GridGraph rebuilt(g, kDrySlopeLimit);
  const Solution ref = solve(rebuilt, {20, 20}, CostWeights{0.3, 0.7});
  CHECK(same_bits(s.values, ref.values));
  CHECK(same_policy(s.policy, ref.policy));
  CHECK(repair(graph, s, {}).mode == RepairMode::Unchanged);
  CHECK_THROWS_AS(repair(graph, s, {-3}), std::invalid_argument);
  CHECK_THROWS_AS(repair(graph, s, {0}, RepairOptions{-0.1}), std::invalid_argument);
}

TEST_CASE("a grid large enough for the two-thread solves: repairs near and far from the goal") {
  auto g = testing::random_grid(520, 530, 2.0, 2.0, 0.1, 0.02, 8);
  const Cell goal{260, 265};
  g.obstacles(goal.row, goal.col) = 0;
  Replanner rp(g, kDrySlopeLimit, goal, {WeightRule::Paper, {}});
  RowMatrixXu8 obstacles = g.obstacles;
  std::vector<Cell> wall;
  for (Index c = 40; c < 140; ++c) wall.push_back({60, c});  // far from the goal: a small subtree
  RepairStats st = rp.update(wall, std::vector<std::uint8_t>(wall.size(), 8));
  for (const Cell& c : wall) obstacles(c.row, c.col) = 8;
  CHECK(st.mode == RepairMode::Incremental);
  CHECK(st.reset < g.size() / 10);
  CHECK(same_bits(rp.solution().values, fresh_solve(g, obstacles, kDrySlopeLimit, rp).values));
  std::vector<Cell> near;
  for (Index c = 255; c < 275; ++c) near.push_back({255, c});  // near the goal: most routes pass here
  st = rp.update(near, std::vector<std::uint8_t>(near.size(), 8));
  for (const Cell& c : near) obstacles(c.row, c.col) = 8;
  CHECK(st.mode == RepairMode::FullSolve);
  CHECK(same_bits(rp.solution().values, fresh_solve(g, obstacles, kDrySlopeLimit, rp).values));
}
