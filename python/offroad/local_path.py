"""Local path planning (the paper's LPP): fillets, the TPSM and trajectories.

The geometry and the speed profile are computed by the compiled core; this
module holds the TPSM's configuration (:class:`TPSMConfig`, also from TOML),
turns routes into waypoints and wraps the result as a :class:`Trajectory`.

The TPSM's transition table (docs/tpsm.md#tpsm-table; the paper's figure is missing, so
this is our reading). Inputs: the speed v_T and the directions mu_{k-1,k},
mu_{k,k+1} of the legs around the next corner. Propositions at the start of a
phase:

- p0: the normal force stays above ``normal_force_margin * m g`` ahead at this speed;
- p1: straight: no turn under way or braked for;
- p2: v_T below the allowed speed (v0, or a turn's or the normal force's limit);
- p3: v_T at the allowed speed;
- p4: every turn within reach is feasible at v0 (v0 / rho <= psi_dot_max and,
  when set, v0^2 / rho <= a_lat_max).

========  =======================================================  ======
rule      condition                                                output
========  =======================================================  ======
1         not p0: the normal force would fail ahead                DEC
2         p0, not p4: a turn ahead or under way needs a lower      DEC
          speed than v_T
3         p0, the end of the path ahead with a lower end speed,    DEC
          or a known speed limit (``speed_limits``) below v_T
4         p0, p2, nothing ahead to brake for                        ACC
5         p0, p3 (at v0, a turn's speed or the normal force's)      CV
========  =======================================================  ======

ACC is +accel_max, DEC is -decel_max and CV is 0: the profile is the fastest
one under the limits, so every phase has constant acceleration and the
trajectory's breakpoints are where a phase or a path piece ends.
"""
from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import List, NamedTuple, Optional, Tuple

import numpy as np

from . import _core
from .base import checks
from .base.errors import OffroadError
from .base.limits import check_samples, core_max_samples
from .base.params import typed_field, validated

__all__ = [
    "TPSMConfig",
    "Trajectory",
    "TrajectorySample",
    "plan_local_path",
    "route_surface",
    "route_waypoints",
    "terrain_surface",
    "trajectory_from_route",
]

_INF = math.inf
_TPSM_OPTIONAL = ("lateral_accel_max", "v_start", "v_end")


