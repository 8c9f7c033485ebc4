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
// Why a cell has no allowed move.
std::string no_move_text(const GridGraph& graph, const char* what, const Cell& cell) {
  return std::string(what) + " " + to_string(cell) + " has no allowed move: every neighbour is an obstacle, off " +
         "the grid or steeper than the " + limit_text(graph.slope_limit());
}

// The status and reason of a route from a start with V = inf: the start or
// the goal blocked or without moves, or no connection between them.
void explain_unreachable(const GridGraph& graph, const Solution& solution, const Cell& start, Route& route) {
  const Index s = graph.index(start), g = graph.index(solution.goal);
  if (graph.obstacle(s) != 0) {
    route.status = RouteStatus::StartBlocked;
    route.reason = "start " + to_string(start) + " is on an obstacle cell (code " +
                   std::to_string(int(graph.obstacle(s))) + ")";
  } else if (!graph.is_free(s)) {
    route.status = RouteStatus::StartBlocked;
    route.reason = "start " + to_string(start) + " has no finite elevation";
  } else if (graph.moves(s) == 0) {
    route.status = RouteStatus::StartBlocked;
    route.reason = no_move_text(graph, "start", start);
  } else if (!graph.is_free(g)) {
    route.status = RouteStatus::GoalBlocked;
    route.reason = "goal " + to_string(solution.goal) +
                   (graph.obstacle(g) != 0 ? " is on an obstacle cell (code " + std::to_string(int(graph.obstacle(g))) + ")"
                                           : std::string(" has no finite elevation")) +
                   ": nothing can reach it";
  } else if (graph.moves(g) == 0) {
    route.status = RouteStatus::GoalBlocked;
    route.reason = no_move_text(graph, "goal", solution.goal);
  } else {
    route.status = RouteStatus::NoConnection;
    route.reason = "no connection from start " + to_string(start) + " to goal " + to_string(solution.goal) +
                   " under the " + limit_text(graph.slope_limit()) +
                   ": they lie in different regions of the allowed moves";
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
  route.cost += mc.cost(rise, a - 1);  // the solvers' C, so the sum is V(start)
  route.length_m += d;
  slope_length += deg * d;
  route.max_slope_deg = std::max(route.max_slope_deg, deg);
  if (dz > 0) route.elevation_gain_m += dz; else route.elevation_loss_m -= dz;
  route.actions.push_back(a);
  route.cells.push_back(graph.cell(j));
}

// The route along the policy from start (V(start) finite) to the goal, with its metrics.
void walk_policy(const GridGraph& graph, const Solution& solution, const Cell& start, Route& route) {
  const Index g = graph.index(solution.goal);
  route.status = RouteStatus::Reachable;
  const detail::MoveCosts mc(graph, solution.weights);
  double slope_length = 0.0;
  Index i = graph.index(start);
  route.cells.push_back(start);
  while (i != g) {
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
}

CostWeights resolve_weights(const GridGraph& graph, const WeightSpec& spec) {
  if (spec.rule == WeightRule::Explicit) {
    validate(spec.weights);
    return spec.weights;
  }
  const char* rule = spec.rule == WeightRule::Paper ? "paper" : "balanced";
  if (!graph.edge_stats_current()) {
    throw Error(std::string("weights='") + rule + "' averages over the allowed moves, and cells of this graph " +
                "changed after its edge statistics were computed; call GridGraph::recompute_edge_stats() first, or " +
                "give explicit weights (replanning keeps the weights of its first solve)");
  }
  const EdgeStats& st = graph.edge_stats();
  if (st.count == 0) {
    throw Error(std::string("weights='") + rule + "' averages over the allowed moves, and no move is allowed anywhere on " +
                "the grid under " + limit_text(graph.slope_limit()) + "; give explicit weights");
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


Solution solve(const GridGraph& graph, const Cell& goal, const CostWeights& weights, Method method) {
  validate_cell(graph.rows(), graph.cols(), goal, "goal");
  const Index g = graph.index(goal);
  if (graph.obstacle(g) != 0) {
    throw std::invalid_argument("goal " + to_string(goal) + " is on an obstacle cell (code " +
                                std::to_string(int(graph.obstacle(g))) + "); choose a free cell");
  }
  if (!graph.is_free(g)) throw std::invalid_argument("goal " + to_string(goal) + " has no finite elevation");
  validate(weights);

  const detail::MoveCosts mc(graph, weights);
  Solution s;
  s.values.setConstant(graph.rows(), graph.cols(), kInf);
  s.values.data()[g] = 0.0;
  s.policy.setZero(graph.rows(), graph.cols());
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
  s.goal = goal;
  s.slope_limit = graph.slope_limit();
  s.method = method;
  return s;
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
