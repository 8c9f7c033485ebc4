// The row kernels, included once per instruction set by vector_rows.cpp,
// inside a namespace that defines `Lanes` (the vector width's operations) and
// under that instruction set's `#pragma GCC target`; `Single` (one lane, the
// tail of a row), RowScratch, RowConstants and kAllMoves come from the file. Not a
// header.

// The neighbour across move k of the cells a row pointer points at, from the
// pointers of rows r - 1, r and r + 1: constant offsets once k is.
inline const double* across(const double* const* rows, int k) {
  return rows[1 + kMoveRow[static_cast<std::size_t>(k)]] + kMoveCol[static_cast<std::size_t>(k)];
}

// The cost of move k of the X::W cells at j (elevation z, side-slope bits
// `side`), +inf where it is not allowed: evaluate_move's operations, or
// evaluate_general_move's (a climb, dz > 0, within the climb limit at the
// climb cost, any other move within the descent limit at the descent cost,
// and the side bit). With the cost +inf there, cost + V is the candidate bit
// for bit: C + V where the move is allowed, and +inf = 0 + inf where not (V is
// never -inf or NaN).
template <class X, bool General>
__attribute__((always_inline)) inline typename X::D row_move_cost(const RowConstants& rc, const double* const* zr,
                                                                  typename X::D z, typename X::S side, int j, int k) {
  using D = typename X::D;
  if constexpr (General) {
    const D dz = X::sub(X::load(across(zr, k) + j), z), rise = X::abs(dz);
    const typename X::M up = X::lt(X::set1(0.0), dz);
    const typename X::M ok =
        X::both(X::side_bit(side, k), X::le(rise, X::blend(up, X::set1(rc.limit[k]), X::set1(rc.descent_limit[k]))));
    return X::blend(
        ok, X::add(X::mul(rise, X::blend(up, X::set1(rc.slope_cost[k]), X::set1(rc.descent_cost[k]))),
                   X::set1(rc.distance_cost[k])),
        X::set1(kInfinity));
  } else {
    (void)side;
    const D rise = X::abs(X::sub(X::load(across(zr, k) + j), z));
    return X::blend(X::le(rise, X::set1(rc.limit[k])),
                    X::add(X::mul(rise, X::set1(rc.slope_cost[k])), X::set1(rc.distance_cost[k])),
                    X::set1(kInfinity));
  }
}

// The general kernels' move back: the cost of the neighbour across move k
// moving to the cell, +inf where not allowed. evaluate_general_move(zn, z):
// its dz is z - zn = -(zn - z) exactly, so it climbs where zn - z < 0, with
// the same rise, and the side slope of the move.
template <class X>
__attribute__((always_inline)) inline typename X::D row_back_cost(const RowConstants& rc, const double* const* zr,
                                                                  typename X::D z, typename X::S side, int j, int k) {
  using D = typename X::D;
  const D dz = X::sub(X::load(across(zr, k) + j), z), rise = X::abs(dz);
  const typename X::M up = X::lt(dz, X::set1(0.0));
  const typename X::M ok =
      X::both(X::side_bit(side, k), X::le(rise, X::blend(up, X::set1(rc.limit[k]), X::set1(rc.descent_limit[k]))));
  return X::blend(ok,
                  X::add(X::mul(rise, X::blend(up, X::set1(rc.slope_cost[k]), X::set1(rc.descent_cost[k]))),
                         X::set1(rc.distance_cost[k])),
                  X::set1(kInfinity));
}

// Step 1 of update_row for the X::W cells at j: with a marked cell among them,
// the Bellman update of each from the values as they are; otherwise (light)
// only the costs of their east and west moves, for step 2, their value staying
// as it is. The moves' costs are kept (+inf where a move is not allowed).
template <class X, bool General>
__attribute__((always_inline)) inline void row_bellman(const RowConstants& rc, const double* const* zr,
                                                       const double* const* vr, const std::uint8_t* side, int j,
                                                       bool full, RowScratch& s) {
  using D = typename X::D;
  const double* vc = vr[1];
  const D z = X::load(zr[1] + j);
  const typename X::S sb = X::side_load(side + j);
  const D old = X::load(vc + j);
  X::store(s.old + j, old);
  if (!full) {
    X::store(s.cost[0] + j, row_move_cost<X, General>(rc, zr, z, sb, j, 0));
    X::store(s.cost[4] + j, row_move_cost<X, General>(rc, zr, z, sb, j, 4));
    X::store(s.base + j, old);
    return;
  }
  D cand[8];
#pragma GCC unroll 8
  for (int k = 0; k < 8; ++k) {
    const D cost = row_move_cost<X, General>(rc, zr, z, sb, j, k);
    cand[k] = X::add(cost, X::load(across(vr, k) + j));
    X::store(s.cost[k] + j, cost);
  }
  const D best = X::min(X::min(X::min(cand[0], cand[1]), X::min(cand[2], cand[3])),
                        X::min(X::min(cand[4], cand[5]), X::min(cand[6], cand[7])));
  X::store(s.base + j, X::min(best, old));
}