@dataclass(frozen=True)
class TPSMConfig:
    """Configuration of the trajectory planning state machine and the vehicle it plans for.

    Parameters
    ----------
    v0 : float
        Nominal speed [m/s]. Default 2 m/s, the paper's example.
    rho : float
        Fillet radius at the corners [m] (lowered where corners are close or an
        arc would enter an obstacle). Default 6 m, which reproduces the paper's
        printed breakpoints.
    psi_dot_max : float
        Yaw-rate limit [rad/s]: on an arc of radius r the speed is at most
        ``psi_dot_max * r``. Default 1 rad/s (the paper's).
    accel_max, decel_max : float
        Acceleration and braking limits [m/s^2]. Defaults 1.0 and 2.0, gentle
        values for an off-road car (about 0.1 g and 0.2 g).
    lateral_accel_max : float or None
        Optional limit on v^2 / r [m/s^2]; None for none (the paper has only the yaw rate).
    mass : float
        Vehicle mass [kg] for the normal force (default 1500 kg); the speed
        limits do not depend on it, the reported forces do.
    normal_force_margin : float
        The normal force must stay >= this fraction of m g (default 0.1: a car
        near zero normal force can neither steer nor brake; 0 is the paper's F_N > 0).
    normal_force_step : float
        Spacing [m] of the normal-force checks along the path on a surface
        (default 0.25 m); at most ``offroad.limits.max_samples`` checks along a
        path (more is refused when the trajectory is planned).
    v_start : float or None
        Speed at the start [m/s]. None starts as fast as the path allows: the
        lowest of v0, the first speed cap and the speed from which the car can
        still brake to the next caps in time. A given v_start above that is
        refused, naming v_start.
    v_end : float or None
        Highest speed at the end [m/s] (0 stops at the goal); None leaves the end free.
    gravity : float
        [m/s^2], default 9.80665.

    Every value must be a real number (int, float, NumPy scalar or 0-d array;
    not bool or str). Speeds must have finite squares (below 1e154 m/s);
    ``psi_dot_max`` and ``lateral_accel_max`` may be ``math.inf`` (no limit; the
    latter is then stored as None). The values are checked by the C++
    ``ProfileLimits`` (``validate()``; its messages name ``TPSMConfig``), all but
    ``rho``, the fillet radius, which is the path's.
    """

    v0: float = 2.0
    rho: float = 6.0
    psi_dot_max: float = 1.0
    accel_max: float = 1.0
    decel_max: float = 2.0
    lateral_accel_max: Optional[float] = None
    mass: float = 1500.0
    normal_force_margin: float = 0.1
    normal_force_step: float = 0.25
    v_start: Optional[float] = None
    v_end: Optional[float] = None
    gravity: float = 9.80665

    def __post_init__(self) -> None:
        for f in fields(self):
            v = typed_field("TPSMConfig", f.name, getattr(self, f.name), optional=f.name in _TPSM_OPTIONAL,
                       nan_is_none=f.name in ("v_start", "v_end"))
            object.__setattr__(self, f.name, v)
        # The path's radius: FilletPath checks it when the path is built; asked for here, as the profile's
        # limits are, so that a TPSMConfig that exists can plan.
        if not (math.isfinite(self.rho) and self.rho > 0):
            raise OffroadError(f"TPSMConfig.rho = {self.rho:.10g}: expected a finite radius > 0 m")  # C++'s number format
        validated(self._core_limits(), "TPSMConfig")
        if self.lateral_accel_max == _INF:  # no limit, stored as None
            object.__setattr__(self, "lateral_accel_max", None)

    @classmethod
    def from_toml(cls, path, table: Optional[str] = "tpsm") -> "TPSMConfig":
        """Reads the ``[tpsm]`` table (or ``table``; None for the top level) of a TOML file.

        Unknown keys are refused, naming the key and the file.
        """
        if sys.version_info >= (3, 11):
            import tomllib
        else:  # pragma: no cover - Python 3.9/3.10
            import tomli as tomllib
        p = Path(path)
        try:
            data = tomllib.loads(p.read_text())
        except FileNotFoundError:
            raise OffroadError(f"{p}: no such file") from None
        except tomllib.TOMLDecodeError as exc:
            raise OffroadError(f"{p}: not valid TOML ({exc})") from None
        if table is not None:
            if table not in data:
                raise OffroadError(f"{p}: no [{table}] table (found {sorted(data) or 'nothing'})")
            data = data[table]
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise OffroadError(f"{p}: unknown TPSM setting(s) {', '.join(unknown)}; known: {', '.join(sorted(known))}")
        try:
            return cls(**data)
        except OffroadError as exc:
            raise OffroadError(f"{p}: {exc}") from None

    def to_dict(self) -> dict:
        """The settings as a dict (the keys of :meth:`from_toml`)."""
        return asdict(self)

    def _core_limits(self, speed_limits=(), max_samples: Optional[int] = None) -> _core.ProfileLimits:
        """The C++ ProfileLimits of this configuration (None as inf or NaN), with the caller's speed limits
        ((s0, s1, v) triples) and ``max_samples`` (None: the struct's default)."""
        nan = math.nan
        extra = {} if max_samples is None else {"max_samples": max_samples}
        return _core.ProfileLimits(
            v0=self.v0, psi_dot_max=self.psi_dot_max, accel_max=self.accel_max, decel_max=self.decel_max,
            lateral_accel_max=_INF if self.lateral_accel_max is None else self.lateral_accel_max,
            v_start=nan if self.v_start is None else self.v_start, v_end=nan if self.v_end is None else self.v_end,
            mass=self.mass, gravity=self.gravity, normal_force_margin=self.normal_force_margin,
            normal_force_step=self.normal_force_step, **extra,
            speed_limits=[_core.SpeedLimit(s0, s1, v) for s0, s1, v in speed_limits],
        )


class TrajectorySample(NamedTuple):
    """r_d(t) and its derivatives at the times asked for (arrays)."""

    t: np.ndarray
    position: np.ndarray  # (n, 2) [m]
    velocity: np.ndarray  # (n, 2) [m/s]
    acceleration: np.ndarray  # (n, 2) [m/s^2]
    s: np.ndarray  # arc length [m]
    speed: np.ndarray  # [m/s]
    tangential_acceleration: np.ndarray  # ds2/dt2 [m/s^2]


