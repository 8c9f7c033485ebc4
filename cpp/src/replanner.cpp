// Incremental repair of the value function after cells change state, and the
// Replanner that keeps a graph and its solution up to date.
//
// Why the repair equals a full solve bit for bit: every solver evaluates a
// move with detail/move.hpp (a candidate is cost + V(next)), and floating
// point addition is monotonic, so the Bellman equation
// V(s) = min_a fl(C(s, a) + V(s_a)), V(goal) = 0, has one solution (each cost
// is > 0, so any solution's policy chains descend to the goal, which pins
// every value to the best chain's rounded sum). The repair starts from an
// upper bound of that solution: cells whose old optimal chain avoids the newly
// blocked cells keep a value some chain still reaches, the others start at
// +inf. It then only lowers values, each time to a sum some chain reaches,
// until no move improves any cell. Such a V is the solution: it is at most the
// best chain's sum (by induction along that chain) and at least it (it is
// always reached by some chain). Which solver found the solution, and in which
// order the cells were lowered, does not matter.

#include "offroad/replanner.hpp"

#include "offroad/errors.hpp"

#include "detail/bellman.hpp"
#include "detail/format.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <utility>

namespace offroad {

namespace detail {

// Scratch space of the repair, kept by a Replanner between repairs. `mark`
// stays all zero between repairs: only the entries a repair sets are cleared.
struct RepairWorkspace {
  static constexpr std::uint8_t kWritten = 1;  // V written by this repair (old value in `touched`)
  static constexpr std::uint8_t kPolicy = 2;   // action queued for recomputation
  std::vector<std::uint8_t> mark;
  std::vector<std::pair<Index, double>> touched;  // cell, value before the repair
  std::vector<Index> policy_cells;
  std::vector<std::pair<double, Index>> heap;
  std::vector<std::pair<double, Index>> seeds;
  std::vector<std::vector<std::pair<double, Index>>> buckets;

