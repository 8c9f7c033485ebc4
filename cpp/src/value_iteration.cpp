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
//
// A tile row with many marked cells is updated at once by the vector kernels
// (detail/vector_rows.hpp: AVX-512, AVX2 or portable), and so are the full
// pass's rows; rows with few marks, and the grid's edge cells, cell by cell.

#include "detail/bellman.hpp"
#include "detail/vector_rows.hpp"
#include "offroad/threads.hpp"

#include <algorithm>
#include <functional>
#include <limits>
#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <queue>
#include <thread>
#include <utility>

namespace offroad::detail {

namespace {
constexpr Index kTileRows = 32;  // tile columns: one 64-bit word of marks
constexpr Index kReach = 8;      // a whole-row update covers this many cells either side of its marked ones
constexpr double kInf = std::numeric_limits<double>::infinity();

// The Bellman update of cell (r, c) in place. Returns the moves towards the
// neighbours whose own update this change lowers (bit k for action k + 1; 0
// when V(r, c) did not change): only those need updating again.
template <bool General>
inline unsigned update_cell(const MoveCosts& mc, double* v, Index r, Index c) {
  CellMoves m;
  evaluate_moves<General>(mc, v, r, c, m);
  const double best = min8(m.candidate);
  const Index i = r * mc.cols + c;
  if (!(best < v[i])) return 0;
  v[i] = best;
  return lowered_neighbours<General>(mc, m, best);  // C(j, i) + V(i) < V(j): the same sum j's own update forms
}
}  // namespace

namespace {

// The tile sweeps, on one thread or two. Two tiles may be swept at once when
// they are not neighbours: a sweep writes V only in its own tile and reads it
// only there and in the neighbouring tiles, so such sweeps touch disjoint
// values. Marks in a neighbouring tile are set with an atomic OR, since two
// sweeps may share a neighbour; the tile queue is guarded by a mutex.
// General: the kernels of asymmetric moves (MoveCosts::general).
template <bool General>
class TileSweeps {
 public:
  TileSweeps(const MoveCosts& mc, double* v)
      : mc_(mc), v_(v), rows_(mc.rows), cols_(mc.cols), words_((mc.cols + 63) / 64),
        tile_rows_((mc.rows + kTileRows - 1) / kTileRows),
        marks_(new std::atomic<std::uint64_t>[static_cast<std::size_t>(rows_ * words_)]),
        queued_key_(static_cast<std::size_t>(tile_rows_ * words_), kInf),
        queued_from_(static_cast<std::size_t>(tile_rows_ * words_), 3),
        busy_(static_cast<std::size_t>(tile_rows_ * words_), 0), dense_(dense_rows()),
        update_row_(update_row_kernel(General)) {
    for (Index i = 0; i < rows_ * words_; ++i) marks_[static_cast<std::size_t>(i)].store(0, std::memory_order_relaxed);
  }

  /// Cell i changed outside the sweeps (the goal, a full pass): mark its neighbours.
  void touch_from_outside(Index i) {
    const Index r = i / cols_, c = i % cols_;
    CellMoves m;
    evaluate_moves<General>(mc_, v_, r, c, m);
    if constexpr (General) fill_reverse(mc_, m);
    std::vector<Wake> wakes;
    touch(r, c, m.rallowed, v_[i], -1, wakes);  // the neighbours that can move to i
    std::lock_guard<std::mutex> guard(lock_);
    for (const Wake& w : wakes) wake(w);
  }

  /// Sweeps until no tile is marked, on `threads` threads (1 or 2).
  void run(int threads) {
    if (threads > 1) {
      std::thread other([this] { work(); });
      work();
      other.join();
    } else {
      work();
    }
  }

  std::int64_t updates() const { return updates_; }
  std::int64_t swept() const { return swept_; }

 private:
  struct Wake {
    Index tile;
    double key;
    unsigned from;  // bit 0: the change came from above (sweep down first); bit 1: from the left
  };
  using Entry = std::pair<double, Index>;

