// Reeds-Shepp curves: every candidate word, the shortest one, points along a path.
//
// The closed-form solutions of the words follow the formulas (8.1 - 8.11) of
// Reeds & Shepp (1990), "Optimal paths for a car that goes both forwards and
// backwards", in the form used by OMPL's ompl/base/spaces/src/ReedsSheppStateSpace.cpp
// (Copyright (c) 2010, Rice University, BSD-3-Clause licence; author Mark Moll),
// including its corrections of the paper's typos in 8.3/8.4 and 8.11. Unlike
// OMPL (which keeps only the shortest word), every feasible word is returned,
// so callers can choose by their own constraints and costs. OMPL is used only
// as the oracle of the tests, not by the library.

#include "offroad/reeds_shepp.hpp"

#include "detail/format.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace offroad {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
constexpr double kZero = 10 * std::numeric_limits<double>::epsilon();

// Angle in (-pi, pi] up to the fmod rounding, as OMPL's mod2pi.
double mod2pi(double x) {
  double v = std::fmod(x, kTwoPi);
  if (v < -kPi)
    v += kTwoPi;
  else if (v > kPi)
    v -= kTwoPi;
  return v;
}

void polar(double x, double y, double& r, double& theta) {
  r = std::sqrt(x * x + y * y);
  theta = std::atan2(y, x);
}

void tau_omega(double u, double v, double xi, double eta, double phi, double& tau, double& omega) {
  const double delta = mod2pi(u - v), a = std::sin(u) - std::sin(delta), b = std::cos(u) - std::cos(delta) - 1.0;
  const double t1 = std::atan2(eta * a - xi * b, xi * a + eta * b), t2 = 2.0 * (std::cos(delta) - std::cos(v) - std::cos(u)) + 3.0;
  tau = t2 < 0 ? mod2pi(t1 + kPi) : mod2pi(t1);
  omega = mod2pi(tau - u + v - phi);
}

// The base words, in the normalised frame (start at the origin heading +x,
// radius 1, goal (x, y, phi)). Each returns whether the word exists with the
// signs its name says.

bool lp_sp_lp(double x, double y, double phi, double& t, double& u, double& v) {  // 8.1
  polar(x - std::sin(phi), y - 1.0 + std::cos(phi), u, t);
  if (t >= -kZero) {
    v = mod2pi(phi - t);
    if (v >= -kZero) return true;
  }
  return false;
}

bool lp_sp_rp(double x, double y, double phi, double& t, double& u, double& v) {  // 8.2
  double t1, u1;
  polar(x + std::sin(phi), y - 1.0 - std::cos(phi), u1, t1);
  u1 = u1 * u1;
  if (u1 >= 4.0) {
    u = std::sqrt(u1 - 4.0);
    const double theta = std::atan2(2.0, u);
    t = mod2pi(t1 + theta);
    v = mod2pi(t - phi);
    return t >= -kZero && v >= -kZero;
  }
  return false;
}

bool lp_rm_l(double x, double y, double phi, double& t, double& u, double& v) {  // 8.3 / 8.4
  const double xi = x - std::sin(phi), eta = y - 1.0 + std::cos(phi);
  double u1, theta;
  polar(xi, eta, u1, theta);
  if (u1 <= 4.0) {
    u = -2.0 * std::asin(0.25 * u1);
    t = mod2pi(theta + 0.5 * u + kPi);
    v = mod2pi(phi - t + u);
    return t >= -kZero && u <= kZero;
  }
  return false;
}

bool lp_rup_lum_rm(double x, double y, double phi, double& t, double& u, double& v) {  // 8.7
  const double xi = x + std::sin(phi), eta = y - 1.0 - std::cos(phi);
  const double rho = 0.25 * (2.0 + std::sqrt(xi * xi + eta * eta));
  if (rho <= 1.0) {
    u = std::acos(rho);
    tau_omega(u, -u, xi, eta, phi, t, v);
    return t >= -kZero && v <= kZero;
  }
  return false;
}