// Step 3 for the X::W cells at j: the row's final values, the cells that
// dropped and the neighbours whose update that lowers.
template <class X, bool General>
__attribute__((always_inline)) inline void row_marks(const RowConstants& rc, const double* const* zr,
                                                     const double* const* vr, double* vc, const std::uint8_t* side,
                                                     int j, int bit, bool full, RowScratch& s, RowUpdate& out) {
  using D = typename X::D;
  using M = typename X::M;
  const D value = X::min(X::load(s.left + j), X::load(s.right + j));
  const D old = X::load(s.old + j);
  const M dropped = X::lt(value, old);
  if (!X::any(dropped)) return;
  const D z = X::load(zr[1] + j);
  const typename X::S sb = X::side_load(side + j);
  if constexpr (General) {
    // the moves back, whose costs the neighbours' own updates form
#pragma GCC unroll 8
    for (int k = 0; k < 8; ++k) X::store(s.cost[k] + j, row_back_cost<X>(rc, zr, z, sb, j, k));
  } else if (!full) {  // a light group that step 2 lowered: the costs of its other moves now (symmetric: the moves back)
#pragma GCC unroll 8
    for (int k = 0; k < 8; ++k)
      if (k != 0 && k != 4) X::store(s.cost[k] + j, row_move_cost<X, false>(rc, zr, z, sb, j, k));
  }
  X::store(vc + j, X::blend(dropped, value, old));
  X::store(s.final + 1 + j, value);
  out.changed |= std::uint64_t{X::bits(dropped)} << bit;
  out.least = std::min(out.least, X::least(X::blend(dropped, value, X::set1(kInfinity))));
#pragma GCC unroll 8
  for (int k = 0; k < 8; ++k) {
    if (k == 0 || k == 4) continue;  // along the row: below
    // lowered_neighbours: cost back + V < V(next), for an allowed move back (cost +inf otherwise) of a cell that
    // dropped; symmetric, the move back costs what the move does
    const M low = X::both(dropped, X::lt(X::add(X::load(s.cost[k] + j), value), X::load(across(vr, k) + j)));
    out.lowered[k] |= std::uint64_t{X::bits(low)} << bit;
  }
}

// Step 3 along the row, for the X::W cells at j: the east and west
// neighbours' values are the row's final ones (s.final, with the cells either
// side of the row at its ends). s.cost[0] and [4] are the moves back there
// (row_marks put the general kernels' there).
template <class X>
__attribute__((always_inline)) inline void row_marks_along(int j, int bit, const RowScratch& s, std::uint64_t changed,
                                                           RowUpdate& out) {
  using D = typename X::D;
  using M = typename X::M;
  const unsigned mine = static_cast<unsigned>((changed >> bit) & ((std::uint64_t{1} << X::W) - 1));
  if (mine == 0) return;
  const D value = X::load(s.final + 1 + j);
  const M east = X::lt(X::add(X::load(s.cost[0] + j), value), X::load(s.final + 2 + j));
  const M west = X::lt(X::add(X::load(s.cost[4] + j), value), X::load(s.final + j));
  out.lowered[0] |= std::uint64_t{X::bits(east) & mine} << bit;
  out.lowered[4] |= std::uint64_t{X::bits(west) & mine} << bit;
}

// For the X::W pairs of cells (j + i, j + i + 1), j + i + 1 < n: bit j + i of
// `east` where the west move of the second improves it from the first, of
// `west` where the east move of the first improves it from the second.
template <class X>
__attribute__((always_inline)) inline void along_improves(int j, const RowScratch& s, std::uint64_t& east,
                                                          std::uint64_t& west) {
  using D = typename X::D;
  const D here = X::load(s.base + j), next = X::load(s.base + j + 1);
  east |= std::uint64_t{X::bits(X::lt(X::add(X::load(s.cost[4] + j + 1), here), next))} << j;
  west |= std::uint64_t{X::bits(X::lt(X::add(X::load(s.cost[0] + j), next), here))} << j;
}

// Step 2's scans. Each is cut into kSegments pieces scanned side by side
// (the latency of one chain of additions and minima is what a scan costs),
// each piece starting from its own first cell; then each piece takes in the
// value carried from the one before, for as long as that improves it: where
// it no longer does, the piece's own values are the scan's from there on
// (cost + V grows with V), so the result is the one long scan's, bit for bit.
constexpr int kSegments = 4;

