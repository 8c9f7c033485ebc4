#pragma once
/// \file local_path.hpp
/// The local path planner's geometry (the paper's Sec. III-B; docs/tpsm.md#waypoints, docs/tpsm.md#fillets):
/// waypoints from a grid route, line-of-sight shortcuts that stay feasible, and
/// paths of straight segments joined by circular fillets, evaluated by arc length.
///
/// Coordinates are metres in the planner's metric frame of terrain_grid.hpp
/// (GridFrame::metric: x east, y north, (0, 0) the centre of the south-west cell).

#include "offroad/terrain_grid.hpp"

#include <Eigen/Core>

#include <functional>
#include <vector>

namespace offroad {

using Vec2 = Eigen::Vector2d;

/// Centre of a cell in the metric frame (grid.metric_frame().centre(cell)).
Vec2 cell_centre(const TerrainGrid& grid, const Cell& cell);

/// The cells of a route reduced to the ones where the move direction changes
/// (the first and last cells always kept). Throws std::invalid_argument on an
/// empty route or on consecutive cells that are not 8-neighbours.
std::vector<Cell> merge_straight_moves(const std::vector<Cell>& cells);

/// Whether the straight segment between the centres of cells a and b can be
/// driven: every cell it touches is free (corner-touching counted, so no
/// obstacle corner is cut), and the slope between consecutive samples of the
/// elevation along it (bilinear between cell centres, samples at most one cell
/// apart) is at most `slope_limit`.
bool segment_feasible(const TerrainView& grid, const Cell& a, const Cell& b, double slope_limit);

/// Greedy line-of-sight shortcutting of a route: from each kept cell, the
/// farthest later route cell reachable by a feasible segment (scanning forward
/// until the first infeasible one). The result starts and ends with the
/// route's ends and every segment of it is feasible.
std::vector<Cell> shortcut_route(const TerrainView& grid, const std::vector<Cell>& cells, double slope_limit);

/// One piece of a fillet path: a straight segment or a circular arc.
struct PathPiece {
  enum class Kind { Line, Arc };
  Kind kind{Kind::Line};
  double s0{0.0};       ///< arc length at the start [m]
  double length{0.0};   ///< [m]
  Vec2 p0{0.0, 0.0};    ///< start point
  double heading0{0.0}; ///< direction of travel at the start [rad], from +x towards +y
  double curvature{0.0};///< signed, 1/radius; > 0 turns left (counter-clockwise); 0 on lines
  int corner{-1};       ///< the waypoint an arc rounds (-1 on lines)
};

/// Position, unit tangent, heading and signed curvature at an arc length.
struct PathPoint {
  Vec2 position{0.0, 0.0};
  Vec2 tangent{1.0, 0.0};
  double heading{0.0};
  double curvature{0.0};
};

/// Straight segments joined by circular arcs tangent to both (the paper's
/// fillets), C1 everywhere; curvature is piecewise constant.
class FilletPath {
 public:
  /// Optional test of a point for the arcs: true = blocked (e.g. in an obstacle cell).
  using BlockedFn = std::function<bool(const Vec2&)>;

  /// Builds the path through `waypoints` (at least two, no two consecutive
  /// equal, finite) with nominal fillet radius `rho` > 0. Where the tangent
  /// lengths of two corners would overlap on the leg between them (or a corner
  /// would reach past an end of the path), both corners' tangent lengths are
  /// scaled down to fit, so their radii drop below rho. Collinear waypoints get
  /// no arc; a reversal (a turn of 180 deg) is refused. With `blocked`, each
  /// arc is sampled (every `sample_step` m) and its radius halved, up to 30
  /// times, until no sample is blocked; more than `max_samples` samples on the
  /// arcs are refused before any is tested. Throws std::invalid_argument for
  /// coordinates beyond +-1e150 m (the legs' lengths must stay finite).
  FilletPath(std::vector<Vec2> waypoints, double rho, const BlockedFn& blocked = {}, double sample_step = 0.1,
             long max_samples = 10'000'000);

  double length() const { return length_; }
  double nominal_radius() const { return rho_; }
  const std::vector<Vec2>& waypoints() const { return waypoints_; }
  const std::vector<PathPiece>& pieces() const { return pieces_; }
  /// Arc length at the end of each piece (the paper's breakpoints); the last is length().
  std::vector<double> breakpoints() const;
  /// Fillet radius at each interior waypoint (index k - 1 for waypoint k); 0 where there is no turn.
  const std::vector<double>& corner_radii() const { return radii_; }
  /// The piece holding arc length s (s clamped to [0, length]); at a joint the later piece.
  std::size_t piece_at(double s) const;
  /// The path at arc length s (clamped to [0, length]).
  PathPoint at(double s) const;
  /// The same geometry between arc lengths s0 and s1 (0 <= s0 < s1 <= length,
  /// finite; an s1 beyond the length by rounding is taken as the length), with
  /// arc length re-based at 0: slice(s0, s1).at(s - s0) is at(s). Pieces are
  /// cut where s0 and s1 fall, arcs keep their radii; the waypoints are the
  /// slice's ends and, for each arc, the meeting point of its end tangents
  /// (the corner it rounds, at index `corner`), corner_radii their radii.
  /// Throws std::invalid_argument for bad s0, s1.
  FilletPath slice(double s0, double s1) const;

 private:
  /// A path from its parts (for slice).
  FilletPath(std::vector<Vec2> waypoints, double rho, std::vector<double> radii, std::vector<PathPiece> pieces);
  /// The pieces from the tangent length at each waypoint, the leg lengths
  /// (waypoint k to k + 1) and the signed turn angles at each waypoint.
  void build(const std::vector<double>& tangent_lengths, const std::vector<double>& legs,
             const std::vector<double>& theta);

  std::vector<Vec2> waypoints_;
  double rho_{0.0};
  std::vector<double> radii_;
  std::vector<PathPiece> pieces_;
  double length_{0.0};
};

}  // namespace offroad