  Index tile_of(Index r, Index c) const { return (r / kTileRows) * words_ + (c >> 6); }

  // Under lock_.
  void wake(const Wake& w) {
    if (w.key < queued_key_[static_cast<std::size_t>(w.tile)]) {
      queued_key_[static_cast<std::size_t>(w.tile)] = w.key;
      queued_from_[static_cast<std::size_t>(w.tile)] = static_cast<std::uint8_t>(w.from);
      awake_.emplace(w.key, w.tile);
    }
  }
  // Under lock_: a tile being swept, or next to one, cannot be swept now.
  bool conflicts(Index tile) const {
    const Index tr = tile / words_, tc = tile % words_;
    for (Index r = std::max<Index>(0, tr - 1); r <= std::min(tile_rows_ - 1, tr + 1); ++r)
      for (Index c = std::max<Index>(0, tc - 1); c <= std::min(words_ - 1, tc + 1); ++c)
        if (busy_[static_cast<std::size_t>(r * words_ + c)]) return true;
    return false;
  }

  void mark_own(Index word, std::uint64_t bits) {  // only the tile's own sweep writes its words
    std::atomic<std::uint64_t>& m = marks_[static_cast<std::size_t>(word)];
    m.store(m.load(std::memory_order_relaxed) | bits, std::memory_order_relaxed);
  }

  // Cell (r, c) changed: mark the neighbours in `moves` (bit k for action k + 1).
  void touch(Index r, Index c, unsigned moves, double value, Index own_tile, std::vector<Wake>& wakes) {
    const Index rt = r % kTileRows, bit = c & 63;
    if (own_tile >= 0 && rt > 0 && rt + 1 < kTileRows && r + 1 < rows_ && bit > 0 && bit < 63) {
      // All neighbours lie in this tile, in one word per row. Actions:
      // E=1 NE=2 N=3 NW=4 W=5 SW=6 S=7 SE=8, bit k for action k + 1.
      const std::uint64_t up = ((moves >> 3) & 1u) | (((moves >> 2) & 1u) << 1) | (((moves >> 1) & 1u) << 2);
      const std::uint64_t mid = ((moves >> 4) & 1u) | ((moves & 1u) << 2);
      const std::uint64_t down = ((moves >> 5) & 1u) | (((moves >> 6) & 1u) << 1) | (((moves >> 7) & 1u) << 2);
      const Index word = r * words_ + (c >> 6);
      mark_own(word - words_, up << (bit - 1));
      mark_own(word, mid << (bit - 1));
      mark_own(word + words_, down << (bit - 1));
      return;
    }
    for (unsigned b = moves; b != 0; b &= b - 1) {
      const auto kk = static_cast<std::size_t>(__builtin_ctz(b));
      const Index rj = r + kMoveRow[kk], cj = c + kMoveCol[kk];
      const Index word = rj * words_ + (cj >> 6), tile = tile_of(rj, cj);
      const std::uint64_t m = std::uint64_t{1} << (cj & 63);
      if (tile == own_tile) {
        mark_own(word, m);
      } else {
        marks_[static_cast<std::size_t>(word)].fetch_or(m, std::memory_order_relaxed);
        wakes.push_back({tile, value, (kMoveRow[kk] >= 0 ? 1u : 0u) | (kMoveCol[kk] >= 0 ? 2u : 0u)});
      }
    }
  }

  // Marks `bits` of word column wc of row `row`, waking its tile if it is not `tile`.
  void mark_word(Index tile, Index row, Index wc, std::uint64_t bits, double key, unsigned from,
                 std::vector<Wake>& wakes) {
    if (bits == 0 || wc < 0 || wc >= words_) return;
    const Index word = row * words_ + wc, t = (row / kTileRows) * words_ + wc;
    if (t == tile) {
      mark_own(word, bits);
    } else {
      marks_[static_cast<std::size_t>(word)].fetch_or(bits, std::memory_order_relaxed);
      wakes.push_back({t, key, from});
    }
  }

