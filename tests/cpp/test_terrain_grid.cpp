#include "offroad/terrain_grid.hpp"

#include <doctest/doctest.h>

#include <limits>
#include <stdexcept>
#include <string>

using namespace offroad;

namespace {
std::string message_of(const TerrainGrid& g) {
  try {
    validate(g);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("validate names the field and the value") {
  TerrainGrid g;
  CHECK(message_of(g).find("at least one row") != std::string::npos);

  g.elevation = RowMatrixXd::Zero(3, 4);
  CHECK(message_of(g).empty());

  g.dx = -2.0;
  CHECK(message_of(g).find("dx") != std::string::npos);
  CHECK(message_of(g).find("got -2") != std::string::npos);
  g.dx = 1.0;
  g.dy = 0.0;
  CHECK(message_of(g).find("dy") != std::string::npos);
  g.dy = std::numeric_limits<double>::infinity();
  CHECK(message_of(g).find("dy") != std::string::npos);
  g.dy = 1.0;

  g.elevation(1, 2) = std::numeric_limits<double>::quiet_NaN();
  const std::string m = message_of(g);
  CHECK(m.find("(1, 2)") != std::string::npos);
  CHECK(m.find("nan") != std::string::npos);

  g.obstacles = RowMatrixXu8::Zero(3, 4);
  g.obstacles(1, 2) = 1;  // masked NaN is fine
  CHECK(message_of(g).empty());
  CHECK_FALSE(g.is_free(g.index({1, 2})));
  CHECK(g.is_free(g.index({1, 1})));

  g.obstacles = RowMatrixXu8::Zero(4, 3);
  CHECK(message_of(g).find("shape") != std::string::npos);
}

TEST_CASE("cells off the grid are refused with the bounds") {
  TerrainGrid g;
  g.elevation = RowMatrixXd::Zero(5, 7);
  CHECK_NOTHROW(validate_cell(g, {4, 6}, "start"));
  CHECK_THROWS_WITH_AS(validate_cell(g, {5, 0}, "start"), "start (5, 0) is off the grid: rows 0..4, cols 0..6",
                       std::invalid_argument);
  CHECK_THROWS_AS(validate_cell(g, {0, -1}, "goal"), std::invalid_argument);
}

TEST_CASE("move lengths use both cell sizes") {
  TerrainGrid g;
  g.elevation = RowMatrixXd::Zero(2, 2);
  g.dx = 3.0;
  g.dy = 4.0;
  CHECK(g.move_length(kEast) == 3.0);
  CHECK(g.move_length(kWest) == 3.0);
  CHECK(g.move_length(kNorth) == 4.0);
  CHECK(g.move_length(kSouth) == 4.0);
  for (int a : {kNorthEast, kNorthWest, kSouthWest, kSouthEast}) CHECK(g.move_length(a) == 5.0);
}
