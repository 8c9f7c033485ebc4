// The hybrid-A* join search with Reeds-Shepp analytic expansions.
//
// Design after Nav2's Smac Hybrid-A* planner: nodes keep continuous poses and
// are binned by (row, col, heading bin, direction) for the closed set; the
// motion primitives are arcs left / right at the minimum turning radius and a
// straight, forward and in reverse; the search ends by an analytic expansion
// (a Reeds-Shepp path) to a target pose on the route. The heuristic is the
// route planner's cost-to-go V at the node's cell.

#include "offroad/join_search.hpp"

#include "detail/format.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <queue>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

namespace offroad {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

char kind_of(int steer) { return steer > 0 ? 'L' : (steer < 0 ? 'R' : 'S'); }
int steer_of(char kind) { return kind == 'L' ? 1 : (kind == 'R' ? -1 : 0); }

// Feasibility of points and pieces on the known map.
class Terrain {
 public:
  Terrain(const JoinMap& m, double margin)
      : m_(m), frame_(m.frame()), margin_(margin), cell_min_(std::min(m.dx, m.dy)),
        need_z_(std::isfinite(m.slope_limit)) {}

  void want_elevation(bool on) { need_z_ = need_z_ || on; }

  bool cell_blocked(Index row, Index col) const {
    const Index i = row * m_.cols + col;
    return m_.blocked[i] != 0 || !std::isfinite(m_.elevation[i]);
  }

  // The cell holding a point, or false when it is off the grid.
  bool cell_of(double x, double y, Index& row, Index& col) const {
    Cell cell;
    if (!frame_.nearest_cell(x, y, cell)) return false;
    row = cell.row;
    col = cell.col;
    return true;
  }

  // The box of half-width margin around (x, y) lies on the grid and touches
  // no blocked cell (touching counted, with a 1e-9 cell slack).
  bool box_free(double x, double y) const {
    // the point itself within the hull of the cell centres: the terrain's surface (bilinear between
    // centres) ends there, half a cell inside the grid's edge
    if (!frame_.inside(x, y)) return false;
    // the box in grid coordinates shifted by half a cell: cell k spans [k, k + 1)
    const double u0 = frame_.u(x - margin_) + 0.5, u1 = frame_.u(x + margin_) + 0.5;
    const double w0 = frame_.w(y - margin_) + 0.5, w1 = frame_.w(y + margin_) + 0.5;
    if (!(u0 >= 0 && w0 >= 0 && u1 <= static_cast<double>(m_.cols) && w1 <= static_cast<double>(m_.rows))) return false;
    const Index c0 = std::max<Index>(0, static_cast<Index>(std::floor(u0 - 1e-9)));
    const Index c1 = std::min<Index>(m_.cols - 1, static_cast<Index>(std::floor(u1 + 1e-9)));
    const Index j0 = std::max<Index>(0, static_cast<Index>(std::floor(w0 - 1e-9)));
    const Index j1 = std::min<Index>(m_.rows - 1, static_cast<Index>(std::floor(w1 + 1e-9)));
    for (Index j = j0; j <= j1; ++j) {
      const Index row = frame_.row_from_south(j);
      for (Index c = c0; c <= c1; ++c)
        if (cell_blocked(row, c)) return false;
    }
    return true;
  }