  // The interior cells of row r of the tile (columns [c0, c1), 0 < r < rows - 1) from kReach cells
  // before its first marked cell to kReach after its last, updated at once by the vector kernel, marked
  // or not (an update of any cell is a Bellman update); their marks are cleared and the neighbours whose
  // update they lower are marked. The grid's edge columns keep their marks for the cell-by-cell updates.
  void dense_row(Index tile, Index r, Index c0, Index c1, std::vector<Wake>& wakes, std::int64_t& updates) {
    std::atomic<std::uint64_t>& marks = marks_[static_cast<std::size_t>(r * words_ + (c0 >> 6))];
    const std::uint64_t marked = marks.load(std::memory_order_relaxed);
    if (marked == 0) return;
    // the interior cells from a group before the first marked cell to a group after the last: the scans'
    // reach beyond them is marked for the cell-by-cell updates
    const Index first = c0 + __builtin_ctzll(marked), last = c0 + 63 - __builtin_clzll(marked);
    const Index lo = std::max<Index>({c0, 1, first - kReach}), hi = std::min<Index>({c1, cols_ - 1, last + 1 + kReach});
    if (hi <= lo) return;
    const int n = static_cast<int>(hi - lo), bit0 = static_cast<int>(lo - c0);
    const std::uint64_t covered = (n == 64 ? ~std::uint64_t{0} : ((std::uint64_t{1} << n) - 1)) << bit0;
    marks.store(marked & ~covered, std::memory_order_relaxed);
    RowUpdate u;
    updates += update_row_(mc_, v_, r, lo, n, bit0, marked, u);
    if (u.changed == 0) return;
    // Actions E=1 NE=2 N=3 NW=4 W=5 SW=6 S=7 SE=8, lowered[k] for action k + 1; bit b is column c0 + b.
    const std::uint64_t* l = u.lowered;
    const Index w = c0 >> 6;
    const double key = u.least;
    // from: bit 0, the change came from above (the marked row is not above r); bit 1, from the left
    mark_word(tile, r - 1, w, (l[1] << 1) | l[2] | (l[3] >> 1), key, 2u, wakes);
    mark_word(tile, r - 1, w + 1, l[1] >> 63, key, 2u, wakes);
    mark_word(tile, r - 1, w - 1, (l[3] & 1u) << 63, key, 0u, wakes);
    mark_word(tile, r, w, (l[0] << 1) | (l[4] >> 1), key, 3u, wakes);
    mark_word(tile, r, w + 1, l[0] >> 63, key, 3u, wakes);
    mark_word(tile, r, w - 1, (l[4] & 1u) << 63, key, 1u, wakes);
    mark_word(tile, r + 1, w, (l[7] << 1) | l[6] | (l[5] >> 1), key, 3u, wakes);
    mark_word(tile, r + 1, w + 1, l[7] >> 63, key, 3u, wakes);
    mark_word(tile, r + 1, w - 1, (l[5] & 1u) << 63, key, 1u, wakes);
  }

