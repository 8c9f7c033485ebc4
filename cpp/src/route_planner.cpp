#include "offroad/route_planner.hpp"

#include "offroad/errors.hpp"

#include "detail/bellman.hpp"
#include "detail/format.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace offroad {

using detail::num;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

std::string limit_text(double slope_limit) {
  return "slope limit " + num(slope_limit) + " (" + num(std::atan(slope_limit) * kRadToDeg) + " deg)";
}
std::string angle_text(double tangent) { return num(tangent) + " (" + num(std::atan(tangent) * kRadToDeg) + " deg)"; }
// The graph's limits, as the messages name them.
std::string limits_text(const GridGraph& graph) {
  if (!graph.general()) return limit_text(graph.slope_limit());
  const SlopeLimits& l = graph.limits();
  std::string out = "climb limit " + angle_text(l.climb) + ", descent limit " + angle_text(l.descent);
  if (!std::isinf(l.side)) out += " and side-slope limit " + angle_text(l.side);
  return out;
}
// Whether any move leads out of cell i (`into` false) or into it (true).
bool has_move(const GridGraph& graph, Index i, bool into) {
  if (!into || !graph.general()) return graph.moves(i) != 0;  // symmetric: the same moves both ways
  const Cell c = graph.cell(i);
  for (int a = 1; a <= 8; ++a) {
    const auto k = static_cast<std::size_t>(a - 1);
    const Cell n{c.row + kMoveRow[k], c.col + kMoveCol[k]};
    if (graph.contains(n) && graph.allowed(graph.index(n), opposite_action(a))) return true;  // the move back
  }
  return false;
}

// Why a cell has no allowed move (out of it, or `into` it: the goal's); on a
// general graph, what blocks each move.
std::string no_move_text(const GridGraph& graph, const char* what, const Cell& cell, bool into = false) {
  const std::string head = std::string(what) + " " + to_string(cell) + " has no allowed move" +
                           (into && graph.general() ? " into it" : "") + ": ";
  if (!graph.general())
    return head + "every neighbour is an obstacle, off the grid or steeper than the " + limits_text(graph);
  const Index i = graph.index(cell);
  const SlopeLimits& l = graph.limits();
  int blocked = 0, climb = 0, descent = 0, side = 0;
  double max_side = 0.0;
  for (int a = 1; a <= 8; ++a) {
    const Cell n{cell.row + kMoveRow[static_cast<std::size_t>(a - 1)], cell.col + kMoveCol[static_cast<std::size_t>(a - 1)]};
    if (!graph.contains(n) || !graph.is_free(graph.index(n))) {
      ++blocked;
      continue;
    }
    const double dz = graph.elevation(graph.index(n)) - graph.elevation(i), s = (into ? -dz : dz) / graph.length(a);
    const double ss = graph.side_slope(i, a);
    max_side = std::max(max_side, ss);
    if (ss > l.side) ++side;
    if (s > l.climb) ++climb; else if (-s > l.descent) ++descent;
  }
  std::string out = head + std::to_string(blocked) + " of its 8 neighbours are obstacles or off the grid, " +
                    std::to_string(climb) + " moves climb beyond the climb limit " + angle_text(l.climb) + ", " +
                    std::to_string(descent) + " descend beyond the descent limit " + angle_text(l.descent);
  if (!std::isinf(l.side)) {
    out += ", " + std::to_string(side) + " cross a side slope beyond the side-slope limit " + angle_text(l.side) +
           " (the steepest side slope here is " + num(std::atan(max_side) * kRadToDeg) + " deg)";
  }
  return out;
}