  // Bilinear elevation between cell centres; corners with no finite
  // elevation are left out (the weights of the others renormalised); NaN when
  // no corner with a positive weight has one.
  double elevation(double x, double y) const {
    const double fc = frame_.u(x), fj = frame_.w(y);
    const Index c0 = std::clamp<Index>(static_cast<Index>(std::floor(fc)), 0, m_.cols - 1);
    const Index j0 = std::clamp<Index>(static_cast<Index>(std::floor(fj)), 0, m_.rows - 1);
    const Index c1 = std::min<Index>(c0 + 1, m_.cols - 1), j1 = std::min<Index>(j0 + 1, m_.rows - 1);
    const double a = std::clamp(fc - static_cast<double>(c0), 0.0, 1.0);
    const double b = std::clamp(fj - static_cast<double>(j0), 0.0, 1.0);
    const Index r0 = frame_.row_from_south(j0), r1 = frame_.row_from_south(j1);
    const double w[4] = {(1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b};
    const double z[4] = {m_.elevation[r0 * m_.cols + c0], m_.elevation[r0 * m_.cols + c1],
                         m_.elevation[r1 * m_.cols + c0], m_.elevation[r1 * m_.cols + c1]};
    double sum = 0.0, wsum = 0.0;
    for (int k = 0; k < 4; ++k)
      if (w[k] > 0 && std::isfinite(z[k])) sum += w[k] * z[k], wsum += w[k];
    return wsum > 0 ? sum / wsum : std::numeric_limits<double>::quiet_NaN();
  }

  bool pose_free(double x, double y) const {
    if (!box_free(x, y)) return false;
    return !need_z_ || std::isfinite(elevation(x, y));
  }

  // Sweeps samples k = 1..n (at arc length k * length / n) given by
  // point(k, x, y); the start (k = 0) at (x0, y0) is taken as checked. Adds
  // the sum of |dz| between slope samples (at most one cell apart) to dz_sum.
  // Returns the last free k (n when all are free).
  template <class Point>
  int sweep(double x0, double y0, double length, int n, Point&& point, double& dz_sum) const {
    const double ds = length / n;
    const int stride = std::max(1, static_cast<int>(std::floor(cell_min_ / ds + 1e-9)));
    double z_ref = need_z_ ? elevation(x0, y0) : 0.0;
    int k_ref = 0;
    for (int k = 1; k <= n; ++k) {
      double x, y;
      point(k, x, y);
      if (!box_free(x, y)) return k - 1;
      if (need_z_ && (k - k_ref >= stride || k == n)) {
        const double z = elevation(x, y);
        if (!std::isfinite(z)) return k - 1;
        const double dz = std::fabs(z - z_ref);
        if (k - k_ref >= stride || n < stride) {
          if (dz > m_.slope_limit * ds * (k - k_ref) * (1 + 1e-12)) return k - 1;
        } else {
          // the piece's last, shorter step: its slope over a full cell back along the piece (a bilinear
          // surface is steeper over short baselines than any grid move; the grid's limit is per cell)
          double xb, yb;
          point(k - stride, xb, yb);
          const double zb = elevation(xb, yb);
          if (!std::isfinite(zb) || std::fabs(z - zb) > m_.slope_limit * ds * stride * (1 + 1e-12)) return k - 1;
        }
        dz_sum += dz;
        z_ref = z;
        k_ref = k;
      }
    }
    return n;
  }

 private:
  const JoinMap& m_;
  GridFrame frame_;
  double margin_;
  double cell_min_;
  bool need_z_;
};

// Local offsets (start pose at the origin heading +x) of the samples of one primitive.
struct Primitive {
  int steer{0};
  int direction{1};
  double length{0.0};
  std::vector<double> xl, yl;  // samples 1..n
  double end_x{0.0}, end_y{0.0}, end_heading{0.0};
  int n{1};
};

Primitive make_primitive(int steer, int direction, double length, double radius, double h) {
  Primitive p;
  p.steer = steer;
  p.direction = direction;
  p.length = length;
  p.n = std::max(1, static_cast<int>(std::ceil(length / h - 1e-9)));
  for (int k = 1; k <= p.n; ++k) {
    const Pose2 e = rs_advance(Pose2{}, kind_of(steer), direction * length * k / p.n, radius);
    p.xl.push_back(e.x);
    p.yl.push_back(e.y);
    if (k == p.n) p.end_x = e.x, p.end_y = e.y, p.end_heading = e.heading;
  }
  return p;
}

struct Node {
  double x, y, heading;
  double g;
  int parent;
  std::int8_t direction;  // of the motion that reached it; the start: start_direction
  std::int8_t steer;
  bool in_first;          // no cusp yet
  bool closed;
  double first_len;       // length driven so far while in_first
  double piece{0.0};      // length of the primitive that reached it
  bool at_rest{false};    // reached by the start's braking straight: binned apart from the start (same cell)
};

struct Piece {
  int direction;
  int steer;
  double length;
};

double wrap_2pi(double a) {
  a = std::fmod(a, 2 * kPi);
  return a < 0 ? a + 2 * kPi : a;
}

std::string pose_text(const Pose2& p) {
  return "(" + detail::num(p.x) + ", " + detail::num(p.y) + ", " + detail::num(p.heading) + ")";
}

void require_finite_pose(const Pose2& p, const std::string& name) {
  if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.heading)))
    throw std::invalid_argument(name + " must be finite (x, y, heading), got " + pose_text(p));
}

void validate_map(const JoinMap& m) {
  if (!(m.rows > 0 && m.cols > 0))
    throw std::invalid_argument("the grid must have at least one row and column, got " + std::to_string(m.rows) + " x " +
                                std::to_string(m.cols));
  if (!m.blocked || !m.elevation) throw std::invalid_argument("the grid's blocked and elevation arrays are missing");
  if (!(std::isfinite(m.dx) && m.dx > 0 && std::isfinite(m.dy) && m.dy > 0))
    throw std::invalid_argument("the cell size must be finite and > 0 m, got (" + detail::num(m.dx) + ", " +
                                detail::num(m.dy) + ")");
  detail::require(m.slope_limit >= 0, "slope_limit", m.slope_limit, ">= 0 (inf for none)");
}

// Consecutive pieces of one motion (direction and steer) merged; pieces
// shorter than 1e-6 m left out (FilletPath cannot round a corner that small).
std::vector<Piece> merged_pieces(const std::vector<Piece>& raw) {
  std::vector<Piece> pieces;
  for (const Piece& p : raw) {
    if (p.length < 1e-6) continue;
    if (!pieces.empty() && pieces.back().direction == p.direction && pieces.back().steer == p.steer)
      pieces.back().length += p.length;
    else
      pieces.push_back(p);
  }
  return pieces;
}