  void sweep(Index tile, unsigned from, std::vector<Wake>& wakes, std::int64_t& updates, std::int64_t& swept) {
    const Index r0 = (tile / words_) * kTileRows, r1 = std::min(rows_, r0 + kTileRows);
    const Index w = tile % words_, c0 = w * 64;
    auto word = [&](Index r) -> std::atomic<std::uint64_t>& { return marks_[static_cast<std::size_t>(r * words_ + w)]; };
    auto pending = [&] {
      std::uint64_t any = 0;
      for (Index r = r0; r < r1; ++r) any |= word(r).load(std::memory_order_relaxed);
      return any != 0;
    };
    auto update = [&](Index r, Index c) {
      ++updates;
      const unsigned lowered = update_cell<General>(mc_, v_, r, c);
      if (lowered != 0) touch(r, c, lowered, v_[r * cols_ + c], tile, wakes);
    };
    for (int pass = 0; pending(); ++pass) {
      const bool down = ((pass & 1) == 0) == ((from & 1u) != 0);
      const bool right = ((pass & 2) == 0) == ((from & 2u) != 0);
      for (Index rr = 0; rr < r1 - r0; ++rr) {
        const Index r = down ? r0 + rr : r1 - 1 - rr;
        std::atomic<std::uint64_t>& marks = word(r);
        // A row with many marked cells: all its interior cells at once, in vector lanes.
        if (r > 0 && r + 1 < rows_ && popcount64(marks.load(std::memory_order_relaxed)) >= dense_)
          dense_row(tile, r, c0, std::min(cols_, c0 + 64), wakes, updates);
        // Marked cells of this row in sweep order; cells marked behind the
        // sweep wait for the next pass, cells marked ahead are taken now.
        if (right) {
          for (int pos = -1;;) {
            const std::uint64_t m = marks.load(std::memory_order_relaxed);
            const std::uint64_t ahead = pos >= 63 ? 0 : m & (~std::uint64_t{0} << (pos + 1));
            if (ahead == 0) break;
            pos = __builtin_ctzll(ahead);
            marks.store(m & ~(std::uint64_t{1} << pos), std::memory_order_relaxed);
            update(r, c0 + pos);
          }
        } else {
          for (int pos = 64;;) {
            const std::uint64_t m = marks.load(std::memory_order_relaxed);
            const std::uint64_t ahead = pos <= 0 ? 0 : pos == 64 ? m : m & ((std::uint64_t{1} << pos) - 1);
            if (ahead == 0) break;
            pos = 63 - __builtin_clzll(ahead);
            marks.store(m & ~(std::uint64_t{1} << pos), std::memory_order_relaxed);
            update(r, c0 + pos);
          }
        }
      }
      swept += (r1 - r0) * std::min<Index>(64, cols_ - c0);
    }
  }

  // Takes the lowest awake tile that may be swept now, sweeps it, repeats;
  // returns when no tile is awake and none is being swept.
  void work() {
    std::vector<Wake> wakes;
    std::vector<Entry> held;
    std::int64_t updates = 0, swept = 0;
    std::unique_lock<std::mutex> guard(lock_);
    for (;;) {
      Index tile = -1;
      held.clear();
      while (!awake_.empty()) {
        const Entry e = awake_.top();
        awake_.pop();
        if (e.first != queued_key_[static_cast<std::size_t>(e.second)]) continue;  // superseded entry
        if (conflicts(e.second)) {
          held.push_back(e);
          continue;
        }
        tile = e.second;
        break;
      }
      for (const Entry& e : held) awake_.push(e);
      if (tile < 0) {
        if (running_ == 0) break;  // nothing awake, nothing being swept: done
        changed_.wait(guard);
        continue;
      }
      const unsigned from = queued_from_[static_cast<std::size_t>(tile)];
      queued_key_[static_cast<std::size_t>(tile)] = kInf;
      busy_[static_cast<std::size_t>(tile)] = 1;
      ++running_;
      guard.unlock();
      sweep(tile, from, wakes, updates, swept);
      guard.lock();
      busy_[static_cast<std::size_t>(tile)] = 0;
      --running_;
      for (const Wake& w : wakes) wake(w);
      wakes.clear();
      changed_.notify_all();
    }
    updates_ += updates;
    swept_ += swept;
    changed_.notify_all();
  }