// The status and reason of a route from a start with V = inf: the start or
// the goal blocked or without moves, or no connection between them.
void explain_unreachable(const GridGraph& graph, const Solution& solution, const Cell& start, Route& route) {
  const Index s = graph.index(start), g = graph.index(solution.goal);
  std::vector<Index> distinct;  // a goal given twice is one goal
  distinct.reserve(solution.goals.size());
  for (const Cell& c : solution.goals) distinct.push_back(graph.index(c));
  std::sort(distinct.begin(), distinct.end());
  distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
  const std::size_t goals = std::max<std::size_t>(1, distinct.size());
  if (graph.obstacle(s) != 0) {
    route.status = RouteStatus::StartBlocked;
    route.reason = "start " + to_string(start) + " is on an obstacle cell (code " +
                   std::to_string(int(graph.obstacle(s))) + ")";
  } else if (!graph.is_free(s)) {
    route.status = RouteStatus::StartBlocked;
    route.reason = "start " + to_string(start) + " has no finite elevation";
  } else if (!has_move(graph, s, false)) {
    route.status = RouteStatus::StartBlocked;
    route.reason = no_move_text(graph, "start", start);
  } else if (goals > 1) {
    bool any_move = false;
    for (Index c : distinct) any_move = any_move || has_move(graph, c, true);
    route.status = any_move ? RouteStatus::NoConnection : RouteStatus::GoalBlocked;
    route.reason = any_move ? "no connection from start " + to_string(start) + " to any of the " +
                                  std::to_string(goals) + " goals under the " + limits_text(graph) +
                                  ": the start lies in a region of the allowed moves that holds none of them"
                            : "none of the " + std::to_string(goals) + " goals has an allowed move under the " +
                                  limits_text(graph) + ": nothing can reach them";
  } else if (!graph.is_free(g)) {
    route.status = RouteStatus::GoalBlocked;
    route.reason = "goal " + to_string(solution.goal) +
                   (graph.obstacle(g) != 0 ? " is on an obstacle cell (code " + std::to_string(int(graph.obstacle(g))) + ")"
                                           : std::string(" has no finite elevation")) +
                   ": nothing can reach it";
  } else if (!has_move(graph, g, true)) {
    route.status = RouteStatus::GoalBlocked;
    route.reason = no_move_text(graph, "goal", solution.goal, true);
  } else {
    route.status = RouteStatus::NoConnection;
    route.reason = "no connection from start " + to_string(start) + " to goal " + to_string(solution.goal) +
                   " under the " + limits_text(graph) +
                   (graph.general() ? std::string(": no sequence of allowed moves leads from the start to the goal "
                                                  "(with these limits a move may be allowed one way only)")
                                    : std::string(": they lie in different regions of the allowed moves"));
  }
}

// The policy's action at i, checked: an allowed move to a cell of lower value
// (and a route no longer than the grid has cells).
std::uint8_t checked_action(const GridGraph& graph, const Solution& solution, Index i, const Route& route) {
  const double* v = solution.values.data();
  const std::uint8_t a = solution.policy.data()[i];
  if (a < 1 || a > 8 || !graph.allowed(i, a)) {
    throw std::logic_error("internal error: policy " + std::to_string(int(a)) + " at " + to_string(graph.cell(i)) +
                           " on a route with finite value");
  }
  const Index j = i + graph.offset(a);
  if (!(v[j] < v[i]) || route.cells.size() > static_cast<std::size_t>(graph.size())) {
    // A move costs at least alpha_d * min(dx, dy); once V is 2^52 times that, adding a move can round to
    // nothing, and V no longer orders the cells: weights out of any useful range, not a solver fault.
    const double least = solution.weights.alpha_d * std::min(graph.dx(), graph.dy());
    if (v[i] >= least * 0x1p52) {
      throw Error("the costs cannot be followed at " + to_string(graph.cell(i)) + ": V = " + num(v[i]) +
                  " is more than 2^52 times the cheapest move (alpha_d * min(dx, dy) = " + num(least) +
                  "), so a move's cost rounds away. The slope term outweighs the distance term by too much "
                  "(alpha_m = " + num(solution.weights.alpha_m) + ", alpha_d = " + num(solution.weights.alpha_d) +
                  ", climb_factor = " + num(solution.weights.climb_factor) + ", descent_factor = " +
                  num(solution.weights.descent_factor) + "); use weights and factors within a few orders of "
                  "magnitude of each other");
    }
    throw std::logic_error("internal error: the policy does not descend at " + to_string(graph.cell(i)));
  }
  return a;
}

