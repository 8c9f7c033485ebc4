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

TEST_CASE("the metric frame: (0, 0) at the south-west cell centre, y = (rows - 1 - row) dy exactly") {
  const Index rows = 7, cols = 5;
  const double dx = 0.3, dy = 0.1;  // sizes whose multiples round: the arithmetic must be the one below
  const GridFrame f = GridFrame::metric(rows, cols, dx, dy);
  CHECK(f.x0() == 0.0);
  CHECK(f.y0() == static_cast<double>(rows - 1) * dy);
  CHECK(f.x_min() == 0.0);
  CHECK(f.y_min() == 0.0);
  CHECK(f.x_max() == static_cast<double>(cols - 1) * dx);
  CHECK(f.y_max() == static_cast<double>(rows - 1) * dy);
  // corners
  CHECK(f.centre({rows - 1, 0}) == Eigen::Vector2d(0.0, 0.0));
  CHECK(f.centre({0, 0}) == Eigen::Vector2d(0.0, f.y_max()));
  CHECK(f.centre({0, cols - 1}) == Eigen::Vector2d(f.x_max(), f.y_max()));
  CHECK(f.centre({rows - 1, cols - 1}) == Eigen::Vector2d(f.x_max(), 0.0));
  bool differs_from_map_form = false;
  for (Index r = 0; r < rows; ++r)
    for (Index c = 0; c < cols; ++c) {
      CAPTURE(r);
      CAPTURE(c);
      const Eigen::Vector2d p = f.centre({r, c});
      CHECK(p.x() == static_cast<double>(c) * dx);
      CHECK(p.y() == static_cast<double>(rows - 1 - r) * dy);
      differs_from_map_form = differs_from_map_form || p.y() != f.y0() - static_cast<double>(r) * dy;
      Cell back{-1, -1};
      REQUIRE(f.nearest_cell(p.x(), p.y(), back));
      CHECK(back == Cell{r, c});
      CHECK(f.u(p.x()) == doctest::Approx(static_cast<double>(c)).epsilon(1e-12));
      CHECK(f.w(p.y()) == doctest::Approx(static_cast<double>(rows - 1 - r)).epsilon(1e-12));
      CHECK(f.v_by_reciprocal(p.y()) == doctest::Approx(static_cast<double>(r)).epsilon(1e-12));
      CHECK(f.u_by_reciprocal(p.x()) == doctest::Approx(static_cast<double>(c)).epsilon(1e-12));
    }
  CHECK(differs_from_map_form);  // y0 - row * dy would not do
  // TerrainGrid's metric frame is this one
  TerrainGrid g;
  g.elevation = RowMatrixXd::Zero(rows, cols);
  g.dx = dx;
  g.dy = dy;
  CHECK(g.metric_frame().y0() == f.y0());
  CHECK(g.metric_frame().x_max() == f.x_max());
}

TEST_CASE("a map frame: (x0, y0) at the north-west cell centre, rows run south") {
  const double x0 = 512345.5, y0 = 4101234.25, dx = 2.0, dy = 3.0;
  const GridFrame f = GridFrame::map(4, 6, dx, dy, x0, y0);
  CHECK(f.rows() == 4);
  CHECK(f.cols() == 6);
  CHECK(f.centre({0, 0}) == Eigen::Vector2d(x0, y0));
  CHECK(f.centre({3, 5}) == Eigen::Vector2d(x0 + 10.0, y0 - 9.0));
  CHECK(f.centre({1, 2}) == Eigen::Vector2d(x0 + 4.0, y0 - 3.0));
  CHECK(f.x_min() == x0);
  CHECK(f.x_max() == x0 + 10.0);
  CHECK(f.y_min() == y0 - 9.0);
  CHECK(f.y_max() == y0);
  CHECK(f.u(x0 + 5.0) == 2.5);
  CHECK(f.w(y0 - 9.0) == 0.0);
  CHECK(f.w(y0) == 3.0);
  CHECK(f.v_by_reciprocal(y0 - 4.5) == 1.5);
  CHECK(f.row_from_south(0) == 3);
  CHECK(f.row_from_south(f.row_from_south(1)) == 1);
  TerrainGrid g;
  g.elevation = RowMatrixXd::Zero(4, 6);
  g.dx = dx;
  g.dy = dy;
  CHECK(g.frame(x0, y0).centre({3, 5}) == f.centre({3, 5}));
}

