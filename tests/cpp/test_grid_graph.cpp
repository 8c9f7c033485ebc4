#include "offroad/grid_graph.hpp"

#include "test_helpers.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>

using namespace offroad;

TEST_CASE("paper slope limits") {
  CHECK(kDrySlopeLimit == doctest::Approx(0.12100).epsilon(1e-4));
  CHECK(kWetSlopeLimit == doctest::Approx(0.04838).epsilon(1e-3));
  CHECK(std::atan(kDrySlopeLimit) * 180 / M_PI == doctest::Approx(6.90));
  CHECK(std::atan(kWetSlopeLimit) * 180 / M_PI == doctest::Approx(2.77));
}

TEST_CASE("moves are allowed by slope, obstacles and the grid edge, symmetrically") {
  TerrainGrid g;
  g.elevation = RowMatrixXd::Zero(3, 3);
  g.dx = g.dy = 10.0;
  g.elevation(1, 2) = 1.0;  // 0.1 over 10 m east of the centre
  g.obstacles = RowMatrixXu8::Zero(3, 3);
  g.obstacles(0, 0) = 7;
  const GridGraph lo(g, 0.05), hi(g, 0.2);
  const Index centre = g.index({1, 1});
  CHECK_FALSE(lo.allowed(centre, kEast));
  CHECK(hi.allowed(centre, kEast));
  CHECK_FALSE(hi.allowed(centre, kNorthWest));  // obstacle
  CHECK(hi.allowed(centre, kNorth));
  CHECK(hi.moves(g.index({0, 0})) == 0);
  CHECK(hi.slope(centre, kEast) == doctest::Approx(0.1));
  // corner cell (2, 2): only W, NW, N exist
  CHECK(hi.moves(g.index({2, 2})) == ((1u << (kWest - 1)) | (1u << (kNorthWest - 1)) | (1u << (kNorth - 1))));

  const auto grid = testing::random_grid(20, 30, 2.0, 3.0, 0.3, 0.1, 1);
  const GridGraph rg(grid, kDrySlopeLimit);
  for (Index i = 0; i < grid.size(); ++i)
    for (int a = 1; a <= 8; ++a)
      if (rg.allowed(i, a)) {
        const int back = (a + 3) % 8 + 1;  // opposite action
        CHECK(rg.allowed(i + rg.offset(a), back));
        CHECK(rg.slope(i, a) <= kDrySlopeLimit);
      }
}

TEST_CASE("edge statistics are the paper's averages over allowed moves") {
  TerrainGrid g;
  g.elevation = RowMatrixXd::Zero(1, 3);
  g.elevation(0, 2) = 0.5;
  g.dx = 2.0;
  const GridGraph graph(g, 1.0);
  // moves 0<->1 (slope 0) and 1<->2 (slope 0.25), each both ways
  CHECK(graph.edge_stats().count == 4);
  CHECK(graph.edge_stats().mean_slope == doctest::Approx(0.125));
  CHECK(graph.edge_stats().mean_length == doctest::Approx(2.0));
}

TEST_CASE("a bad slope limit is refused") {
  TerrainGrid g;
  g.elevation = RowMatrixXd::Zero(2, 2);
  CHECK_THROWS_AS(GridGraph(g, -0.1), std::invalid_argument);
  CHECK_THROWS_AS(GridGraph(g, std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
  CHECK_NOTHROW(GridGraph(g, std::numeric_limits<double>::infinity()));
}