def _speed_limits(limits, what: str = "speed_limits") -> List[Tuple[float, float, float]]:
    """The caller's speed limits as sorted (s0, s1, v) float triples: finite, s0 < s1, v > 0.

    The types are checked here, the values by ProfileLimits.validate (in the caller's order, so that
    its message names the caller's index), but for v = 0: refused anywhere here, by the C++ side
    only where it overlaps the path.
    """
    if limits is None:
        return []
    if isinstance(limits, (str, bytes)):
        raise OffroadError(f"{what} must be a list of (s0, s1, v) intervals, got {limits!r}"[:300])
    try:
        items = list(limits)
    except TypeError:
        raise OffroadError(f"{what} must be a list of (s0, s1, v) intervals, got {limits!r}"[:300]) from None
    check_samples(len(items), what)
    out = []
    for k, item in enumerate(items):
        try:
            triple = list(item)
        except TypeError:
            triple = None
        if triple is None or len(triple) != 3 or isinstance(item, (str, bytes)):
            raise OffroadError(f"{what}[{k}] must be (s0, s1, v) [m, m, m/s], got {item!r}"[:300])
        out.append(tuple(typed_field(f"{what}[{k}]", name, x) for name, x in zip(("s0", "s1", "v"), triple)))
    validated(_core.ProfileLimits(speed_limits=[_core.SpeedLimit(*t) for t in out]))  # the values, in the caller's order
    for k, (s0, s1, v) in enumerate(out):
        if v == 0:  # C++ refuses a stop only where it overlaps the path; Python's rule is v > 0 anywhere
            raise OffroadError(f"{what}[{k}] = {items[k]!r}: a limit of 0 m/s is a stop before s0, which a profile "
                               f"cannot drive through; plan to the stop instead: trajectory.retimed(0, s0, v_end=0)"[:300])
    return sorted(out)


def _core_surface(surface):
    return None if surface is None else (surface if isinstance(surface, _core.Surface) else _SurfaceAdapter(surface))


