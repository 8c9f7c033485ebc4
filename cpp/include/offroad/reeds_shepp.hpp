#pragma once
/// \file reeds_shepp.hpp
/// Reeds-Shepp curves (Reeds & Shepp 1990): the shortest paths of a car that
/// drives forward and in reverse with a minimum turning radius, as words of at
/// most five segments (L = left arc, S = straight, R = right arc).
///
/// Every candidate word is enumerated (the CSC, CCC, CCCC, CCSC and CCSCC
/// families with their time-flip, reflection and backwards variants), so a
/// caller can pick the shortest one that satisfies its own constraints (e.g.
/// "the last segment is driven forward").
///
/// Heading is the car body's orientation (rad, from +x towards +y). A
/// segment's length is signed: < 0 is driven in reverse (the car moves
/// opposite to its heading). 'L' turns the body counter-clockwise when driven
/// forward (and clockwise in reverse), 'R' the other way.

#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace offroad {

/// A planar pose: position [m] and body heading [rad].
struct Pose2 {
  double x{0.0};
  double y{0.0};
  double heading{0.0};
};

/// One segment of a Reeds-Shepp word.
struct RSSegment {
  char kind{'S'};      ///< 'L', 'S' or 'R'
  double length{0.0};  ///< [m], signed: < 0 is driven in reverse
};

/// A Reeds-Shepp path: its segments in driving order (zero-length ones left out).
struct RSPath {
  std::vector<RSSegment> segments;
  double radius{1.0};  ///< turning radius of the arcs [m]
  /// Total driven length: the sum of |length| [m].
  double length() const;
  /// Driven length in reverse [m].
  double reverse_length() const;
  /// Number of direction changes between consecutive segments.
  int cusps() const;
  /// The word, e.g. "L+S+R-" (sign = direction).
  std::string word() const;
};

/// A candidate in a fixed-size form (no heap memory), for searches that try
/// many of them.
struct RSWord {
  char kinds[5]{};
  double lengths[5]{};  ///< [m], signed
  int count{0};
  double radius{1.0};
  double length() const;
  RSPath path() const;
};

/// Every candidate into `out` (cleared first; its capacity is reused).
void reeds_shepp_words(const Pose2& from, const Pose2& to, double radius, std::vector<RSWord>& out);

/// Every Reeds-Shepp candidate from `from` to `to` with turning radius
/// `radius` > 0 (throws std::invalid_argument otherwise, or on non-finite poses).
std::vector<RSPath> reeds_shepp_candidates(const Pose2& from, const Pose2& to, double radius);

/// The shortest candidate, or (with `accept`) the shortest candidate accepted
/// by it; nullopt when none is accepted.
std::optional<RSPath> reeds_shepp_shortest(const Pose2& from, const Pose2& to, double radius,
                                           const std::function<bool(const RSPath&)>& accept = {});

/// The pose after driving arc length s (clamped to [0, path.length()]) along
/// `path` from `from`; with `direction`, the direction (+1 / -1) of the segment
/// holding s (the later one at a joint; +1 for an empty path).
Pose2 rs_point(const Pose2& from, const RSPath& path, double s, int* direction = nullptr);

/// The pose after one segment (`kind` 'L', 'S' or 'R', signed `length` [m]).
Pose2 rs_advance(const Pose2& from, char kind, double length, double radius);

}  // namespace offroad
