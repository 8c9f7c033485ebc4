// Value iteration by Gauss-Seidel sweeps over tiles.
//
// Synchronous (Jacobi) value iteration needs as many sweeps as the longest
// optimal route has cells, and a plain raster Gauss-Seidel sweep helps only
// routes that run along the sweep direction. Here the grid is cut into tiles
// of 32 rows x 64 columns, swept in alternating raster orders (the four orders
// of the fast sweeping method, the first one running away from the side the
// change came from) until no cell of the tile is marked. One bit per cell marks
// the cells to update: when V(s) drops, the neighbours s' with
// C(s', s) + V(s) < V(s') are marked; no other cell's Bellman update can have
// changed. A mark in another tile wakes that tile; awake tiles are taken lowest
// value first, so values spread out from the goal roughly in Dijkstra order.
// Every update is the full Bellman update V(s) <- min_a C(s, a) + V(s_a), so
// this is (asynchronous, Gauss-Seidel) value iteration. It ends with a full
// (Jacobi) pass over the grid that must change nothing, and reads off the
// policy; should it change something, the changed cells are swept again.

#include "detail/bellman.hpp"

#include <algorithm>
#include <functional>
#include <limits>
#include <queue>
#include <thread>
#include <utility>

namespace offroad::detail {

namespace {
constexpr Index kTileRows = 32;  // tile columns: one 64-bit word of marks
constexpr double kInf = std::numeric_limits<double>::infinity();

// The Bellman update of cell (r, c) in place. Returns the moves towards the
// neighbours whose own update this change lowers (bit k for action k + 1; 0
// when V(r, c) did not change): only those need updating again.
inline unsigned update_cell(const MoveCosts& mc, double* v, Index r, Index c) {
  double cost[8], next[8], candidate[8];
  const unsigned allowed = gather_moves(mc, v, r, c, cost, next);
  for (int k = 0; k < 8; ++k) candidate[k] = cost[k] + next[k];
  const double best = min8(candidate);
  const Index i = r * mc.cols + c;
  if (!(best < v[i])) return 0;
  v[i] = best;
  unsigned lowered = 0;  // C(j, i) + V(i) < V(j): the same sum j's own update forms
  for (int k = 0; k < 8; ++k) lowered |= static_cast<unsigned>(cost[k] + best < next[k]) << k;
  return lowered & allowed;
}
}  // namespace

void value_iteration(const MoveCosts& mc, Index goal, double* v, std::uint8_t* policy, std::int64_t& iterations,
                     std::int64_t& cell_updates, std::int64_t& full_passes) {
  const Index rows = mc.rows, cols = mc.cols, n = rows * cols;
  const Index words = (cols + 63) / 64;  // per row, = tiles per tile row
  const Index tile_rows = (rows + kTileRows - 1) / kTileRows;
  std::vector<std::uint64_t> marks(static_cast<std::size_t>(rows * words), 0);  // cells to update again
  std::vector<double> queued_key(static_cast<std::size_t>(tile_rows * words), kInf);
  // Where the lowest waking change came from: bit 0 = from above (sweep down
  // first), bit 1 = from the left (sweep right first).
  std::vector<std::uint8_t> queued_from(static_cast<std::size_t>(tile_rows * words), 3);
  using Entry = std::pair<double, Index>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> awake;

  auto wake = [&](Index tile, double key, unsigned from) {
    if (key < queued_key[static_cast<std::size_t>(tile)]) {
      queued_key[static_cast<std::size_t>(tile)] = key;
      queued_from[static_cast<std::size_t>(tile)] = static_cast<std::uint8_t>(from);
      awake.emplace(key, tile);
    }
  };
  // Cell (r, c) changed to `value`: mark for update the neighbours in `moves`
  // (bit k for action k + 1).
  auto touch_neighbours = [&](Index r, Index c, unsigned moves, double value, Index own_tile) {
    const Index rt = r % kTileRows, bit = c & 63;
    if (rt > 0 && rt + 1 < kTileRows && r + 1 < rows && bit > 0 && bit < 63) {
      // All neighbours lie in this tile and in one word per row. Actions:
      // E=1 NE=2 N=3 NW=4 W=5 SW=6 S=7 SE=8, bit k for action k + 1.
      const std::uint64_t up = ((moves >> 3) & 1u) | (((moves >> 2) & 1u) << 1) | (((moves >> 1) & 1u) << 2);
      const std::uint64_t mid = ((moves >> 4) & 1u) | ((moves & 1u) << 2);
      const std::uint64_t down = ((moves >> 5) & 1u) | (((moves >> 6) & 1u) << 1) | (((moves >> 7) & 1u) << 2);
      std::uint64_t* row = marks.data() + r * words + (c >> 6);
      row[-words] |= up << (bit - 1);
      row[0] |= mid << (bit - 1);
      row[words] |= down << (bit - 1);
      const Index tile = (r / kTileRows) * words + (c >> 6);
      if (tile != own_tile) wake(tile, value, 3u);  // a change from outside the tile sweeps (the goal, the final pass)
      return;
    }
    for (unsigned b = moves; b != 0; b &= b - 1) {
      const auto kk = static_cast<std::size_t>(__builtin_ctz(b));
      const Index rj = r + kMoveRow[kk], cj = c + kMoveCol[kk];
      marks[static_cast<std::size_t>(rj * words + (cj >> 6))] |= std::uint64_t{1} << (cj & 63);
      const Index tile = (rj / kTileRows) * words + (cj >> 6);
      if (tile != own_tile) wake(tile, value, (kMoveRow[kk] >= 0 ? 1u : 0u) | (kMoveCol[kk] >= 0 ? 2u : 0u));
    }
  };

  std::int64_t updates = 0, swept = 0, passes = 0;
  std::vector<Index> improved;
  auto update = [&](Index r, Index c, Index tile) {
    ++updates;
    const unsigned lowered = update_cell(mc, v, r, c);
    if (lowered != 0) touch_neighbours(r, c, lowered, v[r * cols + c], tile);
  };

  auto allowed_moves = [&](Index i) {
    double cost[8], next[8];
    return gather_moves(mc, v, i / cols, i % cols, cost, next);
  };
  touch_neighbours(goal / cols, goal % cols, allowed_moves(goal), 0.0, -1);
  for (;;) {
    while (!awake.empty()) {
      const auto [key, tile] = awake.top();
      awake.pop();
      if (key != queued_key[static_cast<std::size_t>(tile)]) continue;  // superseded entry
      queued_key[static_cast<std::size_t>(tile)] = kInf;
      const unsigned from = queued_from[static_cast<std::size_t>(tile)];

      const Index r0 = (tile / words) * kTileRows, r1 = std::min(rows, r0 + kTileRows);
      const Index w = tile % words, c0 = w * 64;
      auto pending = [&] {
        std::uint64_t any = 0;
        for (Index r = r0; r < r1; ++r) any |= marks[static_cast<std::size_t>(r * words + w)];
        return any != 0;
      };
      for (int sweep = 0; pending(); ++sweep) {
        const bool down = ((sweep & 1) == 0) == ((from & 1u) != 0);
        const bool right = ((sweep & 2) == 0) == ((from & 2u) != 0);
        for (Index rr = 0; rr < r1 - r0; ++rr) {
          const Index r = down ? r0 + rr : r1 - 1 - rr;
          std::uint64_t& word = marks[static_cast<std::size_t>(r * words + w)];
          // Marked cells of this row in sweep order; cells marked behind the
          // sweep wait for the next sweep, cells marked ahead are taken now.
          if (right) {
            for (int pos = -1;;) {
              const std::uint64_t ahead = pos >= 63 ? 0 : word & (~std::uint64_t{0} << (pos + 1));
              if (ahead == 0) break;
              pos = __builtin_ctzll(ahead);
              word &= ~(std::uint64_t{1} << pos);
              update(r, c0 + pos, tile);
            }
          } else {
            for (int pos = 64;;) {
              const std::uint64_t ahead = pos <= 0 ? 0 : pos == 64 ? word : word & ((std::uint64_t{1} << pos) - 1);
              if (ahead == 0) break;
              pos = 63 - __builtin_clzll(ahead);
              word &= ~(std::uint64_t{1} << pos);
              update(r, c0 + pos, tile);
            }
          }
        }
        swept += (r1 - r0) * std::min<Index>(64, cols - c0);
      }
    }
    // A full pass: the Bellman check on every cell, and the policy.
    ++passes;
    policy_pass(mc, goal, v, policy, improved);
    updates += n;
    if (improved.empty()) break;
    // The wake rule leaves nothing to improve here; should a cell improve all
    // the same, its neighbours are updated again rather than returning a wrong V.
    for (Index i : improved) touch_neighbours(i / cols, i % cols, allowed_moves(i), v[i], -1);
  }
  cell_updates = updates;
  full_passes = passes;
  // Tile sweeps counted in whole-grid sweeps, plus the full passes.
  iterations = (swept + n - 1) / n + passes;
}

namespace {

// Bellman values and greedy actions of cells [c0, c1) of interior row r
// (0 < r < rows - 1, 0 < c0, c1 < cols), one move at a time over the whole
// stretch so that the loops vectorise. Moves are taken in action order with a
// strict <, so ties go to the lowest action, as in best_move.
void interior_row(const MoveCosts& mc, const double* v, Index r, Index c0, Index c1, double* __restrict best,
                  double* __restrict action) {
  const Index n = c1 - c0;
  const double* zc = mc.zp + mc.padded(r, c0);
  for (Index c = 0; c < n; ++c) {
    best[c] = kInf;
    action[c] = 0.0;
  }
  for (int k = 0; k < 8; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    const double* __restrict zn = zc + mc.padded_offset[kk];
    const double* __restrict vn = v + r * mc.cols + c0 + mc.offset[kk];
    const double limit = mc.rise_limit[kk], slope_cost = mc.slope_cost[kk], distance_cost = mc.distance_cost[kk];
    const double a = k + 1;
    for (Index c = 0; c < n; ++c) {
      const double rise = std::abs(zn[c] - zc[c]);
      const double candidate = rise * slope_cost + distance_cost + vn[c];  // = MoveCosts::cost(rise, k) + V
      const bool take = (rise <= limit) & (candidate < best[c]);           // NaN rise (blocked) fails
      best[c] = take ? candidate : best[c];
      action[c] = take ? a : action[c];
    }
  }
}

// The policy of rows [r0, r1), and the cells a move would still improve.
void policy_rows(const MoveCosts& mc, const double* v, std::uint8_t* policy, Index r0, Index r1,
                 std::vector<std::pair<Index, double>>& improvements) {
  std::vector<double> best(static_cast<std::size_t>(mc.cols)), action(static_cast<std::size_t>(mc.cols));
  for (Index r = r0; r < r1; ++r) {
    const bool interior = r > 0 && r + 1 < mc.rows && mc.cols > 2;
    if (interior) interior_row(mc, v, r, 1, mc.cols - 1, best.data() + 1, action.data() + 1);
    for (Index c = 0; c < mc.cols; ++c) {
      if (!interior || c == 0 || c + 1 == mc.cols) {
        std::uint8_t a;
        best[static_cast<std::size_t>(c)] = best_move(mc, v, r, c, a);
        action[static_cast<std::size_t>(c)] = a;
      }
      const Index i = r * mc.cols + c;
      policy[i] = static_cast<std::uint8_t>(action[static_cast<std::size_t>(c)]);
      if (best[static_cast<std::size_t>(c)] < v[i]) improvements.emplace_back(i, best[static_cast<std::size_t>(c)]);
    }
  }
}

}  // namespace

void policy_pass(const MoveCosts& mc, Index goal, double* v, std::uint8_t* policy, std::vector<Index>& improved) {
  // A Jacobi pass: V is only read, and improvements are applied after it, so
  // large grids are split between two threads.
  std::vector<std::pair<Index, double>> parts[2];
  const bool split = mc.rows * mc.cols >= (Index{1} << 18) && std::thread::hardware_concurrency() > 1;
  if (split) {
    const Index mid = mc.rows / 2;
    std::thread other([&] { policy_rows(mc, v, policy, 0, mid, parts[0]); });
    policy_rows(mc, v, policy, mid, mc.rows, parts[1]);
    other.join();
  } else {
    policy_rows(mc, v, policy, 0, mc.rows, parts[0]);
  }
  improved.clear();
  for (const auto& part : parts)
    for (const auto& [i, value] : part) {
      v[i] = value;
      improved.push_back(i);
    }
  policy[goal] = kStay;
}

}  // namespace offroad::detail
