// Label-setting solver (Dijkstra) on the implicit grid graph: the option for
// sparse reachable sets and the test oracle of value iteration.

#include "detail/bellman.hpp"

#include <functional>
#include <queue>
#include <utility>

namespace offroad::detail {

void dijkstra(const MoveCosts& mc, const std::vector<Index>& goals, double* v, std::int64_t& settled,
              std::int64_t& relaxed) {
  using Entry = std::pair<double, Index>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> heap;
  for (Index g : goals) heap.emplace(0.0, g);
  settled = 0;
  relaxed = 0;
  while (!heap.empty()) {
    const auto [d, i] = heap.top();
    heap.pop();
    if (d > v[i]) continue;  // stale entry
    ++settled;
    const Index p = mc.padded(i / mc.cols, i % mc.cols);
    const double zi = mc.zp[p];
    for (int k = 0; k < 8; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const MoveEval e = mc.move(k, zi, mc.zp[p + mc.padded_offset[kk]]);
      if (!e.ok) continue;
      const Index j = i + mc.offset[kk];
      ++relaxed;
      // C(j, i) == C(i, j): moves and costs are symmetric, so this is the
      // candidate of j's own Bellman update, as value iteration forms it.
      const double value = candidate(e.cost, d);
      if (value < v[j]) {
        v[j] = value;
        heap.emplace(value, j);
      }
    }
  }
}

}  // namespace offroad::detail