// One piece of a segment in the travel frame, for the samples.
struct Run {
  double length, kappa;  // kappa: travel-frame curvature, 0 on a line
  Vec2 q;                // the travel position and heading at the run's start
  double h;
};

// The travel pose `take` along a run from its start.
void along(const Run& r, double take, Vec2& q, double& hh) {
  q = r.q, hh = r.h;
  if (r.kappa == 0.0) {
    q += take * Vec2(std::cos(hh), std::sin(hh));
  } else {
    const double h1 = hh + r.kappa * take;
    q += Vec2(std::sin(h1) - std::sin(hh), std::cos(hh) - std::cos(h1)) / r.kappa;
    hh = h1;
  }
}

// The length and the waypoints of the segment of pieces [i, j) (all in
// direction dir) from the body pose, in the travel frame: corners of the arcs
// (each at most 90 deg); one run per piece.
void add_waypoints(const Pose2& body, const std::vector<Piece>& pieces, std::size_t i, std::size_t j, int dir,
                   double radius, JoinSegment& seg, std::vector<Run>& runs) {
  double h = body.heading + (dir < 0 ? kPi : 0.0);
  Vec2 p(body.x, body.y);
  seg.waypoints.push_back(p);
  for (std::size_t k = i; k < j; ++k) {
    const Piece& pc = pieces[k];
    seg.length += pc.length;
    const double kappa = pc.steer * dir / radius;  // travel-frame curvature
    runs.push_back({pc.length, kappa, Vec2::Zero(), 0.0});
    if (pc.steer == 0) {
      p += pc.length * Vec2(std::cos(h), std::sin(h));
      continue;
    }
    const double total = pc.length / radius;
    const int m = std::max(1, static_cast<int>(std::ceil(total / (kPi / 2) - 1e-9)));
    const double theta = total / m, t = radius * std::tan(theta / 2);
    for (int q = 0; q < m; ++q) {
      const Vec2 corner = p + t * Vec2(std::cos(h), std::sin(h));
      seg.waypoints.push_back(corner);
      h += (kappa > 0 ? 1.0 : -1.0) * theta;
      p = corner + t * Vec2(std::cos(h), std::sin(h));
    }
  }
  seg.waypoints.push_back(p);  // the end (after a line, or the last arc's exit tangent point)
}

// Samples along the segment at spacing <= margin, both ends included.
void add_samples(const Pose2& body, std::vector<Run>& runs, const JoinSegment& seg, int dir, double margin,
                 std::vector<JoinSample>& path) {
  runs[0].q = Vec2(body.x, body.y);
  runs[0].h = body.heading + (dir < 0 ? kPi : 0.0);
  for (std::size_t k = 1; k < runs.size(); ++k) along(runs[k - 1], runs[k - 1].length, runs[k].q, runs[k].h);
  const int n = std::max(1, static_cast<int>(std::ceil(seg.length / margin - 1e-9)));
  for (int k = 0; k <= n; ++k) {
    double s = seg.length * k / n;
    std::size_t r = 0;
    for (; r + 1 < runs.size() && s > runs[r].length; ++r) s -= runs[r].length;
    Vec2 q;
    double hh;
    along(runs[r], std::min(s, runs[r].length), q, hh);
    path.push_back(JoinSample{q.x(), q.y(), std::remainder(hh, 2 * kPi), dir});
  }
}

// Appends the segment of pieces [i, j) (one direction) driven from `body`,
// which moves to the segment's end.
void add_segment(const std::vector<Piece>& pieces, std::size_t i, std::size_t j, double radius, double margin,
                 Pose2& body, JoinResult& out) {
  const int dir = pieces[i].direction;
  if (!out.segments.empty()) out.cusps.push_back(body);
  JoinSegment seg;
  seg.direction = dir;
  std::vector<Run> runs;
  add_waypoints(body, pieces, i, j, dir, radius, seg, runs);
  add_samples(body, runs, seg, dir, margin, out.path);
  // The body pose at the segment's end.
  for (std::size_t k = i; k < j; ++k) body = rs_advance(body, kind_of(pieces[k].steer), dir * pieces[k].length, radius);
  out.length += seg.length;
  if (dir < 0) out.reverse_length += seg.length;
  out.segments.push_back(std::move(seg));
}

// Turns pieces (in driving order) into segments, samples and cusps. Pieces
// shorter than 1e-6 m are left out (FilletPath cannot round a corner that small).
void build_output(const Pose2& start, const std::vector<Piece>& raw, double radius, double margin, JoinResult& out) {
  const std::vector<Piece> pieces = merged_pieces(raw);
  out.segments.clear();
  out.path.clear();
  out.cusps.clear();
  out.length = out.reverse_length = 0.0;
  Pose2 body = start;
  std::size_t i = 0;
  while (i < pieces.size()) {
    std::size_t j = i;
    while (j < pieces.size() && pieces[j].direction == pieces[i].direction) ++j;
    add_segment(pieces, i, j, radius, margin, body, out);
    i = j;
  }
}

}  // namespace

