// Plans a route and evaluates a surface with the installed library: proves
// headers, library and CMake package work together outside the source tree.
#include <offroad/offroad.hpp>

#include <cmath>
#include <cstdio>

int main() {
  offroad::TerrainGrid grid;
  grid.elevation = offroad::RowMatrixXd::Zero(20, 30);
  grid.dx = grid.dy = 2.0;
  for (offroad::Index c = 0; c < 30; ++c) grid.elevation.col(c).setConstant(0.1 * c);  // 5 % grade east
  const offroad::GridGraph graph(grid, offroad::kDrySlopeLimit);
  const offroad::Solution solution = offroad::solve(graph, {10, 25}, {0.0, 1.0});
  const offroad::Route route = offroad::follow_policy(graph, solution, {10, 2});
  std::printf("offroad %s (SUNDIALS %s): %zu cells, %.3f m, max slope %.3f deg\n", offroad::version().c_str(),
              offroad::sundials_version().c_str(), route.cells.size(), route.length_m, route.max_slope_deg);
  // the same grid as a C2 surface: the 5 % grade, no curvature
  const offroad::Surface surface = offroad::Surface::from_grid(grid.elevation, grid.dx, grid.dy, 0.0, 38.0);
  const offroad::SurfacePoint p = surface.eval(21.3, 17.9);
  std::printf("surface at (21.3, 17.9): z %.3f m, fx %.3f, fxx %.3g 1/m\n", p.z, p.fx, p.fxx);
  const bool ok = route.reachable() && route.cells.size() == 24 && std::abs(route.length_m - 46.0) < 1e-12 &&
                  std::abs(p.fx - 0.05) < 1e-12 && std::abs(p.z - 0.05 * 21.3) < 1e-12 && std::abs(p.fxx) < 1e-12;
  return ok ? 0 : 1;
}
