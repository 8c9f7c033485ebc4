#include "offroad/build_info.hpp"

#include <doctest/doctest.h>

TEST_CASE("build info names the versions and SUNDIALS links and runs") {
  CHECK(offroad::version() == "0.1.0");
  const std::string s = offroad::sundials_version();
  REQUIRE(!s.empty());
  CHECK((s[0] == '6' || s[0] == '7'));
  CHECK(offroad::eigen_version().rfind("3.", 0) == 0);
}

#include "offroad/route_planner.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>

TEST_CASE("set_kernels picks the vector kernels, within what the CPU runs, and every one gives the same bits") {
  using namespace offroad;
  const std::string best = simd_supported();
  CHECK((best == "portable" || best == "avx2" || best == "avx512"));
  // a rough terrain whose wet limit blocks many moves, 150 x 203 (the interior not a whole number of groups)
  RowMatrixXd z(150, 203);
  for (Index r = 0; r < z.rows(); ++r)
    for (Index c = 0; c < z.cols(); ++c)
      z(r, c) = 3.0 * std::sin(0.37 * double(r)) * std::cos(0.23 * double(c)) + 0.05 * double((r * 7919 + c * 104729) % 37);
  const GridGraph g(z, 2.0, 2.0, RowMatrixXu8(), SlopeLimits{0.3, 0.45, 0.35});
  const CostWeights w{0.3, 0.7, 2.0, 0.5};
  const Solution reference = solve(g, Cell{75, 100}, w, Method::Dijkstra);
  for (const char* level : {"portable", "avx2", "avx512"})
    for (int dense : {1, 4, 65, 0}) {
      set_kernels(level, dense);
      const std::string want = std::string(level) == "avx512" ? best
                               : std::string(level) == "avx2" && best == "portable" ? "portable" : level;
      CHECK(simd_level() == want);
      const Solution s = solve(g, Cell{75, 100}, w);
      CHECK(std::memcmp(s.values.data(), reference.values.data(), sizeof(double) * std::size_t(s.values.size())) == 0);
      CHECK(s.policy == reference.policy);
    }
  set_kernels("", 0);
  CHECK_THROWS_WITH_AS(set_kernels("sse2", 0), "simd='sse2': expected portable, avx2 or avx512", std::invalid_argument);
  CHECK_THROWS_WITH_AS(set_kernels("", 70), "dense_rows='70': expected a whole number from 1 to 65", std::invalid_argument);
  CHECK(simd_level() == best);
}