double free_run(const JoinMap& map, const Pose2& pose, int direction, double curvature, double max_length,
                double margin) {
  validate_map(map);
  require_finite_pose(pose, "pose");
  if (direction != 1 && direction != -1) throw std::invalid_argument("direction must be +1 or -1, got " + std::to_string(direction));
  detail::require(std::isfinite(curvature), "curvature", curvature, "finite");
  detail::require(std::isfinite(max_length) && max_length >= 0, "max_length", max_length, "a finite length >= 0 m");
  if (margin <= 0) margin = 0.1 * std::min(map.dx, map.dy);
  detail::require(std::isfinite(margin), "margin", margin, "finite");
  Terrain terrain(map, margin);
  if (!terrain.pose_free(pose.x, pose.y)) return 0.0;
  if (max_length == 0.0) return 0.0;
  const int n = std::max(1, static_cast<int>(std::ceil(max_length / margin - 1e-9)));
  const double radius = curvature == 0.0 ? 1.0 : 1.0 / std::fabs(curvature);
  const char kind = curvature > 0 ? 'L' : (curvature < 0 ? 'R' : 'S');
  double dz = 0.0;
  const int k = terrain.sweep(pose.x, pose.y, max_length, n,
                              [&](int i, double& x, double& y) {
                                const Pose2 e = rs_advance(pose, kind, direction * max_length * i / n, radius);
                                x = e.x, y = e.y;
                              },
                              dz);
  return max_length * k / n;
}

void validate(const JoinOptions& o) {
  constexpr const char* kOwner = "JoinOptions";
  using detail::check;
  check(std::isfinite(o.turning_radius) && o.turning_radius > 0, kOwner, "turning_radius", o.turning_radius,
        "a finite radius > 0 m");
  check(o.start_direction >= -1 && o.start_direction <= 1, kOwner, "start_direction", o.start_direction,
        "+1 (forward), -1 (reverse) or 0 (at rest)");
  check(std::isfinite(o.first_cusp_min) && o.first_cusp_min >= 0, kOwner, "first_cusp_min", o.first_cusp_min,
        "a finite length >= 0 m");
  check(o.heading_bins >= 4 && o.heading_bins <= 7200, kOwner, "heading_bins", o.heading_bins, "an integer in 4..7200");
  check(std::isfinite(o.step), kOwner, "step", o.step, "a finite length [m] (<= 0: 1.5 max(dx, dy))");
  check(std::isfinite(o.reverse_factor) && o.reverse_factor > 0, kOwner, "reverse_factor", o.reverse_factor,
        "a finite factor > 0");
  check(std::isfinite(o.cusp_penalty_m), kOwner, "cusp_penalty_m", o.cusp_penalty_m,
        "a finite length [m] (< 0: turning_radius)");
  check(std::isfinite(o.margin), kOwner, "margin", o.margin, "a finite length [m] (<= 0: 0.1 min(dx, dy))");
  check(o.max_expansions > 0, kOwner, "max_expansions", o.max_expansions, "a count > 0");
  check(std::isfinite(o.analytic_reach), kOwner, "analytic_reach", o.analytic_reach,
        "a finite length [m] (<= 0: max(6 turning_radius, 12 step))");
  check(o.analytic_targets >= 1, kOwner, "analytic_targets", o.analytic_targets, "a count >= 1");
  check(o.analytic_every >= 1, kOwner, "analytic_every", o.analytic_every, "a count >= 1");
  check(o.analytic_candidates >= 1, kOwner, "analytic_candidates", o.analytic_candidates, "a count >= 1");
  check(o.improve_expansions >= 0, kOwner, "improve_expansions", o.improve_expansions, "a count >= 0");
  check(o.max_seconds < kInf, kOwner, "max_seconds", o.max_seconds, "a finite time [s] (<= 0: no budget)");
}