inline void along_scans(RowScratch& s, int east_from, int n, int west_from) {
  const int east_len = n - east_from, west_len = west_from + 1;
  const int el = (east_len + kSegments - 1) / kSegments, wl = (west_len + kSegments - 1) / kSegments;
  double lv[kSegments], rv[kSegments];
  for (int q = 0; q < kSegments; ++q) {
    const int e = east_from + q * el, w = west_from - q * wl;
    lv[q] = e < n ? s.base[e] : 0.0;
    rv[q] = w >= 0 ? s.base[w] : 0.0;
  }
  const int steps = std::max(el, wl);
  for (int i = 1; i < steps; ++i) {
#pragma GCC unroll 4
    for (int q = 0; q < kSegments; ++q) {
      const int e = east_from + q * el + i, w = west_from - q * wl - i;
      if (i < el && e < n) {
        lv[q] = std::min(s.base[e], s.cost[4][e] + lv[q]);
        s.left[e] = lv[q];
      }
      if (i < wl && w >= 0) {
        rv[q] = std::min(s.base[w], s.cost[0][w] + rv[q]);
        s.right[w] = rv[q];
      }
    }
  }
  // The carries from piece to piece.
  for (int q = 1; q < kSegments; ++q) {
    for (int e = east_from + q * el; e < n; ++e) {
      const double carried = s.cost[4][e] + s.left[e - 1];
      if (!(carried < s.left[e])) break;
      s.left[e] = carried;
    }
    for (int w = west_from - q * wl; w >= 0; --w) {
      const double carried = s.cost[0][w] + s.right[w + 1];
      if (!(carried < s.right[w])) break;
      s.right[w] = carried;
    }
  }
}

template <bool General>
int update_row_lanes(const MoveCosts& mc, double* v, Index r, Index c0, int n, int bit0, std::uint64_t marked,
                     RowUpdate& out) {
  const RowConstants rc(mc);
  // the side-slope bits of the row's cells; every move passes without a side limit
  const std::uint8_t* side = General && mc.side != nullptr ? mc.side + r * mc.cols + c0 : kAllMoves;
  const double* zc = mc.zp + mc.padded(r, c0);
  double* vc = v + r * mc.cols + c0;
  // rows r - 1, r and r + 1 (the neighbours at constant offsets from three pointers)
  const double* const zr[3] = {zc - mc.padded_cols, zc, zc + mc.padded_cols};
  const double* const vr[3] = {vc - mc.cols, vc, vc + mc.cols};
  RowUpdate acc;  // this row's, kept in registers
  RowScratch s;
  // 1. The Bellman update of every cell from the values as they are.
  int j = 0;
  // full: whether the cells at j (k of them) have a mark
  auto full = [&](int j, int k) { return ((marked >> (bit0 + j)) & ((std::uint64_t{1} << k) - 1)) != 0; };
  for (; j + Lanes::W <= n; j += Lanes::W) row_bellman<Lanes, General>(rc, zr, vr, side, j, full(j, Lanes::W), s);
  for (; j < n; ++j) row_bellman<Single, General>(rc, zr, vr, side, j, full(j, 1), s);
  // 2. Along the row: the cheapest way to each cell from the others by east and west moves, as two scans,
  // eastwards (left) and westwards (right), run side by side. Each step is a move's candidate, cost + V, the
  // Bellman update's operations; a route along the row runs one way only, every move costing more than
  // nothing, so the smaller of the two scans is the row's value given its neighbouring rows. Step 1 read
  // the cells beyond the row's ends already.
  // The eastward scan starts at the first cell whose west move improves the next one, the westward scan at
  // the last cell whose east move improves the one before (none: that scan has nothing to do).
  std::uint64_t east = 0, west = 0;  // bit j: the pair (j, j + 1) improves
  for (j = 0; j + Lanes::W <= n - 1; j += Lanes::W) along_improves<Lanes>(j, s, east, west);
  for (; j < n - 1; ++j) along_improves<Single>(j, s, east, west);
  for (int i = 0; i < n; ++i) s.left[i] = s.right[i] = s.base[i];
  const int from_west = east != 0 ? __builtin_ctzll(east) : n - 1;     // scan east over [from_west, n)
  const int from_east = west != 0 ? 64 - __builtin_clzll(west) : 0;  // scan west over [0, from_east]
  along_scans(s, from_west, n, from_east);
  // 3. Write the values that dropped, and mark the neighbours that lowers.
  s.final[0] = vc[-1];
  s.final[n + 1] = vc[n];
  for (int i = 0; i < n; ++i) s.final[1 + i] = s.old[i];
  for (j = 0; j + Lanes::W <= n; j += Lanes::W)
    row_marks<Lanes, General>(rc, zr, vr, vc, side, j, bit0 + j, full(j, Lanes::W), s, acc);
  for (; j < n; ++j) row_marks<Single, General>(rc, zr, vr, vc, side, j, bit0 + j, full(j, 1), s, acc);
  if (acc.changed != 0) {
    for (j = 0; j + Lanes::W <= n; j += Lanes::W) row_marks_along<Lanes>(j, bit0 + j, s, acc.changed, acc);
    for (; j < n; ++j) row_marks_along<Single>(j, bit0 + j, s, acc.changed, acc);
  }
  out.changed |= acc.changed;
  for (int k = 0; k < 8; ++k) out.lowered[k] |= acc.lowered[k];
  out.least = std::min(out.least, acc.least);
  return n;
}