  void prepare(Index n) {
    if (static_cast<Index>(mark.size()) != n) mark.assign(static_cast<std::size_t>(n), 0);
    touched.clear();
    policy_cells.clear();
    heap.clear();
  }
  void clear_marks() {
    for (const auto& t : touched) mark[static_cast<std::size_t>(t.first)] = 0;
    for (Index i : policy_cells) mark[static_cast<std::size_t>(i)] = 0;
  }
  void clear_all() { std::fill(mark.begin(), mark.end(), std::uint8_t{0}); }
};

}  // namespace detail

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string percent(double part, double whole) { return detail::num(100.0 * part / whole) + " %"; }

// The action (1..8) that moves back along move k (= action - 1): E <-> W, NE <-> SW, N <-> S, NW <-> SE.
constexpr int opposite_action(int k) { return ((k + 4) & 7) + 1; }

void full_solve(const GridGraph& graph, Solution& solution, RepairStats& st, std::string reason) {
  const Cell goal = solution.goal;
  const CostWeights w = solution.weights;
  const Method method = solution.method;
  const Index g = graph.index(goal);
  st.mode = RepairMode::FullSolve;
  st.reason = std::move(reason);
  if (!graph.is_free(g)) {  // nothing can reach a blocked goal
    solution.values.setConstant(graph.rows(), graph.cols(), kInf);
    solution.policy.setZero(graph.rows(), graph.cols());
    solution.iterations = solution.cell_updates = solution.full_passes = 0;
    return;
  }
  solution = solve(graph, goal, w, method);
}

RepairStats repair_with(const GridGraph& graph, Solution& solution, const std::vector<Index>& changed,
                        const RepairOptions& options, detail::RepairWorkspace& ws) {
  using WS = detail::RepairWorkspace;
  const auto t0 = Clock::now();
  validate(options);
  const Index n = graph.size();
  if (solution.values.rows() != graph.rows() || solution.values.cols() != graph.cols() ||
      solution.policy.rows() != graph.rows() || solution.policy.cols() != graph.cols()) {
    throw std::invalid_argument("solution is for a " + std::to_string(solution.values.rows()) + " x " +
                                std::to_string(solution.values.cols()) + " grid, the graph is " +
                                std::to_string(graph.rows()) + " x " + std::to_string(graph.cols()));
  }
  RepairStats st;
  for (Index i : changed) {
    if (!(i >= 0 && i < n))
      throw std::invalid_argument("changed cell index " + std::to_string(i) + " is off the grid of " +
                                  std::to_string(graph.rows()) + " x " + std::to_string(graph.cols()) + " cells");
    (graph.is_free(i) ? st.freed : st.blocked) += 1;
  }
  if (changed.empty()) {
    st.seconds = seconds_since(t0);
    return st;
  }
  const Index g = graph.index(solution.goal);
  double* v = solution.values.data();
  std::uint8_t* policy = solution.policy.data();
  const double budget = options.max_fraction * static_cast<double>(n);
  auto fall_back = [&](std::string reason) {
    ws.clear_all();
    ws.prepare(n);
    full_solve(graph, solution, st, std::move(reason));
    st.seconds = seconds_since(t0);
    return st;
  };
  if (!graph.is_free(g))
    return fall_back("the goal " + to_string(solution.goal) + " is blocked: no cell can reach it");
  if (v[g] != 0.0) return fall_back("the goal " + to_string(solution.goal) + " was blocked before");
  if (options.max_fraction == 0.0) return fall_back("max_fraction is 0: every change is solved again");

  ws.prepare(n);
  const Index rows = graph.rows(), cols = graph.cols();
  auto write = [&](Index i) {  // first write of V(i) in this repair: keep the old value
    if (!(ws.mark[static_cast<std::size_t>(i)] & WS::kWritten)) {
      ws.mark[static_cast<std::size_t>(i)] |= WS::kWritten;
      ws.touched.emplace_back(i, v[i]);
    }
  };

  // 1. The cells whose policy chain runs through a newly blocked cell: the
  // subtrees of the policy tree below those cells, found by walking the policy
  // backwards (a neighbour belongs if its action points at a member).
  for (Index i : changed)
    if (!graph.is_free(i) && std::isfinite(v[i])) write(i);
  for (std::size_t q = 0; q < ws.touched.size(); ++q) {
    const Index j = ws.touched[q].first, r = j / cols, c = j % cols;
    for (int k = 0; k < 8; ++k) {
      const Index ri = r + kMoveRow[static_cast<std::size_t>(k)], ci = c + kMoveCol[static_cast<std::size_t>(k)];
      if (ri < 0 || ri >= rows || ci < 0 || ci >= cols) continue;
      const Index i = ri * cols + ci;
      if (policy[i] == opposite_action(k)) write(i);  // i's move leads back to j
    }
    if (static_cast<double>(ws.touched.size()) > budget) {
      st.reset = static_cast<std::int64_t>(ws.touched.size());  // as far as the walk got
      return fall_back("the newly blocked cells lie on the optimal routes of more than " +
                       std::to_string(static_cast<std::int64_t>(budget)) + " cells (max_fraction " +
                       detail::num(options.max_fraction) + " = " + percent(budget, static_cast<double>(n)) +
                       " of the grid)");
    }
  }
  st.reset = static_cast<std::int64_t>(ws.touched.size());
  for (const auto& t : ws.touched) v[t.first] = kInf;

  // 2. Seeds: each reset cell and each freed cell gets its best move from the
  // values as they stand (upper bounds: every one is reached by some chain).
  // The best moves are computed first and written after, so that each reads
  // the values as they stand: reset cells in the interior of the subtree stay
  // at +inf (their turn comes when the propagation reaches them) and the
  // propagation starts from the subtree's boundary only.
  const detail::MoveCosts mc(graph, solution.weights);
  std::vector<std::pair<double, Index>>& seeds = ws.seeds;
  seeds.clear();
  auto seed = [&](Index i) {
    std::uint8_t action;
    const double best = detail::best_move(mc, v, i / cols, i % cols, action);
    if (best < v[i]) seeds.emplace_back(best, i);
  };
  // Only reset cells with a neighbour outside the subtree can have a finite best move now.
  auto on_boundary = [&](Index j) {
    const Index r = j / cols, c = j % cols;
    for (int k = 0; k < 8; ++k) {
      const Index ri = r + kMoveRow[static_cast<std::size_t>(k)], ci = c + kMoveCol[static_cast<std::size_t>(k)];
      if (ri >= 0 && ri < rows && ci >= 0 && ci < cols && !(ws.mark[static_cast<std::size_t>(ri * cols + ci)] & WS::kWritten))
        return true;
    }
    return false;
  };
  for (std::size_t q = 0, m = ws.touched.size(); q < m; ++q)
    if (on_boundary(ws.touched[q].first)) seed(ws.touched[q].first);
  for (Index i : changed)
    if (graph.is_free(i)) seed(i);
  for (const auto& [best, i] : seeds) {
    if (best < v[i]) {  // (a freed cell listed twice is seeded once)
      write(i);
      v[i] = best;
    }
  }

  // 3. Dijkstra from the seeds, lowering values until no move improves any
  // cell. Candidates are formed as in the solvers: cost + V(next), with
  // C(j, i) == C(i, j) (moves and costs are symmetric). settle(d, i) takes a
  // cell whose value d is final: every later candidate is at least d plus a
  // move. So are the values of its neighbours below d, the only ones that can
  // give its best move or tie with it, so its action is read off here, from
  // the same gather of its moves as the relaxation (which, branch-free, finds
  // the neighbours this value lowers).
  auto settle = [&](double d, Index i, auto&& push) {
    detail::CellMoves m;
    detail::evaluate_moves(mc, v, i / cols, i % cols, m);
    const double best = detail::min8(m.candidate);
    unsigned lowered = 0;
    for (int k = 0; k < 8; ++k) lowered |= static_cast<unsigned>(detail::candidate(m.cost[k], d) < m.next[k]) << k;
    policy[i] = static_cast<std::uint8_t>(detail::lowest_action<int>(m.candidate, best));
    if (!(ws.mark[static_cast<std::size_t>(i)] & WS::kPolicy)) {
      ws.mark[static_cast<std::size_t>(i)] |= WS::kPolicy;
      ws.policy_cells.push_back(i);
    }
    st.relaxed += __builtin_popcount(m.allowed);
    for (unsigned bits = lowered & m.allowed; bits != 0; bits &= bits - 1) {
      const int k = __builtin_ctz(bits);
      const Index j = i + mc.offset[static_cast<std::size_t>(k)];
      const double value = detail::candidate(m.cost[k], d);
      write(j);
      v[j] = value;
      push(value, j);
    }
  };
  const auto over_budget = [&] { return static_cast<double>(++st.settled) > budget; };
  bool exceeded = false;
  // Every move costs at least alpha_d * min(dx, dy). In buckets of half that
  // width (Dial's algorithm), a settled cell's candidates land at least one
  // bucket further on, so the cells of a bucket are final when it is reached,
  // in any order: no heap. The buckets form a ring as wide as the dearest
  // move; the seeds, spread over any range, are sorted and fed in as the
  // ring reaches them. Without a slope limit a move can cost without bound:
  // then a binary heap.
  double dearest = 0.0;
  for (int k = 0; k < 8; ++k) dearest = std::max(dearest, mc.cost(mc.rise_limit[static_cast<std::size_t>(k)], k));
  const double width = 0.5 * solution.weights.alpha_d * std::min(graph.dx(), graph.dy());
  const double span = dearest / width + 2.0;
  if (!seeds.empty() && span < 65536.0) {
    std::sort(seeds.begin(), seeds.end());
    std::size_t ring = 4;
    while (static_cast<double>(ring) < span + 1.0) ring *= 2;
    auto& buckets = ws.buckets;
    if (buckets.size() < ring) buckets.resize(ring);
    const std::size_t mask = ring - 1;
    const double base = seeds.front().first, inv = 1.0 / width;
    const auto bucket_of = [&](double value) { return static_cast<std::size_t>((value - base) * inv); };
    std::size_t live = 0, cur = 0, next_seed = 0;
    const auto push = [&](double value, Index j) {
      buckets[bucket_of(value) & mask].emplace_back(value, j);
      ++live;
    };
    for (;;) {
      while (next_seed < seeds.size() && bucket_of(seeds[next_seed].first) <= cur) {
        push(seeds[next_seed].first, seeds[next_seed].second);
        ++next_seed;
      }
      auto& bucket = buckets[cur & mask];
      if (bucket.empty()) {
        if (live == 0) {
          if (next_seed == seeds.size()) break;
          cur = bucket_of(seeds[next_seed].first);
        } else {
          ++cur;
        }
        continue;
      }
      for (std::size_t q = 0; q < bucket.size() && !exceeded; ++q) {
        const auto [d, i] = bucket[q];
        if (d > v[i]) continue;  // stale entry
        if (over_budget()) exceeded = true;
        else settle(d, i, push);
      }
      live -= bucket.size();
      bucket.clear();
      if (exceeded) break;
      ++cur;
    }
    if (exceeded)
      for (auto& b : buckets) b.clear();
  } else {
    std::vector<std::pair<double, Index>>& heap = ws.heap;  // a binary min-heap on (value, cell)
    const std::greater<> later;
    const auto push = [&](double value, Index j) {
      heap.emplace_back(value, j);
      std::push_heap(heap.begin(), heap.end(), later);
    };
    for (const auto& [best, i] : seeds) push(best, i);
    while (!heap.empty() && !exceeded) {
      std::pop_heap(heap.begin(), heap.end(), later);
      const auto [d, i] = heap.back();
      heap.pop_back();
      if (d > v[i]) continue;  // stale entry
      if (over_budget()) exceeded = true;
      else settle(d, i, push);
    }
    heap.clear();
  }
  if (exceeded) {
    return fall_back("the repair settled more than " + percent(budget, static_cast<double>(n)) +
                     " of the grid (max_fraction " + detail::num(options.max_fraction) + ")");
  }

  // 4. The actions of the other cells whose value or moves may have changed:
  // the cells written but not settled (back at +inf), the changed cells, and
  // the neighbours of both (ties to the lowest action, as in the solvers'
  // closing pass).
  const std::size_t settled_cells = ws.policy_cells.size();
  auto queue_policy = [&](Index i) {
    const Index r = i / cols, c = i % cols;
    for (Index rr = std::max<Index>(0, r - 1); rr <= std::min(rows - 1, r + 1); ++rr)
      for (Index cc = std::max<Index>(0, c - 1); cc <= std::min(cols - 1, c + 1); ++cc) {
        const Index j = rr * cols + cc;
        if (!(ws.mark[static_cast<std::size_t>(j)] & WS::kPolicy)) {
          ws.mark[static_cast<std::size_t>(j)] |= WS::kPolicy;
          ws.policy_cells.push_back(j);
        }
      }
  };
  for (const auto& t : ws.touched) queue_policy(t.first);
  for (Index i : changed) queue_policy(i);
  for (std::size_t q = settled_cells; q < ws.policy_cells.size(); ++q) {
    const Index i = ws.policy_cells[q];
    std::uint8_t action;
    detail::best_move(mc, v, i / cols, i % cols, action);
    policy[i] = action;
  }
  policy[g] = kStay;
  st.policy_updates = static_cast<std::int64_t>(ws.policy_cells.size());
  for (const auto& t : ws.touched)
    if (!(v[t.first] == t.second)) ++st.values_changed;
  ws.clear_marks();
  st.mode = RepairMode::Incremental;
  st.seconds = seconds_since(t0);
  return st;
}

}  // namespace