namespace {

// The checks of join_search's inputs, the options' validate() last.
void check_join_inputs(const JoinMap& map, const double* values, double alpha_m, double alpha_d, const Pose2& start,
                       const std::vector<Pose2>& targets, const std::vector<double>& target_costs,
                       const JoinOptions& options) {
  validate_map(map);
  if (!values) throw std::invalid_argument("the value function array is missing");
  detail::require(std::isfinite(alpha_m) && alpha_m >= 0, "alpha_m", alpha_m, "finite and >= 0");
  detail::require(std::isfinite(alpha_d) && alpha_d > 0, "alpha_d", alpha_d, "finite and > 0");
  require_finite_pose(start, "the start pose");
  if (targets.empty()) throw std::invalid_argument("there are no targets to join");
  if (target_costs.size() != targets.size())
    throw std::invalid_argument("target_costs has " + std::to_string(target_costs.size()) + " entries for " +
                                std::to_string(targets.size()) + " targets");
  for (std::size_t k = 0; k < targets.size(); ++k) {
    require_finite_pose(targets[k], "target " + std::to_string(k));
    if (!(target_costs[k] >= 0))
      throw std::invalid_argument("target cost " + std::to_string(k) + " must be >= 0 (inf: unreachable), got " +
                                  detail::num(target_costs[k]));
  }
  validate(options);
}

// The options with the defaults that depend on the map and the radius filled
// in. A car that passes close by an obstacle's corner (a grid route may run
// through the corner between two blocked cells) stands nearer to it than the
// margin: the whole search then keeps the clearance the car has, the margin
// halved (and the samples as fine) up to 6 times.
JoinOptions resolved_options(const JoinOptions& options, const JoinMap& map, const Pose2& start) {
  JoinOptions o = options;
  const double R = o.turning_radius;
  if (o.step <= 0) o.step = 1.5 * std::max(map.dx, map.dy);
  if (o.cusp_penalty_m < 0) o.cusp_penalty_m = R;
  if (o.margin <= 0) o.margin = 0.1 * std::min(map.dx, map.dy);
  if (o.analytic_reach <= 0) o.analytic_reach = std::max(6 * R, 12 * o.step);
  for (int k = 0; k < 6 && !Terrain(map, o.margin).pose_free(start.x, start.y); ++k) o.margin *= 0.5;
  return o;
}

// A Reeds-Shepp word from a node to a target, with its cost bounds.
struct Candidate {
  double bound;
  double base;  // cost without the slope term
  const RSWord* path;
};

// The hybrid-A* search of one join: the state its steps share (run() lists the steps).
class JoinSearch {
 public:
  using Clock = std::chrono::steady_clock;

  JoinSearch(const JoinMap& map, const double* values, double alpha_m, double alpha_d, const Pose2& start,
             const std::vector<Pose2>& targets, const std::vector<double>& target_costs, const JoinOptions& o,
             Clock::time_point t0)
      : map_(map), values_(values), alpha_d_(alpha_d), start_(start), targets_(targets), costs_(target_costs), o_(o),
        R_(o.turning_radius), t0_(t0), terrain_(map, o.margin), h_(o.margin),
        coarse_(std::max(h_, 0.5 * std::min(map.dx, map.dy))), dz_weight_(alpha_m / ((map.dx + map.dy) / 2)),
        cusp_cost_(alpha_d * o.cusp_penalty_m), bin_width_(2 * kPi / o.heading_bins) {
    terrain_.want_elevation(alpha_m > 0);
  }

  void run(JoinResult& out) {
    if (!start_usable(out)) return;
    make_primitives();
    open_at_start();
    search();
    out.expansions = expansions_;
    if (best_node_ < 0) {
      out.reason = failure_reason();
      return;
    }
    const std::vector<Piece> pieces = best_pieces();
    out.ok = true;
    out.target = best_target_;
    out.cost = best_cost_;
    build_output(start_, pieces, R_, o_.margin, out);
  }

 private:
  // The start's box is free and some target has a finite cost; else the reason.
  bool start_usable(JoinResult& out) const {
    if (!terrain_.pose_free(start_.x, start_.y)) {
      out.reason = "the start pose " + pose_text(start_) + " is blocked: its box of half-width " +
                   detail::num(o_.margin) + " m touches an obstacle or unknown cell or leaves the grid";
      return false;
    }
    bool any_target = false;
    for (double c : costs_) any_target = any_target || std::isfinite(c);
    if (!any_target) {
      out.reason = "no target has a finite cost-to-go";
      return false;
    }
    return true;
  }

  // {left, straight, right} x {forward, reverse}. A car rolling slower than the
  // primitives are long (its braking distance first_cusp_min < step) may stop
  // sooner: from the start, also a straight of first_cusp_min in its
  // direction, after which it may turn back (the car close to a wall it has just seen).
  void make_primitives() {
    for (int dir : {1, -1})
      for (int steer : {1, 0, -1}) prims_.push_back(make_primitive(steer, dir, o_.step, R_, h_));
    start_prims_ = prims_;
    braking_stub_ = o_.start_direction != 0 && o_.first_cusp_min > 0 && o_.first_cusp_min < o_.step;
    if (braking_stub_) start_prims_.push_back(make_primitive(0, o_.start_direction, o_.first_cusp_min, R_, h_));
  }

  // The route planner's V at the cell of (x, y); inf off the grid.
  double value_at(double x, double y) const {
    Index row, col;
    if (!terrain_.cell_of(x, y, row, col)) return kInf;
    const double v = values_[row * map_.cols + col];
    return v < kInf ? v : kInf;  // NaN counts as unreachable
  }

  // The closed-set bin of a pose: (row, col, heading bin, direction); false off the grid.
  bool bin_key(double x, double y, double heading, int dir, std::int64_t& key) const {
    Index row, col;
    if (!terrain_.cell_of(x, y, row, col)) return false;
    const std::int64_t hb = static_cast<std::int64_t>(std::floor(wrap_2pi(heading) / bin_width_ + 0.5)) % o_.heading_bins;
    key = ((static_cast<std::int64_t>(row) * map_.cols + col) * o_.heading_bins + hb) * 3 + (dir + 1);
    return true;
  }