bool lp_rum_lum_rp(double x, double y, double phi, double& t, double& u, double& v) {  // 8.8
  const double xi = x + std::sin(phi), eta = y - 1.0 - std::cos(phi);
  const double rho = (20.0 - xi * xi - eta * eta) / 16.0;
  if (rho >= 0 && rho <= 1) {
    u = -std::acos(rho);
    if (u >= -0.5 * kPi) {
      tau_omega(u, u, xi, eta, phi, t, v);
      return t >= -kZero && v >= -kZero;
    }
  }
  return false;
}

bool lp_rm_sm_lm(double x, double y, double phi, double& t, double& u, double& v) {  // 8.9
  const double xi = x - std::sin(phi), eta = y - 1.0 + std::cos(phi);
  double rho, theta;
  polar(xi, eta, rho, theta);
  if (rho >= 2.0) {
    const double r = std::sqrt(rho * rho - 4.0);
    u = 2.0 - r;
    t = mod2pi(theta + std::atan2(r, -2.0));
    v = mod2pi(phi - 0.5 * kPi - t);
    return t >= -kZero && u <= kZero && v <= kZero;
  }
  return false;
}

bool lp_rm_sm_rm(double x, double y, double phi, double& t, double& u, double& v) {  // 8.10
  const double xi = x + std::sin(phi), eta = y - 1.0 - std::cos(phi);
  double rho, theta;
  polar(-eta, xi, rho, theta);
  if (rho >= 2.0) {
    t = theta;
    u = 2.0 - rho;
    v = mod2pi(t + 0.5 * kPi - phi);
    return t >= -kZero && u <= kZero && v <= kZero;
  }
  return false;
}

bool lp_rm_s_lm_rp(double x, double y, double phi, double& t, double& u, double& v) {  // 8.11
  const double xi = x + std::sin(phi), eta = y - 1.0 - std::cos(phi);
  double rho, theta;
  polar(xi, eta, rho, theta);
  if (rho >= 2.0) {
    u = 4.0 - std::sqrt(rho * rho - 4.0);
    if (u <= kZero) {
      t = mod2pi(std::atan2((4 - u) * xi - 2 * eta, -2 * xi + (u - 4) * eta));
      v = mod2pi(t - phi);
      return t >= -kZero && v >= -kZero;
    }
  }
  return false;
}

// The words' letters (OMPL's table order); ' ' = no segment.
constexpr const char* kWords[18] = {"LRL", "RLR", "LRLR", "RLRL", "LRSL", "RLSR", "LSRL", "RSLR", "LRSR",
                                    "RLSL", "RSRL", "LSLR", "LSR",  "RSL",  "LSL",  "RSR",  "LRSLR", "RLSRL"};

struct Collector {
  double radius;
  std::vector<RSWord>* out;
  void add(int word, double a, double b, double c, double d = 0.0, double e = 0.0) const {
    const double len[5] = {a, b, c, d, e};
    RSWord p;
    p.radius = radius;
    const char* w = kWords[word];
    for (int k = 0; w[k] != '\0'; ++k) {
      // Segments within rounding of zero (the formulas accept -1e-15) are left out.
      if (std::fabs(len[k]) <= 1e-12) continue;
      p.kinds[p.count] = w[k];
      p.lengths[p.count] = len[k] * radius;
      ++p.count;
    }
    out->push_back(p);
  }
};

using Formula = bool (*)(double, double, double, double&, double&, double&);

// A base formula with its time-flip (x -> -x, phi -> -phi: every length
// negated), reflection (y -> -y, phi -> -phi: L and R swapped) and both.
template <class Add>
void four_ways(Formula f, double x, double y, double phi, Add&& add) {
  double t, u, v;
  if (f(x, y, phi, t, u, v)) add(false, t, u, v);
  if (f(-x, y, -phi, t, u, v)) add(false, -t, -u, -v);
  if (f(x, -y, -phi, t, u, v)) add(true, t, u, v);
  if (f(-x, -y, phi, t, u, v)) add(true, -t, -u, -v);
}

