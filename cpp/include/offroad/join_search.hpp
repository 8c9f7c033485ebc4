#pragma once
/// \file join_search.hpp
/// The join search of a replanning car: a hybrid-A* search (after Nav2's Smac
/// Hybrid-A*) in (x, y, heading, direction), forward and in reverse at the
/// minimum turning radius, from the car's pose to a pose on the grid route,
/// ended by an analytic Reeds-Shepp expansion whose last segment is driven
/// forward. The route planner's cost-to-go V is the heuristic.
///
/// Frame: the planner's metric frame of terrain_grid.hpp (GridFrame::metric).

#include "offroad/local_path.hpp"
#include "offroad/reeds_shepp.hpp"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace offroad {

/// The known map the search drives on (views; nothing is copied).
struct JoinMap {
  const std::uint8_t* blocked{nullptr};  ///< rows x cols, row-major; nonzero = known obstacle
  const double* elevation{nullptr};      ///< rows x cols, row-major [m]; NaN = blocked too
  Index rows{0};
  Index cols{0};
  double dx{1.0};  ///< cell size along x (columns) [m]
  double dy{1.0};  ///< cell size along y (rows) [m]
  double slope_limit{std::numeric_limits<double>::infinity()};  ///< largest |dz| / ds; inf = none

  /// The cells in the metric frame.
  GridFrame frame() const { return GridFrame::metric(rows, cols, dx, dy); }
};

struct JoinOptions {
  double turning_radius{0.0};   ///< minimum turning radius [m], > 0
  int start_direction{0};       ///< +1 the car rolls forward, -1 in reverse, 0 at rest (either)
  /// The first segment (in start_direction) is at least this long before a cusp [m] (the braking
  /// distance); when shorter than `step`, the start also has a straight of exactly this length.
  double first_cusp_min{0.0};
  int heading_bins{72};         ///< heading bins of the closed set
  double step{0.0};             ///< primitive arc length [m]; <= 0: 1.5 * max(dx, dy)
  bool allow_reverse{true};
  double reverse_factor{2.0};   ///< cost multiplier of the length driven in reverse (>= 1)
  double cusp_penalty_m{-1.0};  ///< cost alpha_d * this per direction change; < 0: turning_radius
  /// Clearance box half-width [m]; <= 0: 0.1 * min(dx, dy). Halved (up to 6 times) while the start's box
  /// touches a blocked cell: a car passing close by an obstacle's corner keeps the clearance it has.
  double margin{-1.0};
  long max_expansions{20000};
  /// Targets farther than this (straight-line) from a node are not tried by
  /// the analytic expansion [m]; <= 0: max(6 * turning_radius, 12 * step).
  double analytic_reach{-1.0};
  /// Targets tried per analytic attempt: the ones with the lowest lower bound
  /// g + alpha_d * distance + target cost.
  int analytic_targets{4};
  /// Analytic attempts are made at expansions of nodes within analytic_reach of
  /// a target, at most one every this many expansions (all expansions counted,
  /// near or not; the start's always tried).
  int analytic_every{1};
  /// Reeds-Shepp candidates (cheapest first) checked for collision per target and attempt.
  int analytic_candidates{3};
  /// After the first join is found, at most this many more expansions look for a cheaper one.
  long improve_expansions{500};
  /// Wall-clock budget of the search [s]; <= 0: none. When it runs out the
  /// best join found so far is returned (or "no join within ... s").
  double max_seconds{0.0};
};
/// The one check of JoinOptions (join_search calls it; so does Python's _core.JoinOptions.validate):
/// turning_radius finite and > 0, start_direction in {-1, 0, 1}, first_cusp_min finite and >= 0,
/// heading_bins in 4..7200, step, cusp_penalty_m, margin and analytic_reach finite (<= 0, < 0 for
/// cusp_penalty_m: their defaults), reverse_factor finite and > 0, max_expansions > 0,
/// analytic_targets, analytic_every and analytic_candidates >= 1, improve_expansions >= 0, max_seconds
/// not NaN or inf. Throws std::invalid_argument "JoinOptions.<field> = <value>: expected <rule>".
void validate(const JoinOptions& options);

/// One stretch driven in one direction.
struct JoinSegment {
  int direction{1};  ///< +1 forward, -1 reverse
  double length{0.0};  ///< [m]
  /// A polyline whose FilletPath(waypoints, turning_radius) is this segment's
  /// geometry in travel order: every arc (at most 90 deg) is the fillet of the
  /// corner where its two tangent lines meet.
  std::vector<Vec2> waypoints;
};

/// One sample of the path: position, travel heading (the body heading + pi in
/// reverse) and direction.
struct JoinSample {
  double x{0.0};
  double y{0.0};
  double travel_heading{0.0};
  int direction{1};
};

struct JoinResult {
  bool ok{false};
  std::string reason;     ///< empty when ok, else why not
  int target{-1};         ///< index of the target joined
  double cost{0.0};       ///< g of the path + the target's cost-to-go
  double length{0.0};     ///< [m]
  double reverse_length{0.0};  ///< [m]
  long expansions{0};
  double seconds{0.0};
  std::vector<JoinSegment> segments;
  /// Samples of every segment at spacing <= margin, both ends included (a cusp
  /// appears twice: the end of one segment and the start of the next).
  std::vector<JoinSample> path;
  std::vector<Pose2> cusps;  ///< the poses (body heading) where the direction changes
};

/// The hybrid-A* join search. `values` is the route planner's V (rows x cols,
/// row-major, inf where the goal cannot be reached), with the grid's move cost
/// weights alpha_m, alpha_d. `targets` are poses on the route (in route order)
/// with `target_costs` their cost-to-go. Throws std::invalid_argument on bad
/// inputs (sizes, non-finite numbers; options as validate(JoinOptions)).
JoinResult join_search(const JoinMap& map, const double* values, double alpha_m, double alpha_d, const Pose2& start,
                       const std::vector<Pose2>& targets, const std::vector<double>& target_costs,
                       const JoinOptions& options);

/// Free length [m] along one arc (curvature != 0, signed: > 0 turns the body
/// left when driven forward) or straight (0) from `pose` in `direction` (+1 /
/// -1), up to max_length: the arc length of the last sample (spacing <= margin)
/// before the first one whose margin box touches a blocked cell, leaves the
/// grid or breaks the slope limit. 0 when the pose itself is not free.
double free_run(const JoinMap& map, const Pose2& pose, int direction, double curvature, double max_length,
                double margin);

}  // namespace offroad