  void open_at_start() {
    nodes_.reserve(static_cast<std::size_t>(std::min<long>(o_.max_expansions, 200000)) * 4);
    bins_.reserve(static_cast<std::size_t>(std::min<long>(o_.max_expansions, 200000)) * 4);
    words_.reserve(48);
    cands_.reserve(48);
    nodes_.push_back(Node{start_.x, start_.y, start_.heading, 0.0, -1, static_cast<std::int8_t>(o_.start_direction), 0,
                          true, false, 0.0});
    std::int64_t key;
    bin_key(start_.x, start_.y, start_.heading, o_.start_direction, key);
    bins_[key] = 0;
    open_.push({value_at(start_.x, start_.y), 0});
  }

  // The open list in order of V-guided cost, until a join is found and no
  // cheaper one turned up within improve_expansions, or a budget runs out.
  void search() {
    while (true) {
      if (o_.max_seconds > 0 && (expansions_ & 31) == 0 && elapsed() > o_.max_seconds) {
        out_of_time_ = true;
        break;
      }
      if (open_.empty()) {
        exhausted_ = true;
        break;
      }
      const auto [f, ni] = open_.top();
      if (best_node_ >= 0 && (f >= best_cost_ || expansions_ - first_found_at_ >= o_.improve_expansions)) break;
      if (expansions_ >= o_.max_expansions) break;
      open_.pop();
      if (!close(ni)) continue;
      analytic_expansion(ni);
      expand(ni);
    }
  }

  double elapsed() const { return std::chrono::duration<double>(Clock::now() - t0_).count(); }

  // Closes node ni and counts the expansion; false if it was closed or replaced by a cheaper node of its bin.
  bool close(int ni) {
    Node& cur = nodes_[static_cast<std::size_t>(ni)];
    if (cur.closed) return false;
    std::int64_t key;
    bin_key(cur.x, cur.y, cur.heading, cur.at_rest ? 0 : cur.direction, key);
    const auto it = bins_.find(key);
    if (it == bins_.end() || it->second != ni) return false;  // replaced by a cheaper node of its bin
    cur.closed = true;
    ++expansions_;
    return true;
  }

  // Analytic expansion: every expansion near the targets, sparser farther away.
  void analytic_expansion(int ni) {
    const Node& cur = nodes_[static_cast<std::size_t>(ni)];
    double near = kInf;
    for (std::size_t k = 0; k < targets_.size(); ++k)
      if (std::isfinite(costs_[k])) near = std::min(near, std::hypot(targets_[k].x - cur.x, targets_[k].y - cur.y));
    // Within reach: every analytic_every-th expansion (and always at the start).
    ++since_analytic_;
    if (near <= o_.analytic_reach && (ni == 0 || since_analytic_ >= o_.analytic_every)) {
      since_analytic_ = 0;
      try_analytic(ni);
    }
  }

  // Reeds-Shepp paths from node ni to the nearest targets whose bound beats the best join.
  void try_analytic(int ni) {
    const Node n = nodes_[static_cast<std::size_t>(ni)];
    targets_within_reach(n);
    for (const auto& [lb, k] : order_) {
      if (lb >= best_cost_) break;
      reeds_shepp_words(Pose2{n.x, n.y, n.heading}, targets_[static_cast<std::size_t>(k)], R_, words_);
      collect_candidates(n, k);
      take_cheapest_free(n, ni, k);
    }
  }

  // order_: the targets within reach whose lower bound beats the best join, nearest bound first, at most analytic_targets.
  void targets_within_reach(const Node& n) {
    order_.clear();
    for (std::size_t k = 0; k < targets_.size(); ++k) {
      if (!std::isfinite(costs_[k])) continue;
      const double d = std::hypot(targets_[k].x - n.x, targets_[k].y - n.y);
      if (d > o_.analytic_reach) continue;
      const double lb = n.g + alpha_d_ * d + costs_[k];
      if (lb < best_cost_) order_.push_back({lb, static_cast<int>(k)});
    }
    std::sort(order_.begin(), order_.end());
    if (order_.size() > static_cast<std::size_t>(o_.analytic_targets))
      order_.resize(static_cast<std::size_t>(o_.analytic_targets));
  }

  // cands_: the words to target k the car may drive from n whose bound beats the best join, cheapest first.
  void collect_candidates(const Node& n, int k) {
    cands_.clear();
    for (const RSWord& p : words_) {
      if (p.count == 0) {
        if (n.direction < 0) continue;  // arrived in reverse: the car could not go on forward
      } else if (p.lengths[p.count - 1] <= 0) {
        continue;  // the car continues forward along the route
      }
      double fwd = 0, rev = 0;
      int cusps = 0;
      if (!drivable(n, p, fwd, rev, cusps)) continue;
      const double base = n.g + alpha_d_ * (fwd + o_.reverse_factor * rev) + cusp_cost_ * cusps;
      const double bound = base + costs_[static_cast<std::size_t>(k)];
      if (bound < best_cost_) cands_.push_back({bound, base, &p});
    }
    std::sort(cands_.begin(), cands_.end(), [](const Candidate& a, const Candidate& b) { return a.bound < b.bound; });
  }