class Trajectory:
    """A time-parameterised trajectory along a fillet path (see :func:`plan_local_path`).

    ``speed_limits`` holds the caller's speed limits it was planned with, as
    sorted (s0, s1, v) intervals along its own arc length.
    """

    def __init__(self, core, config: TPSMConfig, waypoints: np.ndarray, terrain=None, surface=None,
                 speed_limits=()):
        self._core = core
        self.config = config
        self.waypoints = waypoints
        self.terrain = terrain
        self.surface = surface
        self.speed_limits = list(speed_limits)

    @property
    def length(self) -> float:
        """Path length [m]."""
        return self._core.length

    @property
    def duration(self) -> float:
        """Time to drive the path [s]."""
        return self._core.duration

    @property
    def breakpoints_s(self) -> np.ndarray:
        """Arc length at the end of each piece (line or arc) [m]; the last is the length."""
        return np.asarray(self._core.path.breakpoints)

    @property
    def breakpoints_t(self) -> np.ndarray:
        """Times where the acceleration of r_d jumps (phase changes and piece joints) [s]."""
        return np.asarray(self._core.breakpoints_t)

    @property
    def corner_radii(self) -> np.ndarray:
        """Fillet radius at each interior waypoint [m] (0 where the path does not turn)."""
        return np.asarray(self._core.path.corner_radii)

    @property
    def pieces(self) -> List[dict]:
        """The path's pieces: kind ('line'/'arc'), s0, length, start, heading, curvature, radius, corner."""
        return self._core.path.pieces

    @property
    def tpsm_trace(self) -> List[dict]:
        """The TPSM states along the path, one dict per phase.

        Keys: output ('ACC', 'DEC', 'CV'), rule (row of the table in this
        module's docstring), cap (what the phase brakes for or holds: 'nominal',
        'turn', 'normal_force', 'end', 'known space' for ``speed_limits``), s0, s1, t0, t1, v0, v1, accel and
        propositions {'p0': ..., 'p4': ...}.
        """
        return self._core.phases

    @property
    def speed_caps(self) -> List[Tuple[float, float, float, str]]:
        """The speed limit along s as (s0, s1, cap [m/s], source) intervals; source 'known space' for ``speed_limits``."""
        return self._core.caps

    def retimed(self, s0: float = 0.0, s1: Optional[float] = None, *, v_start: Optional[float] = None,
                v_end="config", speed_limits=None) -> "Trajectory":
        """A new trajectory on the stretch [s0, s1] of this one's path, with a fresh speed profile.

        The path is :meth:`offroad._core.FilletPath.slice`: exactly the same
        geometry, arc length re-based at 0 (``new.evaluate(s - s0)`` is
        ``self.evaluate(s)``). The profile has this trajectory's TPSMConfig and
        surface, with ``v_start`` (None: as fast as the path allows; e.g. the
        car's current speed) and ``v_end`` ('config' keeps the config's, None
        leaves the end free, 0 stops at s1) overridden. ``speed_limits``:
        (s0, s1, v) intervals along *this* trajectory's arc length (as ``s0``
        and ``s1``), moved to the slice's; None keeps this trajectory's own
        ``speed_limits``, [] drops them. ``s1`` defaults to the length.
        """
        a = checks.number("", "s0", s0, positive=False, expect="a finite arc length [m]")
        b = self.length if s1 is None else checks.number("", "s1", s1, positive=False, expect="a finite arc length [m]")
        if not (0 <= a < b <= self.length * (1 + 1e-12)):
            raise OffroadError(f"retimed(s0, s1) needs 0 <= s0 < s1 <= the length {self.length!r} m, got s0 = {s0!r}, "
                               f"s1 = {s1!r}")
        if isinstance(v_end, str):
            if v_end != "config":
                raise OffroadError(f"v_end must be a speed >= 0 m/s, None (free) or 'config', got {v_end!r}")
            v_end = self.config.v_end
        config = replace(self.config, v_start=v_start, v_end=v_end)  # TPSMConfig checks both
        limits = self.speed_limits if speed_limits is None else _speed_limits(speed_limits)
        moved = [(max(lo, a) - a, min(hi, b) - a, v) for lo, hi, v in limits if min(hi, b) > max(lo, a)]
        path = self._core.path.slice(a, min(b, self.length))
        core = _core.Trajectory(path, config._core_limits(moved, core_max_samples()), surface=_core_surface(self.surface))
        return Trajectory(core, config, np.asarray(path.waypoints), terrain=self.terrain, surface=self.surface,
                          speed_limits=moved)

    def sample(self, t) -> TrajectorySample:
        """r_d, its first and second derivatives, s, speed and ds2/dt2 at times ``t`` (clamped to [0, duration]).

        ``t``: a finite number or 1-D array of real numbers, at most ``offroad.limits.max_samples`` of them.
        """
        tt = checks.real_array(t, "t", "times in seconds", what="Trajectory.sample(t)")
        r, v, a, s, speed, acc = self._core.sample(tt)
        return TrajectorySample(tt, r, v, a, s, speed, acc)

    def evaluate(self, s) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions (n, 2), unit tangents (n, 2) and signed curvatures at arc lengths ``s`` (clamped to [0, length])."""
        ss = checks.real_array(s, "s", "arc lengths in metres", what="Trajectory.evaluate(s)")
        pos, tan, kappa, _ = self._core.path.evaluate(ss)
        return pos, tan, kappa

    def time_at(self, s) -> np.ndarray:
        """Time at which arc length ``s`` is reached (clamped to [0, length]); an array of the shape of ``s``."""
        flat = checks.real_array(s, "s", "arc lengths in metres", what="Trajectory.time_at(s)", flatten=True)
        return np.asarray(self._core.time_at(flat.reshape(np.shape(s))))

    def normal_force(self, s, v) -> float:
        """Normal force [N] at arc length s and speed v (m g without a surface).

        ``s`` and ``v`` must be finite real numbers, and ``v``'s square finite too (below 1e154 m/s).
        """
        s_ = checks.number("", "s", s, positive=False, expect="a finite arc length [m]")
        v_ = checks.number("", "v", v, positive=False, expect="a finite speed [m/s]")
        return self._core.normal_force(s_, v_)  # the core refuses a v whose square overflows, naming v

    def slow_stretches(self, min_speed: float = 0.05) -> List[dict]:
        """Where the planned speed falls below ``min_speed`` (the controller's floor, see :func:`offroad.simulate`).

        One dict per stretch: t0, t1, s0, s1, lowest (speed), s_lowest, at_start, at_end (the planned
        stop when ``v_end`` is below ``min_speed``), cap ('turn', 'normal_force', 'nominal', 'end'),
        cap_speed, corner and radius (for a turn) and cause (in words, with what to change). A stretch
        that is not at the end cannot be driven by :func:`offroad.simulate` with this ``min_speed``.
        """
        v = checks.number("", "min_speed", min_speed, expect="a finite speed > 0 m/s")
        return self._core.slow_stretches(v)

    def __repr__(self) -> str:
        outs = "/".join(p["output"] for p in self.tpsm_trace)
        return f"<Trajectory {self.length:.3f} m in {self.duration:.3f} s, {len(self.pieces)} pieces, TPSM {outs}>"


def _waypoints(waypoints) -> np.ndarray:
    w = None
    if not isinstance(waypoints, (str, bytes)):
        try:
            w = np.asarray(waypoints)
        except (TypeError, ValueError):
            w = None
    if w is None or w.dtype.kind not in "iuf" or w.ndim != 2 or w.shape[1] != 2 or checks.holds_bool(waypoints):
        raise OffroadError(f"waypoints must be an (N, 2) array of x, y in metres, got {waypoints!r}"[:300])
    check_samples(w.shape[0], "waypoints")
    w = w.astype(float, copy=False)
    if w.shape[0] < 2:
        raise OffroadError(f"waypoints must hold at least two points, got {w.shape[0]}")
    bad = ~np.isfinite(w).all(axis=1)
    if bad.any():
        k = int(np.argmax(bad))
        raise OffroadError(f"waypoint {k} ({float(w[k, 0])}, {float(w[k, 1])}) is not finite")
    return np.ascontiguousarray(w)


class _SurfaceAdapter:
    """Gives the core (fx, fy, fxx, fxy, fyy) from an offroad.Surface or a callable."""

    def __init__(self, surface):
        self.surface = surface

    def derivatives(self, x, y):
        s = self.surface
        if hasattr(s, "gradient") and hasattr(s, "hessian"):
            fx, fy = s.gradient(x, y)
            fxx, fxy, fyy = s.hessian(x, y)
            return float(fx), float(fy), float(fxx), float(fxy), float(fyy)
        return tuple(float(v) for v in s(x, y))


def terrain_surface(terrain, window=None):
    """The C2 surface of a terrain in its metric frame; nodata cells filled with the nearest valid elevation.

    The fill only keeps the spline defined: the planner never routes through
    nodata cells, but their neighbours' curvature near them is not to be trusted.
    ``window=(r0, r1, c0, c1)`` splines only those rows and columns (half-open),
    still in the whole terrain's metric frame (a large DEM's spline takes 16
    numbers a cell).
    """
    rows, cols = terrain.shape
    r0, r1, c0, c1 = (0, rows, 0, cols) if window is None else window
    z = terrain.elevation[r0:r1, c0:c1]
    bad = ~np.isfinite(z)
    if bad.all():
        raise OffroadError("the terrain has no finite elevation to build a surface from"
                           + ("" if window is None else f" in rows {r0}..{r1 - 1}, cols {c0}..{c1 - 1}"))
    if not bad.any() and window is None:
        return _core.Surface.from_terrain(terrain)
    if bad.any():
        from scipy import ndimage

        idx = ndimage.distance_transform_edt(bad, return_distances=False, return_indices=True)
        z = z[tuple(idx)]
    origin = terrain.metric_frame.point((r0, c0))  # the window's north-west cell centre, in the metric frame
    return _core.Surface.from_grid(np.ascontiguousarray(z), terrain.cell_size, origin=(float(origin[0]), float(origin[1])))


def plan_local_path(waypoints, config: Optional[TPSMConfig] = None, terrain=None, *, surface=None,
                    arc_sample_step: Optional[float] = None, speed_limits=None) -> Trajectory:
    """Fillet path and TPSM trajectory through ``waypoints``.

    Parameters
    ----------
    waypoints : (N, 2) array_like
        x, y in metres (x east, y north); with a terrain, in its local metric
        frame (:meth:`offroad.Terrain.metric_xy_of`: (0, 0) at the centre of the
        south-west cell).
    config : TPSMConfig, optional
        Defaults to ``TPSMConfig()`` (the paper's example values).
    terrain : offroad.Terrain, optional
        Arcs are kept out of its obstacle cells (radii lowered), and, unless
        ``surface`` is given, the normal force is checked on the terrain's
        surface (:func:`terrain_surface`).
    surface : optional
        A surface z = f(x, y) for the normal-force check: an ``offroad.Surface``
        (``gradient`` and ``hessian`` methods) or a callable
        ``f(x, y) -> (fx, fy, fxx, fxy, fyy)``.
    arc_sample_step : float, optional
        Spacing [m] of the samples at which arcs are tested against the
        terrain's obstacles (default a quarter of the smaller cell side). An
        arc between two free samples can still clip an obstacle's corner by up
        to half the spacing; give a finer step to bound that. At most
        ``offroad.limits.max_samples`` samples on the arcs (more is refused).
    speed_limits : list of (s0, s1, v), optional
        Speed limits the caller knows of (e.g. space the sensors have not
        cleared), in m/s on arc-length intervals [s0, s1] m along the path:
        merged into the speed caps (source 'known space' in
        :attr:`Trajectory.speed_caps` and :attr:`Trajectory.tpsm_trace`), so
        the profile brakes to them like to any other cap. Any order (sorted);
        finite, s0 < s1, v > 0. A limit of 0 (a stop) is refused: plan to the
        stop instead (``trajectory.retimed(0, s0, v_end=0)``).

    The waypoints (at most ``offroad.limits.max_samples``) must be finite, within
    +-1e150 m, and no two consecutive ones the same point (closer than 1e-9 of
    their distance from the origin); a 180 degree reversal is refused.

    Returns
    -------
    Trajectory
    """
    w = _waypoints(waypoints)
    config = TPSMConfig() if config is None else config
    if not isinstance(config, TPSMConfig):
        raise OffroadError(f"config must be an offroad.TPSMConfig, got {type(config).__name__}")
    obstacles, dx, dy = None, 1.0, 1.0
    if terrain is not None:
        obstacles = np.ascontiguousarray(terrain.obstacles != 0, dtype=np.uint8)
        dx, dy = terrain.cell_size
        if surface is None:
            surface = terrain_surface(terrain)
    step = 0.25 * min(dx, dy) if terrain is not None else 0.1
    if arc_sample_step is not None:
        step = checks.number("", "arc_sample_step", arc_sample_step, expect="a length > 0 m and finite")
    limits = _speed_limits(speed_limits)
    cap = core_max_samples()
    path = _core.FilletPath(w, config.rho, obstacles, dx, dy, step, cap)
    core = _core.Trajectory(path, config._core_limits(limits, cap), surface=_core_surface(surface))
    return Trajectory(core, config, w, terrain=terrain, surface=surface, speed_limits=limits)


def route_waypoints(route, terrain, *, shortcut: bool = True, slope_limit=None) -> np.ndarray:
    """Waypoints (N, 2) in the terrain's local metric frame from a planned route.

    Moves of equal direction are merged. With ``shortcut`` (default) the route
    is cut short by straight segments wherever the segment stays off obstacles
    (every cell it touches is free) and within ``slope_limit`` (sampled at most
    one cell apart); ``slope_limit`` is required then (the route's own limit:
    ``solution.slope_limit``, or a weather condition).
    """
    cells = np.ascontiguousarray(np.asarray(route.cells, dtype=np.int64))
    if cells.ndim != 2 or cells.shape[0] == 0:
        raise OffroadError(f"the route has no cells (reachable: {getattr(route, 'reachable', '?')}, "
                           f"reason: {getattr(route, 'reason', None)})")
    if shortcut:
        if slope_limit is None:
            raise OffroadError("shortcut=True needs slope_limit (the limit the route was planned with)")

        keep = _core.shortcut_route(terrain.elevation, terrain.cell_size[0], terrain.cell_size[1],
                                    np.ascontiguousarray(terrain.obstacles != 0, dtype=np.uint8), cells,
                                    checks.slope_limit(slope_limit))
    else:
        keep = _core.merge_straight_moves(cells)
    x, y = terrain.metric_xy_of(keep[:, 0], keep[:, 1])
    return np.column_stack([x, y])


def trajectory_from_route(route, terrain, config: Optional[TPSMConfig] = None, *, shortcut: bool = True,
                          slope_limit=None, surface=None) -> Trajectory:
    """:func:`route_waypoints` then :func:`plan_local_path` on the terrain."""
    w = route_waypoints(route, terrain, shortcut=shortcut, slope_limit=slope_limit)
    if len(w) < 2:
        raise OffroadError("the route is a single cell (start == goal): there is no path to drive")
    return plan_local_path(w, config, terrain, surface=surface)


#: Cells of terrain kept around a route's bounding box for the surface the car drives on (the spline's
#: dependence on far cells decays by 2 - sqrt(3) = 0.27 a cell, so 32 cells leave no trace at the route).
SURFACE_MARGIN_CELLS = 32


def route_surface(terrain, route, margin_cells: int = SURFACE_MARGIN_CELLS):
    """The C2 surface of the terrain around a route, in the terrain's own metric frame.

    Only the route's bounding box plus ``margin_cells`` is splined
    (:func:`terrain_surface` with a window).
    """

    cells = np.asarray(route.cells)
    rows, cols = terrain.shape
    r0, c0 = (max(0, int(v) - margin_cells) for v in cells.min(axis=0))
    r1, c1 = (min(n, int(v) + margin_cells + 1) for v, n in zip(cells.max(axis=0), (rows, cols)))
    return terrain_surface(terrain, (r0, r1, c0, c1))