TEST_CASE("nearest cell and extent: half a cell around each centre, west and south edges included") {
  const GridFrame f = GridFrame::map(3, 4, 1.0, 2.0, 10.0, 20.0);  // centres x 10..13, y 20..16
  Cell c{-1, -1};
  CHECK(f.nearest_cell(10.0, 20.0, c));
  CHECK(c == Cell{0, 0});
  CHECK(f.nearest_cell(10.49, 19.1, c));
  CHECK(c == Cell{0, 0});
  CHECK(f.nearest_cell(10.5, 20.0, c));  // the east edge belongs to the next column
  CHECK(c == Cell{0, 1});
  CHECK(f.nearest_cell(10.0, 21.0, c) == false);  // the north edge of the north row: off the grid
  CHECK(f.nearest_cell(10.0, 20.99, c));
  CHECK(c == Cell{0, 0});
  CHECK(f.nearest_cell(9.5, 15.0, c));  // the west and south edges belong to the grid
  CHECK(c == Cell{2, 0});
  CHECK(f.nearest_cell(13.49, 15.0, c));
  CHECK(c == Cell{2, 3});
  CHECK_FALSE(f.nearest_cell(13.5, 16.0, c));
  CHECK_FALSE(f.nearest_cell(9.49, 16.0, c));
  CHECK_FALSE(f.nearest_cell(10.0, 14.99, c));
  CHECK_FALSE(f.nearest_cell(std::numeric_limits<double>::quiet_NaN(), 16.0, c));
  CHECK_FALSE(f.nearest_cell(1e300, 16.0, c));
  // the extent is the rectangle of the centres, edges included
  CHECK(f.inside(10.0, 16.0));
  CHECK(f.inside(13.0, 20.0));
  CHECK_FALSE(f.inside(std::nextafter(10.0, 0.0), 18.0));
  CHECK_FALSE(f.inside(11.0, std::nextafter(20.0, 30.0)));
  CHECK_FALSE(f.inside(11.0, std::numeric_limits<double>::quiet_NaN()));
}

TEST_CASE("a TerrainView reads the arrays in place, strided rows included, and validates like a grid") {
  TerrainGrid g;
  g.elevation = RowMatrixXd::Zero(3, 4);
  g.elevation(1, 2) = 5.0;
  g.obstacles = RowMatrixXu8::Zero(3, 4);
  g.obstacles(2, 3) = 1;
  const TerrainView v = g;
  CHECK(v.elevation_map().data() == g.elevation.data());  // no copy
  CHECK(v.obstacle_map().data() == g.obstacles.data());
  CHECK(v.rows() == 3);
  CHECK(v.cols() == 4);
  CHECK(v.elevation(1, 2) == 5.0);
  CHECK(v.is_free(1, 2));
  CHECK_FALSE(v.is_free(2, 3));
  CHECK(v.contains({2, 3}));
  CHECK_FALSE(v.contains({3, 0}));
  const TerrainView bare(TerrainView::Elevation(g.elevation.data(), 3, 4, Eigen::OuterStride<>(4)), 1.0, 1.0);
  CHECK(bare.obstacle_map().size() == 0);
  CHECK(bare.is_free(2, 3));

  // a 2 x 3 window of a 4 x 5 array: rows 5 apart in memory
  RowMatrixXd big = RowMatrixXd::Zero(4, 5);
  big(2, 3) = std::numeric_limits<double>::quiet_NaN();
  const TerrainView window(TerrainView::Elevation(&big(1, 1), 2, 3, Eigen::OuterStride<>(5)), 2.0, 2.0);
  CHECK(window.elevation(1, 2) != window.elevation(1, 2));  // big(2, 3), NaN
  CHECK_FALSE(window.is_free(1, 2));
  CHECK_THROWS_WITH_AS(validate(window), doctest::Contains("at cell (1, 2)"), std::invalid_argument);
  const TerrainView bad_dx(TerrainView::Elevation(big.data(), 4, 5, Eigen::OuterStride<>(5)), -1.0, 2.0);
  CHECK_THROWS_WITH_AS(validate(bad_dx), doctest::Contains("got -1"), std::invalid_argument);
}