  // Whether word p may follow node n (reverse allowed, no cusp before
  // first_cusp_min); its forward and reverse lengths and its cusps.
  bool drivable(const Node& n, const RSWord& p, double& fwd, double& rev, int& cusps) const {
    int prev = n.direction;
    bool in_first = n.in_first;
    double first_len = n.first_len;
    for (int q = 0; q < p.count; ++q) {
      const double glen = p.lengths[q];
      const int dir = glen < 0 ? -1 : 1;
      if (dir < 0 && !o_.allow_reverse) return false;
      if (prev != 0 && dir != prev) {
        if (in_first && first_len < o_.first_cusp_min - 1e-9) return false;
        in_first = false;
        ++cusps;
      }
      if (in_first) first_len += std::fabs(glen);
      (dir < 0 ? rev : fwd) += std::fabs(glen);
      prev = dir;
    }
    return true;
  }

  // The cheapest free candidate of target k (at most analytic_candidates checked) becomes the best join if cheaper.
  void take_cheapest_free(const Node& n, int ni, int k) {
    int checked = 0;
    for (const Candidate& c : cands_) {
      if (checked >= o_.analytic_candidates || c.bound >= best_cost_) break;
      ++checked;
      // A coarse pass first (samples half a cell apart, boxes only): most
      // colliding candidates are rejected by it at a tenth of the cost.
      if (!coarse_free(n, *c.path)) continue;
      double dz = 0.0;
      if (!sweep_free(n, *c.path, dz)) continue;
      const double cost = c.base + dz_weight_ * dz + costs_[static_cast<std::size_t>(k)];
      if (cost < best_cost_) {
        best_cost_ = cost;
        best_node_ = ni;
        best_target_ = k;
        best_rs_ = c.path->path();
        if (first_found_at_ < 0) first_found_at_ = expansions_;
      }
      break;  // the cheapest free candidate of this target
    }
  }

  // The boxes along word w from n, samples half a cell apart, are free.
  bool coarse_free(const Node& n, const RSWord& w) const {
    bool free = true;
    Pose2 p{n.x, n.y, n.heading};
    for (int q = 0; q < w.count; ++q) {
      const char kind = w.kinds[q];
      const double glen = w.lengths[q], len = std::fabs(glen);
      const int m = std::max(1, static_cast<int>(std::ceil(len / coarse_ - 1e-9)));
      for (int i = 1; i <= m && free; ++i) {
        const Pose2 e = rs_advance(p, kind, glen * i / m, R_);
        free = terrain_.box_free(e.x, e.y);
      }
      if (!free) break;
      p = rs_advance(p, kind, glen, R_);
    }
    return free;
  }

  // Collision and slope check along word w from n; dz: the sum of |dz| along it.
  bool sweep_free(const Node& n, const RSWord& w, double& dz) const {
    Pose2 p{n.x, n.y, n.heading};
    for (int q = 0; q < w.count; ++q) {
      const char kind = w.kinds[q];
      const double glen = w.lengths[q], len = std::fabs(glen);
      const int m = std::max(1, static_cast<int>(std::ceil(len / h_ - 1e-9)));
      const Pose2 p0 = p;
      const int got = terrain_.sweep(p0.x, p0.y, len, m,
                                     [&](int i, double& x, double& y) {
                                       const Pose2 e = rs_advance(p0, kind, glen * i / m, R_);
                                       x = e.x, y = e.y;
                                     },
                                     dz);
      if (got < m) return false;
      p = rs_advance(p0, kind, glen, R_);
    }
    return true;
  }

  // Whether a move in direction `dir` may follow node n, and whether it is a cusp.
  bool move_ok(const Node& n, int dir, bool& cusp) const {
    cusp = n.direction != 0 && dir != n.direction;
    if (dir < 0 && !o_.allow_reverse && !(n.in_first && o_.start_direction < 0 && n.first_len < o_.first_cusp_min))
      return false;
    if (cusp && n.in_first && n.first_len < o_.first_cusp_min - 1e-9) return false;
    return true;
  }

  // The primitives from node ni (the start's include the braking straight).
  void expand(int ni) {
    const Node n = nodes_[static_cast<std::size_t>(ni)];  // a copy: push_back below may move the nodes
    const double c = std::cos(n.heading), s = std::sin(n.heading);
    const std::vector<Primitive>& moves = ni == 0 ? start_prims_ : prims_;
    for (std::size_t m = 0; m < moves.size(); ++m) {
      const bool stub = braking_stub_ && ni == 0 && m + 1 == moves.size();
      add_child(n, ni, c, s, moves[m], stub);
    }
  }

