#pragma once
// Small grids for the tests: random terrains, and a brute-force Bellman-Ford
// oracle written independently of the library's solvers.

#include "offroad/offroad.hpp"

#include <cmath>
#include <exception>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace offroad::testing {

/// The message of what f throws ("" when it throws nothing), to check what an error says.
inline std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

inline TerrainGrid random_grid(Index rows, Index cols, double dx, double dy, double relief, double obstacle_fraction,
                               unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> step(0.0, relief);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  TerrainGrid g;
  g.dx = dx;
  g.dy = dy;
  g.elevation = RowMatrixXd::Zero(rows, cols);
  // A random walk in both directions: neighbouring cells differ by ~relief.
  for (Index r = 0; r < rows; ++r)
    for (Index c = 0; c < cols; ++c) {
      double up = r > 0 ? g.elevation(r - 1, c) : 0.0, left = c > 0 ? g.elevation(r, c - 1) : up;
      if (r == 0) up = left;
      g.elevation(r, c) = 0.5 * (up + left) + step(rng);
    }
  g.obstacles = RowMatrixXu8::Zero(rows, cols);
  for (Index i = 0; i < g.size(); ++i) g.obstacles.data()[i] = u(rng) < obstacle_fraction ? 1 : 0;
  return g;
}

/// V by Bellman-Ford over explicit neighbour checks, no shared code with the solvers.
inline std::vector<double> bellman_ford(const TerrainGrid& g, Cell goal, double limit, CostWeights w) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> v(static_cast<std::size_t>(g.size()), inf);
  v[static_cast<std::size_t>(g.index(goal))] = 0.0;
  auto free = [&](Index r, Index c) {
    return r >= 0 && r < g.rows() && c >= 0 && c < g.cols() && g.obstacles(r, c) == 0 && std::isfinite(g.elevation(r, c));
  };
  for (bool changed = true; changed;) {
    changed = false;
    for (Index r = 0; r < g.rows(); ++r)
      for (Index c = 0; c < g.cols(); ++c) {
        if (!free(r, c)) continue;
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            if ((dr == 0 && dc == 0) || !free(r + dr, c + dc)) continue;
            const double d = std::sqrt((dr * g.dy) * (dr * g.dy) + (dc * g.dx) * (dc * g.dx));
            const double m = std::abs(g.elevation(r + dr, c + dc) - g.elevation(r, c)) / d;
            if (m > limit) continue;
            const double cand = w.alpha_m * m + w.alpha_d * d + v[static_cast<std::size_t>((r + dr) * g.cols() + c + dc)];
            double& vi = v[static_cast<std::size_t>(r * g.cols() + c)];
            if (cand < vi) {
              vi = cand;
              changed = true;
            }
          }
      }
  }
  return v;
}

}  // namespace offroad::testing