int update_row_symmetric(const MoveCosts& mc, double* v, Index r, Index c0, int n, int bit0, std::uint64_t marked,
                         RowUpdate& out) {
  return update_row_lanes<false>(mc, v, r, c0, n, bit0, marked, out);
}
int update_row_general(const MoveCosts& mc, double* v, Index r, Index c0, int n, int bit0, std::uint64_t marked,
                       RowUpdate& out) {
  return update_row_lanes<true>(mc, v, r, c0, n, bit0, marked, out);
}

// The policy pass's Bellman update of the X::W cells at j: the smallest
// candidate and its action (the lowest reaching it; 0 where it is +inf), as
// best_move gives them, every move's side bit included.
template <class X, bool General>
__attribute__((always_inline)) inline void policy_group(const RowConstants& rc, const double* const* zr,
                                                        const double* const* vr,
                                                        const std::uint8_t* side_j, int j, double* best,
                                                        double* action) {
  using D = typename X::D;
  const D z = X::load(zr[1] + j);
  const typename X::S sb = X::side_load(side_j);
  D cand[8];
#pragma GCC unroll 8
  for (int k = 0; k < 8; ++k) cand[k] = X::add(row_move_cost<X, General>(rc, zr, z, sb, j, k), X::load(across(vr, k) + j));
  const D b = X::min(X::min(X::min(cand[0], cand[1]), X::min(cand[2], cand[3])),
                     X::min(X::min(cand[4], cand[5]), X::min(cand[6], cand[7])));
  D a = X::set1(0.0);
#pragma GCC unroll 8
  for (int k = 7; k >= 0; --k) a = X::blend(X::eq(cand[k], b), X::set1(k + 1.0), a);
  X::store(best + j, b);
  X::store(action + j, X::blend(X::eq(b, X::set1(kInfinity)), X::set1(0.0), a));
}

template <bool General>
void policy_row_lanes(const MoveCosts& mc, const double* v, Index r, Index c0, Index c1, double* __restrict best,
                      double* __restrict action) {
  const RowConstants rc(mc);
  const Index n = c1 - c0;
  const double* zc = mc.zp + mc.padded(r, c0);
  const double* vc = v + r * mc.cols + c0;
  const double* const zr[3] = {zc - mc.padded_cols, zc, zc + mc.padded_cols};
  const double* const vr[3] = {vc - mc.cols, vc, vc + mc.cols};
  const std::uint8_t* side = General && mc.side != nullptr ? mc.side + r * mc.cols + c0 : nullptr;
  Index j = 0;
  for (; j + Lanes::W <= n; j += Lanes::W)
    policy_group<Lanes, General>(rc, zr, vr, side != nullptr ? side + j : kAllMoves, static_cast<int>(j), best, action);
  for (; j < n; ++j) {
    const std::uint8_t one = side != nullptr ? side[j] : 0xFF;
    const double* const zj[3] = {zr[0] + j, zr[1] + j, zr[2] + j};
    const double* const vj[3] = {vr[0] + j, vr[1] + j, vr[2] + j};
    policy_group<Single, General>(rc, zj, vj, &one, 0, best + j, action + j);
  }
}

void interior_row_lanes(const MoveCosts& mc, const double* v, Index r, Index c0, Index c1, double* __restrict best,
                        double* __restrict action) {
  policy_row_lanes<false>(mc, v, r, c0, c1, best, action);
}

void interior_row_general_lanes(const MoveCosts& mc, const double* v, Index r, Index c0, Index c1,
                                double* __restrict best, double* __restrict action) {
  policy_row_lanes<true>(mc, v, r, c0, c1, best, action);
}