  // The node primitive pr reaches from n (heading cos c, sin s), if it may
  // follow, stays free and improves on its bin.
  void add_child(const Node& n, int ni, double c, double s, const Primitive& pr, bool stub) {
    bool cusp;
    if (!move_ok(n, pr.direction, cusp)) return;
    const double ex = n.x + c * pr.end_x - s * pr.end_y, ey = n.y + s * pr.end_x + c * pr.end_y;
    const double eh = n.heading + pr.end_heading;
    std::int64_t key;
    if (!bin_key(ex, ey, eh, stub ? 0 : pr.direction, key)) return;
    const auto it = bins_.find(key);
    const double base_g =
        n.g + alpha_d_ * pr.length * (pr.direction < 0 ? o_.reverse_factor : 1.0) + (cusp ? cusp_cost_ : 0.0);
    if (it != bins_.end()) {
      const Node& old = nodes_[static_cast<std::size_t>(it->second)];
      if (old.closed || old.g <= base_g) return;  // cannot improve (the slope term only adds)
    }
    const double hv = value_at(ex, ey);
    if (!(hv < kInf)) {
      ++no_value_;
      return;
    }
    double dz = 0.0;
    const int got = terrain_.sweep(n.x, n.y, pr.length, pr.n,
                                   [&](int i, double& x, double& y) {
                                     const double xl = pr.xl[static_cast<std::size_t>(i - 1)],
                                                  yl = pr.yl[static_cast<std::size_t>(i - 1)];
                                     x = n.x + c * xl - s * yl;
                                     y = n.y + s * xl + c * yl;
                                   },
                                   dz);
    if (got < pr.n) return;
    const double g = base_g + dz_weight_ * dz;
    if (it != bins_.end() && nodes_[static_cast<std::size_t>(it->second)].g <= g) return;
    Node child{ex, ey, eh, g, ni, static_cast<std::int8_t>(pr.direction), static_cast<std::int8_t>(pr.steer),
               n.in_first && !cusp, false, n.in_first && !cusp ? n.first_len + pr.length : 0.0, pr.length, stub};
    const int ci = static_cast<int>(nodes_.size());
    nodes_.push_back(child);
    bins_[key] = ci;
    open_.push({g + hv, ci});
  }

  std::string failure_reason() const {
    if (exhausted_)
      return "every pose reachable from the car was expanded (" + std::to_string(expansions_) +
             "): boxed in on the known map" +
             (no_value_ > 0 ? " (" + std::to_string(no_value_) +
                                  " moves into cells the route planner cannot reach the goal from were not taken)"
                            : std::string());
    if (out_of_time_)
      return "no join within " + detail::num(o_.max_seconds) + " s (" + std::to_string(expansions_) + " expansions)";
    return "no join within " + std::to_string(expansions_) + " expansions";
  }

  // The path of the best join: primitives from the start, then the Reeds-Shepp path.
  std::vector<Piece> best_pieces() const {
    std::vector<Piece> pieces;
    for (int ni = best_node_; ni > 0; ni = nodes_[static_cast<std::size_t>(ni)].parent) {
      const Node& n = nodes_[static_cast<std::size_t>(ni)];
      pieces.push_back(Piece{n.direction, n.steer, n.piece});
    }
    std::reverse(pieces.begin(), pieces.end());
    for (const RSSegment& g : best_rs_.segments)
      pieces.push_back(Piece{g.length < 0 ? -1 : 1, steer_of(g.kind), std::fabs(g.length)});
    return pieces;
  }

  const JoinMap& map_;
  const double* values_;
  const double alpha_d_;
  const Pose2& start_;
  const std::vector<Pose2>& targets_;
  const std::vector<double>& costs_;
  const JoinOptions& o_;
  const double R_;
  const Clock::time_point t0_;
  Terrain terrain_;
  const double h_;          // sample spacing of every check
  const double coarse_;     // sample spacing of the coarse pass
  const double dz_weight_;  // cost of the slope term per m of |dz|
  const double cusp_cost_;
  const double bin_width_;  // of the heading bins
  std::vector<Primitive> prims_, start_prims_;
  bool braking_stub_{false};
  std::vector<Node> nodes_;
  std::unordered_map<std::int64_t, int> bins_;
  using Entry = std::pair<double, int>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> open_;
  // The best join so far.
  double best_cost_{kInf};
  int best_node_{-1}, best_target_{-1};
  RSPath best_rs_;
  long first_found_at_{-1};
  long expansions_{0};
  long since_analytic_{0};
  long no_value_{0};  // moves into cells with V = inf (not entered)
  bool exhausted_{false}, out_of_time_{false};
  std::vector<Candidate> cands_;
  std::vector<RSWord> words_;
  std::vector<std::pair<double, int>> order_;
};

}  // namespace

JoinResult join_search(const JoinMap& map, const double* values, double alpha_m, double alpha_d, const Pose2& start,
                       const std::vector<Pose2>& targets, const std::vector<double>& target_costs,
                       const JoinOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  check_join_inputs(map, values, alpha_m, alpha_d, start, targets, target_costs, options);
  const JoinOptions o = resolved_options(options, map, start);
  JoinResult out;
  JoinSearch(map, values, alpha_m, alpha_d, start, targets, target_costs, o, t0).run(out);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace offroad