  const MoveCosts& mc_;
  double* v_;
  const Index rows_, cols_, words_, tile_rows_;
  std::unique_ptr<std::atomic<std::uint64_t>[]> marks_;  // one bit per cell: update again
  std::mutex lock_;                                      // guards everything below
  std::condition_variable changed_;
  std::vector<double> queued_key_;
  std::vector<std::uint8_t> queued_from_, busy_;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> awake_;
  int running_{0};
  std::int64_t updates_{0}, swept_{0};
  const int dense_;  // a row with this many marked cells is updated whole, in vector lanes
  const UpdateRow update_row_;
};

}  // namespace

void value_iteration(const MoveCosts& mc, const std::vector<Index>& goals, double* v, std::uint8_t* policy,
                     std::int64_t& iterations, std::int64_t& cell_updates, std::int64_t& full_passes) {
  value_iteration(mc, goals, goals, v, policy, iterations, cell_updates, full_passes);
}

namespace {
template <bool General>
std::int64_t tile_sweeps_with(const MoveCosts& mc, const std::vector<Index>& seeds, double* v) {
  const Index n = mc.rows * mc.cols;
  const int threads = n >= (Index{1} << 18) && max_threads() > 1 ? 2 : 1;
  TileSweeps<General> sweeps(mc, v);
  for (Index s : seeds) sweeps.touch_from_outside(s);
  sweeps.run(threads);
  return sweeps.updates();
}

template <bool General>
void value_iteration_with(const MoveCosts& mc, const std::vector<Index>& goals, const std::vector<Index>& seeds,
                          double* v, std::uint8_t* policy, std::int64_t& iterations, std::int64_t& cell_updates,
                          std::int64_t& full_passes) {
  const Index n = mc.rows * mc.cols;
  const int threads = n >= (Index{1} << 18) && max_threads() > 1 ? 2 : 1;
  TileSweeps<General> sweeps(mc, v);
  for (Index s : seeds) sweeps.touch_from_outside(s);
  std::int64_t passes = 0;
  std::vector<Index> improved;
  for (;;) {
    sweeps.run(threads);
    // A full pass: the Bellman check on every cell, and the policy.
    ++passes;
    policy_pass(mc, goals, v, policy, improved);
    if (improved.empty()) break;
    // The marks leave nothing to improve here; should a cell improve all the
    // same, its neighbours are updated again rather than returning a wrong V.
    for (Index i : improved) sweeps.touch_from_outside(i);
  }
  cell_updates = sweeps.updates() + passes * n;
  full_passes = passes;
  // Tile sweeps counted in whole-grid sweeps, plus the full passes.
  iterations = (sweeps.swept() + n - 1) / n + passes;
}
}  // namespace

std::int64_t tile_sweeps(const MoveCosts& mc, const std::vector<Index>& seeds, double* v) {
  return mc.general ? tile_sweeps_with<true>(mc, seeds, v) : tile_sweeps_with<false>(mc, seeds, v);
}

void value_iteration(const MoveCosts& mc, const std::vector<Index>& goals, const std::vector<Index>& seeds, double* v,
                     std::uint8_t* policy, std::int64_t& iterations, std::int64_t& cell_updates,
                     std::int64_t& full_passes) {
  if (mc.general)
    value_iteration_with<true>(mc, goals, seeds, v, policy, iterations, cell_updates, full_passes);
  else
    value_iteration_with<false>(mc, goals, seeds, v, policy, iterations, cell_updates, full_passes);
}

namespace {

// The policy of rows [r0, r1), and the cells a move would still improve.
void policy_rows(const MoveCosts& mc, const double* v, std::uint8_t* policy, Index r0, Index r1,
                 std::vector<std::pair<Index, double>>& improvements) {
  std::vector<double> best(static_cast<std::size_t>(mc.cols)), action(static_cast<std::size_t>(mc.cols));
  const PolicyRow interior_row = policy_row_kernel(mc.general);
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

void policy_pass(const MoveCosts& mc, const std::vector<Index>& goals, double* v, std::uint8_t* policy,
                 std::vector<Index>& improved) {
  // A Jacobi pass: V is only read, and improvements are applied after it, so
  // large grids are split between two threads.
  std::vector<std::pair<Index, double>> parts[2];
  const bool split = mc.rows * mc.cols >= (Index{1} << 18) && max_threads() > 1;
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
  for (Index g : goals) policy[g] = kStay;
}

}  // namespace offroad::detail