void all_words(double x, double y, double phi, const Collector& c) {
  const double h = 0.5 * kPi;
  // CSC
  four_ways(lp_sp_lp, x, y, phi, [&](bool refl, double t, double u, double v) { c.add(refl ? 15 : 14, t, u, v); });
  four_ways(lp_sp_rp, x, y, phi, [&](bool refl, double t, double u, double v) { c.add(refl ? 13 : 12, t, u, v); });
  // CCC, and backwards (the goal seen from the start, driven the other way round)
  const double xb = x * std::cos(phi) + y * std::sin(phi), yb = x * std::sin(phi) - y * std::cos(phi);
  four_ways(lp_rm_l, x, y, phi, [&](bool refl, double t, double u, double v) { c.add(refl ? 1 : 0, t, u, v); });
  four_ways(lp_rm_l, xb, yb, phi, [&](bool refl, double t, double u, double v) { c.add(refl ? 1 : 0, v, u, t); });
  // CCCC
  four_ways(lp_rup_lum_rm, x, y, phi,
            [&](bool refl, double t, double u, double v) { c.add(refl ? 3 : 2, t, u, -u, v); });
  four_ways(lp_rum_lum_rp, x, y, phi,
            [&](bool refl, double t, double u, double v) { c.add(refl ? 3 : 2, t, u, u, v); });
  // CCSC and backwards CSCC; the quarter turn is negated by the time flip.
  {
    double t, u, v;
    if (lp_rm_sm_lm(x, y, phi, t, u, v)) c.add(4, t, -h, u, v);
    if (lp_rm_sm_lm(-x, y, -phi, t, u, v)) c.add(4, -t, h, -u, -v);
    if (lp_rm_sm_lm(x, -y, -phi, t, u, v)) c.add(5, t, -h, u, v);
    if (lp_rm_sm_lm(-x, -y, phi, t, u, v)) c.add(5, -t, h, -u, -v);
    if (lp_rm_sm_rm(x, y, phi, t, u, v)) c.add(8, t, -h, u, v);
    if (lp_rm_sm_rm(-x, y, -phi, t, u, v)) c.add(8, -t, h, -u, -v);
    if (lp_rm_sm_rm(x, -y, -phi, t, u, v)) c.add(9, t, -h, u, v);
    if (lp_rm_sm_rm(-x, -y, phi, t, u, v)) c.add(9, -t, h, -u, -v);
    if (lp_rm_sm_lm(xb, yb, phi, t, u, v)) c.add(6, v, u, -h, t);
    if (lp_rm_sm_lm(-xb, yb, -phi, t, u, v)) c.add(6, -v, -u, h, -t);
    if (lp_rm_sm_lm(xb, -yb, -phi, t, u, v)) c.add(7, v, u, -h, t);
    if (lp_rm_sm_lm(-xb, -yb, phi, t, u, v)) c.add(7, -v, -u, h, -t);
    if (lp_rm_sm_rm(xb, yb, phi, t, u, v)) c.add(10, v, u, -h, t);
    if (lp_rm_sm_rm(-xb, yb, -phi, t, u, v)) c.add(10, -v, -u, h, -t);
    if (lp_rm_sm_rm(xb, -yb, -phi, t, u, v)) c.add(11, v, u, -h, t);
    if (lp_rm_sm_rm(-xb, -yb, phi, t, u, v)) c.add(11, -v, -u, h, -t);
    // CCSCC
    if (lp_rm_s_lm_rp(x, y, phi, t, u, v)) c.add(16, t, -h, u, -h, v);
    if (lp_rm_s_lm_rp(-x, y, -phi, t, u, v)) c.add(16, -t, h, -u, h, -v);
    if (lp_rm_s_lm_rp(x, -y, -phi, t, u, v)) c.add(17, t, -h, u, -h, v);
    if (lp_rm_s_lm_rp(-x, -y, phi, t, u, v)) c.add(17, -t, h, -u, h, -v);
  }
}

void check_pose(const Pose2& p, const char* name) {
  if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.heading)))
    throw std::invalid_argument(std::string(name) + " pose must be finite, got (" + detail::num(p.x) + ", " +
                                detail::num(p.y) + ", " + detail::num(p.heading) + ")");
}

}  // namespace