void validate(const RepairOptions& options) {
  detail::check(options.max_fraction >= 0.0 && options.max_fraction <= 1.0, "RepairOptions", "max_fraction",
                options.max_fraction, "in [0, 1] (a share of the grid's cells)");
}

const char* to_string(RepairMode mode) {
  switch (mode) {
    case RepairMode::Unchanged: return "unchanged";
    case RepairMode::Incremental: return "incremental";
    case RepairMode::FullSolve: return "full_solve";
  }
  return "unknown";
}

RepairStats repair(const GridGraph& graph, Solution& solution, const std::vector<Index>& changed,
                   const RepairOptions& options) {
  detail::RepairWorkspace ws;
  return repair_with(graph, solution, changed, options, ws);
}

Replanner::Replanner(const TerrainGrid& grid, double slope_limit, const Cell& goal, const WeightSpec& weights,
                     Method method, const RepairOptions& options)
    : Replanner(grid.elevation, grid.dx, grid.dy, grid.obstacles, slope_limit, goal, weights, method, options) {}

Replanner::Replanner(const Eigen::Ref<const RowMatrixXd>& elevation, double dx, double dy,
                     const Eigen::Ref<const RowMatrixXu8>& obstacles, double slope_limit, const Cell& goal,
                     const WeightSpec& weights, Method method, const RepairOptions& options)
    : elevation_(elevation),
      graph_(elevation, dx, dy, obstacles, slope_limit),
      method_(method),
      options_(options),
      work_(std::make_unique<detail::RepairWorkspace>()) {
  validate(options_);
  const auto t0 = Clock::now();
  solution_ = solve(graph_, goal, resolve_weights(graph_, weights), method_);
  last_.mode = RepairMode::FullSolve;
  last_.reason = "the first solve";
  last_.seconds = seconds_since(t0);
}