// Move a from i to j appended to the route and its metrics (slope_length: the sum of slope [deg] x length).
void add_move(const GridGraph& graph, const detail::MoveCosts& mc, Index i, Index j, std::uint8_t a, Route& route,
              double& slope_length) {
  const double zi = graph.elevation(i), zj = graph.elevation(j), dz = zj - zi, d = graph.length(a);
  const double rise = detail::move_rise(zi, zj);
  const double deg = std::atan(rise / d) * kRadToDeg;
  route.cost += mc.any_move(a - 1, i, zi, zj).cost;  // the solvers' C, so the sum is V(start)
  route.max_side_slope_deg = std::max(route.max_side_slope_deg, std::atan(graph.side_slope(i, a)) * kRadToDeg);
  route.length_m += d;
  slope_length += deg * d;
  route.max_slope_deg = std::max(route.max_slope_deg, deg);
  if (dz > 0) route.elevation_gain_m += dz; else route.elevation_loss_m -= dz;
  route.actions.push_back(a);
  route.cells.push_back(graph.cell(j));
}

// The route along the policy from start (V(start) finite) to the goal, with its metrics.
void walk_policy(const GridGraph& graph, const Solution& solution, const Cell& start, Route& route) {
  route.status = RouteStatus::Reachable;
  const detail::MoveCosts mc(graph, solution.weights);
  double slope_length = 0.0;
  Index i = graph.index(start);
  route.cells.push_back(start);
  const std::uint8_t* policy = solution.policy.data();
  while (policy[i] != kStay) {  // a goal: the policy stays there (V = 0), and only there
    const std::uint8_t a = checked_action(graph, solution, i, route);
    const Index j = i + graph.offset(a);
    add_move(graph, mc, i, j, a, route, slope_length);
    i = j;
  }
  route.mean_slope_deg = route.length_m > 0.0 ? slope_length / route.length_m : 0.0;
}

}  // namespace

void validate(const CostWeights& w) {
  if (!(std::isfinite(w.alpha_m) && w.alpha_m >= 0.0)) {
    throw std::invalid_argument("alpha_m (slope weight) must be finite and >= 0, got " + num(w.alpha_m) +
                                "; a negative slope weight rewards climbing");
  }
  if (!(std::isfinite(w.alpha_d) && w.alpha_d > 0.0)) {
    throw std::invalid_argument("alpha_d (distance weight) must be finite and > 0, got " + num(w.alpha_d) +
                                "; without a positive distance cost, flat moves are free and routes can cycle");
  }
  if (!(std::isfinite(w.climb_factor) && w.climb_factor >= 0.0)) {
    throw std::invalid_argument("climb_factor must be finite and >= 0, got " + num(w.climb_factor));
  }
  if (!(std::isfinite(w.descent_factor) && w.descent_factor >= 0.0)) {
    throw std::invalid_argument("descent_factor must be finite and >= 0, got " + num(w.descent_factor));
  }
}

namespace {
CostWeights resolve_rule(const EdgeStats& st, double slope_limit, const WeightSpec& spec);
}

CostWeights resolve_weights(const GridGraph& graph, const WeightSpec& spec) {
  if (spec.rule == WeightRule::Explicit) {
    validate(spec.weights);
    return spec.weights;
  }
  const char* rule = spec.rule == WeightRule::Paper ? "paper" : "balanced";
  if (graph.general() && graph.edge_stats_current() && graph.edge_stats().count == 0) {
    throw Error(std::string("weights='") + rule + "' averages over the allowed moves, and no move is allowed " +
                "anywhere on the grid under the " + limits_text(graph) + "; give explicit weights");
  }
  if (!graph.edge_stats_current()) {
    throw Error(std::string("weights='") + rule + "' averages over the allowed moves, and cells of this graph " +
                "changed after its edge statistics were computed; call GridGraph::recompute_edge_stats() first, or " +
                "give explicit weights (replanning keeps the weights of its first solve)");
  }
  return resolve_weights(graph.edge_stats(), graph.slope_limit(), spec);
}

