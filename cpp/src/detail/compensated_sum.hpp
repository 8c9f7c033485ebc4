#pragma once
// Neumaier's compensated sum: the paper's weights come from averages over
// millions of moves, and a plain running sum would lose digits there. Shared
// by the graph's edge statistics and the tiled solve's per-tile sums.

#include <cmath>

namespace offroad::detail {

struct CompensatedSum {
  double sum{0.0}, carry{0.0};
  void add(double v) {
    const double t = sum + v;
    carry += std::abs(sum) >= std::abs(v) ? (sum - t) + v : (v - t) + sum;
    sum = t;
  }
  double value() const { return sum + carry; }
};

}  // namespace offroad::detail