double RSPath::length() const {
  double s = 0.0;
  for (const RSSegment& g : segments) s += std::fabs(g.length);
  return s;
}

double RSPath::reverse_length() const {
  double s = 0.0;
  for (const RSSegment& g : segments)
    if (g.length < 0) s -= g.length;
  return s;
}

int RSPath::cusps() const {
  int n = 0;
  for (std::size_t k = 1; k < segments.size(); ++k)
    if ((segments[k].length < 0) != (segments[k - 1].length < 0)) ++n;
  return n;
}

std::string RSPath::word() const {
  std::string w;
  for (const RSSegment& g : segments) {
    w += g.kind;
    w += g.length < 0 ? '-' : '+';
  }
  return w;
}

double RSWord::length() const {
  double s = 0.0;
  for (int k = 0; k < count; ++k) s += std::fabs(lengths[k]);
  return s;
}

RSPath RSWord::path() const {
  RSPath p;
  p.radius = radius;
  for (int k = 0; k < count; ++k) p.segments.push_back(RSSegment{kinds[k], lengths[k]});
  return p;
}

void reeds_shepp_words(const Pose2& from, const Pose2& to, double radius, std::vector<RSWord>& out) {
  if (!(std::isfinite(radius) && radius > 0))
    throw std::invalid_argument("the turning radius must be a finite length > 0 m, got " + detail::num(radius));
  check_pose(from, "the start");
  check_pose(to, "the goal");
  out.clear();
  const double dx = to.x - from.x, dy = to.y - from.y, c = std::cos(from.heading), s = std::sin(from.heading);
  const double x = (c * dx + s * dy) / radius, y = (-s * dx + c * dy) / radius, phi = to.heading - from.heading;
  all_words(x, y, phi, Collector{radius, &out});
}

std::vector<RSPath> reeds_shepp_candidates(const Pose2& from, const Pose2& to, double radius) {
  std::vector<RSWord> words;
  words.reserve(48);
  reeds_shepp_words(from, to, radius, words);
  std::vector<RSPath> out;
  out.reserve(words.size());
  for (const RSWord& w : words) out.push_back(w.path());
  return out;
}

std::optional<RSPath> reeds_shepp_shortest(const Pose2& from, const Pose2& to, double radius,
                                           const std::function<bool(const RSPath&)>& accept) {
  std::optional<RSPath> best;
  double best_len = std::numeric_limits<double>::infinity();
  for (RSPath& p : reeds_shepp_candidates(from, to, radius)) {
    const double len = p.length();
    if (len < best_len && (!accept || accept(p))) {
      best_len = len;
      best = std::move(p);
    }
  }
  return best;
}

Pose2 rs_advance(const Pose2& from, char kind, double length, double radius) {
  Pose2 p = from;
  if (kind == 'S') {
    p.x += length * std::cos(from.heading);
    p.y += length * std::sin(from.heading);
    return p;
  }
  const double sgn = kind == 'L' ? 1.0 : -1.0;  // body turn per forward metre: sgn / radius
  const double phi = sgn * length / radius;
  p.heading = from.heading + phi;
  p.x += sgn * radius * (std::sin(p.heading) - std::sin(from.heading));
  p.y += sgn * radius * (std::cos(from.heading) - std::cos(p.heading));
  return p;
}

Pose2 rs_point(const Pose2& from, const RSPath& path, double s, int* direction) {
  Pose2 p = from;
  if (direction) *direction = 1;
  double left = std::max(0.0, s);
  for (std::size_t k = 0; k < path.segments.size(); ++k) {
    const RSSegment& g = path.segments[k];
    const double len = std::fabs(g.length);
    const bool last = k + 1 == path.segments.size();
    if (direction) *direction = g.length < 0 ? -1 : 1;
    if (left < len || last) {
      const double take = std::min(left, len);
      return rs_advance(p, g.kind, g.length < 0 ? -take : take, path.radius);
    }
    p = rs_advance(p, g.kind, g.length, path.radius);
    left -= len;
  }
  return p;
}

}  // namespace offroad