CostWeights resolve_weights(const EdgeStats& st, double slope_limit, const WeightSpec& spec) {
  if (spec.rule == WeightRule::Explicit) {
    validate(spec.weights);
    return spec.weights;
  }
  CostWeights w = resolve_rule(st, slope_limit, spec);
  w.climb_factor = spec.weights.climb_factor;
  w.descent_factor = spec.weights.descent_factor;
  validate(w);
  return w;
}

namespace {
CostWeights resolve_rule(const EdgeStats& st, double slope_limit, const WeightSpec& spec) {
  const char* rule = spec.rule == WeightRule::Paper ? "paper" : "balanced";
  if (st.count == 0) {
    throw Error(std::string("weights='") + rule + "' averages over the allowed moves, and no move is allowed anywhere on " +
                "the grid under " + limit_text(slope_limit) + "; give explicit weights");
  }
  CostWeights w;
  if (spec.rule == WeightRule::Balanced) {
    // alpha_m * mbar = alpha_d * dbar = 1/2. On a grid whose allowed moves are
    // all level the slope term is zero anyway; alpha_m = 0 then.
    w.alpha_m = st.mean_slope > 0.0 ? 0.5 / st.mean_slope : 0.0;
    w.alpha_d = 0.5 / st.mean_length;
    validate(w);
    return w;
  }
  // The paper: [mbar dbar; 1 1] [alpha_m; alpha_d] = [1; 1].
  const double mbar = st.mean_slope, dbar = st.mean_length;
  if (dbar == mbar) {
    throw Error("weights='paper' is singular here: mean slope equals mean move length (" + num(dbar) +
                "); use weights='balanced' or explicit weights");
  }
  w.alpha_m = (dbar - 1.0) / (dbar - mbar);
  w.alpha_d = 1.0 - w.alpha_m;
  if (!(w.alpha_m >= 0.0 && w.alpha_d > 0.0)) {
    throw Error("weights='paper' gives alpha_m = " + num(w.alpha_m) + ", alpha_d = " + num(w.alpha_d) +
                " on this grid (mean allowed move " + num(dbar) + " m, mean slope " + num(mbar) +
                "). The paper's rule depends on the length unit: with a mean move under 1 m it rewards slope, "
                "and it never gives both weights > 0 unless the mean move exceeds 1 m. Use weights='balanced' "
                "(unit-free) or explicit (alpha_m, alpha_d)");
  }
  return w;
}
}  // namespace


Solution solve(const GridGraph& graph, const Cell& goal, const CostWeights& weights, Method method) {
  return solve(graph, std::vector<Cell>{goal}, weights, method);
}