Replanner::~Replanner() = default;
Replanner::Replanner(Replanner&&) noexcept = default;
Replanner& Replanner::operator=(Replanner&&) noexcept = default;

void Replanner::set_options(const RepairOptions& options) {
  validate(options);
  options_ = options;
}

std::uint8_t Replanner::obstacle(const Cell& cell) const {
  validate_cell(graph_.rows(), graph_.cols(), cell, "cell");
  return graph_.obstacle(graph_.index(cell));
}

RepairStats Replanner::update(const std::vector<Cell>& cells, const std::vector<std::uint8_t>& codes) {
  if (cells.size() != codes.size())
    throw std::invalid_argument("cells and codes differ in length: " + std::to_string(cells.size()) + " cells, " +
                                std::to_string(codes.size()) + " codes");
  for (std::size_t k = 0; k < cells.size(); ++k) {
    validate_cell(graph_.rows(), graph_.cols(), cells[k], "cell");
    const double z = elevation_(cells[k].row, cells[k].col);
    if (codes[k] == 0 && !std::isfinite(z))
      throw std::invalid_argument("cannot free cell " + to_string(cells[k]) + ": its elevation is " +
                                  detail::num(z) + ", not a finite number");
  }
  // The state of each listed cell before, then the codes (the last one of a
  // cell listed twice wins), then the cells whose state differs.
  std::vector<std::pair<Index, bool>> before;
  before.reserve(cells.size());
  for (const Cell& c : cells) before.emplace_back(graph_.index(c), graph_.is_free(graph_.index(c)));
  for (std::size_t k = 0; k < cells.size(); ++k)
    graph_.set_cell(before[k].first, codes[k], elevation_.data()[before[k].first]);
  std::sort(before.begin(), before.end());
  std::vector<Index> changed;
  for (std::size_t k = 0; k < before.size(); ++k) {
    if (k > 0 && before[k].first == before[k - 1].first) continue;  // a cell listed twice: same state before
    if (before[k].second != graph_.is_free(before[k].first)) changed.push_back(before[k].first);
  }
  last_ = repair_with(graph_, solution_, changed, options_, *work_);
  return last_;
}

RepairStats Replanner::solve_again() {
  const auto t0 = Clock::now();
  RepairStats st;
  full_solve(graph_, solution_, st, "asked for");
  st.seconds = seconds_since(t0);
  last_ = st;
  return last_;
}

Route Replanner::route(const Cell& start) const { return follow_policy(graph_, solution_, start); }

}  // namespace offroad
