// Value iteration by Gauss-Seidel sweeps over tiles.
//
// Synchronous (Jacobi) value iteration needs as many sweeps as the longest
// optimal route has cells, and a plain raster Gauss-Seidel sweep helps only
// routes that run along the sweep direction. Here the grid is cut into tiles
// of 32 rows x 64 columns. A tile is swept in alternating raster orders (the
// four orders of the fast sweeping method) until a sweep changes nothing in it.
// A sweep skips the cells none of whose neighbours changed since their last
// update (their Bellman update would return the same value); one bit per cell
// marks the others. A change next to another tile wakes that tile; awake tiles
// are taken lowest value first, so values spread out from the goal roughly in
// Dijkstra order and few tiles are swept twice. Every update is the full
// Bellman update V(s) <- min_a C(s, a) + V(s_a), so this is (asynchronous,
// Gauss-Seidel) value iteration. It ends with a full pass over the grid that
// changes nothing, which also reads off the policy.

#include "detail/bellman.hpp"

#include <algorithm>
#include <functional>
#include <limits>
#include <queue>
#include <utility>

namespace offroad::detail {

namespace {
constexpr Index kTileRows = 32;  // tile columns: one 64-bit word of marks
constexpr double kInf = std::numeric_limits<double>::infinity();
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
  // Cell (r, c) changed to `value`: mark its connected neighbours for update
  // (`moves`: bit k set when move k + 1 is allowed).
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
    unsigned moves;
    const double best = bellman_value(mc, v, r, c, moves);
    const Index i = r * cols + c;
    if (best < v[i]) {
      v[i] = best;
      touch_neighbours(r, c, moves, best, tile);
    }
  };

  auto allowed_moves = [&](Index i) {
    unsigned moves;
    bellman_value(mc, v, i / cols, i % cols, moves);
    return moves;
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

void policy_pass(const MoveCosts& mc, Index goal, double* v, std::uint8_t* policy, std::vector<Index>& improved) {
  improved.clear();
  for (Index r = 0; r < mc.rows; ++r) {
    for (Index c = 0; c < mc.cols; ++c) {
      const Index i = r * mc.cols + c;
      std::uint8_t action;
      const double best = best_move(mc, v, r, c, action);
      policy[i] = action;
      if (best < v[i]) {
        v[i] = best;
        improved.push_back(i);
      }
    }
  }
  policy[goal] = kStay;
}

}  // namespace offroad::detail