namespace {

// The goals' cell indices, each once, after checking every goal (naming it, and its index when there are several).
std::vector<Index> goal_indices(const GridGraph& graph, const std::vector<Cell>& goals) {
  if (goals.empty()) throw std::invalid_argument("no goal given: expected at least one (row, col)");
  std::vector<Index> out;
  out.reserve(goals.size());
  for (std::size_t k = 0; k < goals.size(); ++k) {
    const Cell& goal = goals[k];
    const std::string name = goals.size() == 1 ? "goal" : "goal " + std::to_string(k);
    validate_cell(graph.rows(), graph.cols(), goal, name.c_str());
    const Index g = graph.index(goal);
    if (graph.obstacle(g) != 0) {
      throw std::invalid_argument(name + " " + to_string(goal) + " is on an obstacle cell (code " +
                                  std::to_string(int(graph.obstacle(g))) + "); choose a free cell");
    }
    if (!graph.is_free(g)) throw std::invalid_argument(name + " " + to_string(goal) + " has no finite elevation");
    out.push_back(g);
  }
  std::sort(out.begin(), out.end());  // each once (a mask of many goals: no quadratic search)
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

}  // namespace

Solution solve(const GridGraph& graph, const std::vector<Cell>& goals, const CostWeights& weights, Method method) {
  const std::vector<Index> g = goal_indices(graph, goals);
  validate(weights);

  const detail::MoveCosts mc(graph, weights);
  Solution s;
  // huge pages for the grid-sized results, asked for before they are first written
  s.values.resize(graph.rows(), graph.cols());
  advise_huge_pages(s.values.data(), sizeof(double) * static_cast<std::size_t>(s.values.size()));
  s.values.setConstant(kInf);
  for (Index i : g) s.values.data()[i] = 0.0;
  s.policy.resize(graph.rows(), graph.cols());
  advise_huge_pages(s.policy.data(), static_cast<std::size_t>(s.policy.size()));
  s.policy.setZero();
  double* values = s.values.data();
  std::uint8_t* policy = s.policy.data();
  if (method == Method::ValueIteration) {
    detail::value_iteration(mc, g, values, policy, s.iterations, s.cell_updates, s.full_passes);
  } else {
    detail::dijkstra(mc, g, values, s.iterations, s.cell_updates);
    std::vector<Index> improved;
    detail::policy_pass(mc, g, values, policy, improved);
    s.full_passes = 1;
    if (!improved.empty()) {
      throw std::logic_error("internal error: Dijkstra left " + std::to_string(improved.size()) +
                             " cells off the Bellman fixed point, first " + to_string(graph.cell(improved.front())));
    }
  }
  s.weights = weights;
  s.goal = goals.front();
  s.goals = goals;
  s.slope_limit = graph.slope_limit();
  s.method = method;
  s.general_kernel = mc.general;
  return s;
}

Eigen::Matrix<std::int32_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> nearest_goal(const Solution& solution,
                                                                                         const GridGraph& graph) {
  using Labels = Eigen::Matrix<std::int32_t, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  constexpr std::int32_t kUnknown = -2, kNone = -1;
  Labels out = Labels::Constant(graph.rows(), graph.cols(), kUnknown);
  std::int32_t* label = out.data();
  for (std::size_t k = solution.goals.size(); k-- > 0;) {  // backwards: a goal given twice keeps its first index
    label[graph.index(solution.goals[k])] = static_cast<std::int32_t>(k);
  }
  const std::uint8_t* policy = solution.policy.data();
  std::vector<Index> path;
  for (Index start = 0; start < graph.size(); ++start) {
    if (label[start] != kUnknown) continue;
    // down the policy to a cell already labelled (a goal at the latest), then the label back up the path
    Index i = start;
    path.clear();
    while (label[i] == kUnknown) {
      const std::uint8_t a = policy[i];
      if (a < 1 || a > 8) {
        label[i] = kNone;  // unreachable (0) or a goal not listed (cannot happen: goals are labelled)
        break;
      }
      path.push_back(i);
      i += graph.offset(a);
    }
    for (Index j : path) label[j] = label[i];
  }
  return out;
}

const char* to_string(RouteStatus status) {
  switch (status) {
    case RouteStatus::Reachable: return "reachable";
    case RouteStatus::StartBlocked: return "start_blocked";
    case RouteStatus::GoalBlocked: return "goal_blocked";
    case RouteStatus::NoConnection: return "no_connection";
  }
  return "unknown";
}

Route follow_policy(const GridGraph& graph, const Solution& solution, const Cell& start) {
  validate_cell(graph.rows(), graph.cols(), start, "start");
  if (solution.values.rows() != graph.rows() || solution.values.cols() != graph.cols()) {
    throw std::invalid_argument("solution is for a " + std::to_string(solution.values.rows()) + " x " +
                                std::to_string(solution.values.cols()) + " grid, the graph is " +
                                std::to_string(graph.rows()) + " x " + std::to_string(graph.cols()));
  }
  Route route;
  if (!std::isfinite(solution.values.data()[graph.index(start)]))
    explain_unreachable(graph, solution, start, route);
  else
    walk_policy(graph, solution, start, route);
  return route;
}

}  // namespace offroad
