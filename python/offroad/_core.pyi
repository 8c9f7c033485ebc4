"""Type stubs of offroad's compiled core (pybind11 module ``offroad._core``)."""
from enum import Enum
from typing import Any, Dict, List, Optional, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

from .terrain import Terrain

__version__: str
DRY_SLOPE_LIMIT: float
WET_SLOPE_LIMIT: float

class OffroadError(ValueError):
    """A domain failure: well-formed input the method cannot serve (e.g. the paper's rule gives a negative weight)."""

def sundials_version() -> str:
    """Version of the SUNDIALS library offroad was built and linked against."""

def eigen_version() -> str:
    """Version of Eigen offroad was compiled with."""

def max_threads() -> int:
    """The most threads a solve may use (OFFROAD_THREADS, else OMP_NUM_THREADS, else the hardware's)."""

def set_max_threads(n: int) -> None:
    """Sets the most threads a solve may use (n >= 1), or back to the environment's default with n = 0."""

def simd_level() -> str:
    """The vector kernels value iteration runs: 'avx512', 'avx2' or 'portable' (every level gives the same
    values bit for bit)."""

def simd_supported() -> str:
    """The widest vector kernels this CPU runs."""

def set_kernels(simd: str = "", dense_rows: int = 0) -> None:
    """For tests and benchmarks: the vector kernels of the solves that follow ('portable', 'avx2', 'avx512';
    '' for the environment's choice), and how many marked cells make a tile row be updated whole (1 to 65,
    65 never; 0 for the default)."""

class Route:
    """A route from a start cell to the goal along the optimal policy, with the paper's Table I metrics."""

    @property
    def reachable(self) -> bool:
        """True when the goal can be reached from the start."""
    @property
    def reason(self) -> Optional[str]:
        """None when reachable, else why not (start blocked, goal blocked, no connection under this limit)."""
    @property
    def status(self) -> str:
        """'reachable', 'start_blocked', 'goal_blocked' or 'no_connection'."""
    @property
    def cells(self) -> npt.NDArray[np.int64]:
        """(N, 2) array of (row, col), start first, goal last; (0, 2) when unreachable."""
    @property
    def actions(self) -> npt.NDArray[np.uint8]:
        """(N - 1,) actions 1..8 = E, NE, N, NW, W, SW, S, SE taken at each cell but the goal."""
    @property
    def cost(self) -> float:
        """Sum of the move costs; equals V(start)."""
    @property
    def length_m(self) -> float:
        """Length of the route [m]."""
    @property
    def mean_slope_deg(self) -> float:
        """Length-weighted mean of the move slopes atan(|dz| / d) [deg]."""
    @property
    def max_slope_deg(self) -> float:
        """Steepest move [deg]."""
    @property
    def max_side_slope_deg(self) -> float:
        """Steepest side slope of a move [deg]."""
    @property
    def elevation_gain_m(self) -> float:
        """Sum of the rises [m]."""
    @property
    def elevation_loss_m(self) -> float:
        """Sum of the drops, positive [m]."""
    @property
    def cell_count(self) -> int:
        """Cells on the route, start and goal included (0 when unreachable)."""
    def to_dict(self) -> dict:
        """The metrics as a dict (no cells), for tables and JSON."""

class GridSolution:
    """Cost-to-go of every cell towards one goal, the optimal policy, and routes from any start."""

    @property
    def values(self) -> npt.NDArray[np.float64]:
        """(rows, cols), read-only: cost-to-go V; inf where the goal cannot be reached."""
    @property
    def policy(self) -> npt.NDArray[np.uint8]:
        """(rows, cols), read-only: action 1..8, 9 at the goal, 0 where unreachable or blocked."""
    @property
    def iterations(self) -> int:
        """Value iteration: sweeps in whole-grid equivalents incl. the final check pass; Dijkstra: cells settled."""
    @property
    def cell_updates(self) -> int:
        """Bellman updates evaluated (value iteration) or moves relaxed (Dijkstra)."""
    @property
    def full_passes(self) -> int:
        """Full Bellman passes at the end of the solve; 1 when the solver had already reached the fixed point."""
    @property
    def alpha_m(self) -> float:
        """Slope weight of the move cost."""
    @property
    def alpha_d(self) -> float:
        """Distance weight of the move cost [per metre]."""
    @property
    def climb_factor(self) -> float:
        """Multiplier of alpha_m on a climb (1: the paper's symmetric cost)."""
    @property
    def descent_factor(self) -> float:
        """Multiplier of alpha_m on a descent (1: the paper's symmetric cost)."""
    @property
    def kernel(self) -> str:
        """'symmetric' or 'general': the kernels that ran."""
    @property
    def limits(self) -> Dict[str, float]:
        """The slope limits (tangents): climb, descent and side (inf: none)."""
    @property
    def goal(self) -> Tuple[int, int]:
        """The goal (row, col); the first goal of a solve towards several."""
    @property
    def goals(self) -> npt.NDArray[np.int64]:
        """(K, 2) array of the goals (row, col), as given."""
    @property
    def nearest_goal(self) -> npt.NDArray[np.int32]:
        """(rows, cols): index into ``goals`` of the goal each cell's policy leads to; -1 where none is reached."""
    @property
    def slope_limit(self) -> float:
        """Largest allowed |dz| / d of a move."""
    @property
    def method(self) -> str:
        """'value_iteration' or 'dijkstra'."""
    @property
    def shape(self) -> Tuple[int, int]:
        """(rows, cols) of the grid."""
    @property
    def cell_size(self) -> Tuple[float, float]:
        """(dx, dy) in metres."""
    @property
    def edge_stats(self) -> dict:
        """count, mean_slope (mbar) and mean_length_m (dbar) over all allowed moves."""
    def route(self, start: Tuple[int, int]) -> Route:
        """Route from start (row, col) to the (nearest) goal; ValueError if start is off the grid."""

def solve_grid(
    elevation: npt.NDArray[np.float64],
    dx: float,
    dy: float,
    goal: Union[Tuple[int, int], List[Tuple[int, int]], npt.NDArray[np.int64]],
    slope_limit: float,
    obstacles: Optional[npt.NDArray[np.uint8]],
    rule: str,
    alpha_m: float,
    alpha_d: float,
    method: str,
    descent_limit: float = ...,
    side_limit: float = ...,
    climb_factor: float = ...,
    descent_factor: float = ...,
) -> GridSolution:
    """Low-level solver behind offroad.solve_grid. Releases the GIL."""

def move_mask(
    elevation: npt.NDArray[np.float64],
    dx: float,
    dy: float,
    obstacles: Optional[npt.NDArray[np.uint8]],
    climb: float,
    descent: float,
    side: float,
) -> npt.NDArray[np.uint8]:
    """Low-level: bit a - 1 set when move a (1..8) is allowed out of each cell."""

def cost_weights(
    elevation: npt.NDArray[np.float64],
    dx: float,
    dy: float,
    slope_limit: float,
    obstacles: Optional[npt.NDArray[np.uint8]],
    rule: str,
    descent_limit: float = ...,
    side_limit: float = ...,
) -> Tuple[float, float]:
    """Low-level: (alpha_m, alpha_d) of a weight rule on a grid."""

def solve_tile(
    elevation: npt.NDArray[np.float64],
    dx: float,
    dy: float,
    slope_limit: float,
    alpha_m: float,
    alpha_d: float,
    values: npt.NDArray[np.float64],
    goals: npt.NDArray[np.int64],
    last_policy: Optional[npt.NDArray[np.uint8]] = ...,
) -> Tuple[npt.NDArray[np.float64], npt.NDArray[np.uint8], int, int]:
    """Low-level: one tile of a tiled solve (the tile with a one-cell halo); (values, policy, cell_updates, full_passes)."""

def tile_edge_sums(
    elevation: npt.NDArray[np.float64], dx: float, dy: float, slope_limit: float
) -> Tuple[Tuple[float, float, float, float], Tuple[int, int, int, int]]:
    """Low-level: the rises and counts of a tile's allowed moves towards E, SW, S, SE."""

def weights_from_sums(
    rise: npt.NDArray[np.float64],
    count: npt.NDArray[np.int64],
    dx: float,
    dy: float,
    slope_limit: float,
    rule: str,
    alpha_m: float = ...,
    alpha_d: float = ...,
) -> Tuple[float, float, Dict[str, Any]]:
    """Low-level: (alpha_m, alpha_d, edge_stats) of a weight rule from per-tile sums."""

def walk_tile(
    policy: npt.NDArray[np.uint8], start: Tuple[int, int]
) -> Tuple[npt.NDArray[np.int64], int, Tuple[int, int]]:
    """Low-level: a tile's policy followed from ``start``: (cells, last action, the cell it leads to)."""

def unreachable_route(status: str, reason: str) -> Route:
    """Low-level: a Route that cannot be driven, with its status and reason."""

def route_from_cells(
    cells: npt.NDArray[np.int64],
    elevation: List[float],
    dx: float,
    dy: float,
    alpha_m: float,
    alpha_d: float,
    around: List[float] = ...,
) -> Route:
    """Low-level: a Route with the Table I metrics of a path of cells and their elevations."""

class RepairOptions:
    """When a repair gives way to a full solve (offroad::RepairOptions)."""

    max_fraction: float
    def __init__(self, *args: Any, **fields: Any) -> None:
        """The fields in order or by name; the others keep their defaults. Nothing is checked: call validate()."""
    def validate(self) -> None:
        """The C++ check: ValueError "RepairOptions.max_fraction = value: expected rule"."""

class Replanner:
    """A grid graph, its solution towards one goal and the first solve's weights, repaired as cells change."""

    def __init__(
        self,
        elevation: npt.NDArray[np.float64],
        dx: float,
        dy: float,
        goal: Tuple[int, int],
        slope_limit: float,
        obstacles: Optional[npt.NDArray[np.uint8]],
        rule: str,
        alpha_m: float,
        alpha_d: float,
        method: str,
        options: Union[RepairOptions, float] = ...,
        descent_limit: float = ...,
        side_limit: float = ...,
        climb_factor: float = ...,
        descent_factor: float = ...,
    ) -> None:
        """options: a RepairOptions or its max_fraction alone (a float)."""
    def update(self, cells: npt.NDArray[np.int64], codes: npt.NDArray[np.uint8]) -> Dict[str, Any]:
        """Sets obstacle codes of cells (0 frees) and repairs; returns the repair's statistics. Releases the GIL."""
    def solve_again(self) -> Dict[str, Any]:
        """Solves from scratch on the current cells with the kept weights."""
    def route(self, start: Tuple[int, int]) -> Route:
        """Route from start along the current policy."""
    def value(self, cell: Tuple[int, int]) -> float:
        """V of one cell; inf where the goal cannot be reached."""
    @property
    def values(self) -> npt.NDArray[np.float64]:
        """(rows, cols): a copy of the current cost-to-go."""
    @property
    def policy(self) -> npt.NDArray[np.uint8]:
        """(rows, cols): a copy of the current policy."""
    @property
    def obstacles(self) -> npt.NDArray[np.uint8]:
        """(rows, cols): the current obstacle codes (0 free)."""
    @property
    def alpha_m(self) -> float:
        """Slope weight, kept from the first solve."""
    @property
    def alpha_d(self) -> float:
        """Distance weight [per metre], kept from the first solve."""
    @property
    def goal(self) -> Tuple[int, int]:
        """The goal (row, col)."""
    @property
    def slope_limit(self) -> float:
        """Largest allowed |dz| / d of a move."""
    @property
    def method(self) -> str:
        """Solver of the full solves."""
    @property
    def shape(self) -> Tuple[int, int]:
        """(rows, cols)."""
    @property
    def cell_size(self) -> Tuple[float, float]:
        """(dx, dy) in metres."""
    @property
    def options(self) -> RepairOptions:
        """The RepairOptions (a copy; assigning one checks it)."""
    @options.setter
    def options(self, value: RepairOptions) -> None: ...
    @property
    def max_fraction(self) -> float:
        """options.max_fraction: the share of the grid past which an update solves again instead of repairing."""
    @max_fraction.setter
    def max_fraction(self, value: float) -> None: ...
    @property
    def last_stats(self) -> Dict[str, Any]:
        """Statistics of the last update (or of the first solve)."""

def merge_straight_moves(cells: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    """Route cells (N, 2) reduced to the first, the last and those where the move direction changes."""

def segment_feasible(
    elevation: npt.NDArray[np.float64], dx: float, dy: float, obstacles: Optional[npt.NDArray[np.uint8]],
    a: Tuple[int, int], b: Tuple[int, int], slope_limit: float,
) -> bool:
    """Whether the segment between the centres of cells a and b touches only free cells and stays within slope_limit."""

def shortcut_route(
    elevation: npt.NDArray[np.float64], dx: float, dy: float, obstacles: Optional[npt.NDArray[np.uint8]],
    cells: npt.NDArray[np.int64], slope_limit: float,
) -> npt.NDArray[np.int64]:
    """Greedy line-of-sight shortcuts of a route; every segment of the result is feasible."""

class FilletPath:
    """Straight segments joined by circular arcs tangent to both (the paper's fillets)."""

    def __init__(
        self, waypoints: npt.NDArray[np.float64], rho: float, obstacles: Optional[npt.NDArray[np.uint8]] = None,
        dx: float = 1.0, dy: float = 1.0, sample_step: float = 0.1, max_samples: int = 10_000_000,
    ) -> None: ...
    @property
    def length(self) -> float:
        """Path length [m]."""
    @property
    def nominal_radius(self) -> float:
        """The rho asked for [m]."""
    @property
    def breakpoints(self) -> List[float]:
        """Arc length at the end of each piece [m]."""
    @property
    def corner_radii(self) -> List[float]:
        """Fillet radius at each interior waypoint [m]; 0 where the path does not turn."""
    @property
    def waypoints(self) -> npt.NDArray[np.float64]:
        """The waypoints (N, 2) [m]."""
    @property
    def pieces(self) -> List[Dict[str, Any]]:
        """The pieces as dicts: kind, s0, length, start, heading, curvature, radius, corner."""
    def slice(self, s0: float, s1: float) -> FilletPath:
        """The same geometry between arc lengths s0 and s1, arc length re-based at 0."""
    def evaluate(self, s: npt.ArrayLike) -> Tuple[npt.NDArray[np.float64], ...]:
        """(positions, unit tangents, signed curvature, heading) at arc lengths s."""

class SpeedLimit:
    """A speed limit the caller knows of on the arc-length interval [s0, s1] (offroad::SpeedLimit)."""

    s0: float
    s1: float
    v: float
    def __init__(self, *args: Any, **fields: Any) -> None:
        """The fields in order or by name; the others keep their defaults (ProfileLimits.validate checks them)."""

class ProfileLimits:
    """Limits and vehicle data of the TPSM's speed profile (offroad::ProfileLimits; Python: offroad.TPSMConfig)."""

    v0: float
    psi_dot_max: float
    accel_max: float
    decel_max: float
    lateral_accel_max: float
    v_start: float
    v_end: float
    mass: float
    gravity: float
    normal_force_margin: float
    normal_force_step: float
    max_samples: int
    speed_limits: List[SpeedLimit]
    def __init__(self, *args: Any, **fields: Any) -> None:
        """The fields in order or by name; the others keep their defaults. Nothing is checked: call validate()."""
    def validate(self) -> None:
        """The C++ check: ValueError "ProfileLimits.field = value: expected rule" for the first bad field."""

class Trajectory:
    """A fillet path with the TPSM's speed profile: r_d(t) and its derivatives."""

    def __init__(self, path: FilletPath, limits: ProfileLimits = ..., surface: Any = None) -> None:
        """The fastest profile along path under limits (checked by ProfileLimits.validate); surface for the
        normal-force cap: derivatives(x, y) -> (fx, fy, fxx, fxy, fyy), or such a callable."""
    @property
    def path(self) -> FilletPath:
        """The fillet path (a copy)."""
    @property
    def length(self) -> float:
        """Path length [m]."""
    @property
    def duration(self) -> float:
        """Time to drive the path [s]."""
    @property
    def breakpoints_t(self) -> List[float]:
        """Times where the acceleration of r_d jumps [s]."""
    @property
    def phases(self) -> List[Dict[str, Any]]:
        """The TPSM phases as dicts."""
    @property
    def caps(self) -> List[Tuple[float, float, float, str]]:
        """Speed cap along s as (s0, s1, cap, source)."""
    def slow_stretches(self, speed: float) -> List[Dict[str, Any]]:
        """The stretches where the planned speed is below `speed`, with the cap that causes each."""
    def normal_force(self, s: float, v: float) -> float:
        """Normal force [N] at arc length s and speed v; ValueError for a non-finite s or a v whose square is not."""
    def time_at(self, s: npt.ArrayLike) -> Any:
        """Time at which arc length s is reached [s]."""
    def sample(self, t: npt.ArrayLike) -> Tuple[npt.NDArray[np.float64], ...]:
        """(position, velocity, acceleration, s, speed, ds2/dt2) at times t."""
_Coord = Union[float, npt.ArrayLike]
_Value = Union[float, npt.NDArray[np.float64]]

class Surface:
    """A terrain surface z = f(x, y) with first and second derivatives (C2); x east, y north, metres."""

    @staticmethod
    def from_grid(
        elevation: npt.ArrayLike,
        cell_size: Union[float, Tuple[float, float]],
        origin: Tuple[float, float] = (0.0, 0.0),
    ) -> Surface:
        """The not-a-knot bicubic spline through a raster; cell (row, col) at (x0 + col dx, y0 - row dy)."""
    @staticmethod
    def from_terrain(terrain: Terrain) -> Surface:
        """The surface of an offroad.Terrain (any object with its elevation and cell_size) in its local metric
        frame (Terrain.metric_xy_of); no nodata allowed."""
    @staticmethod
    def plane(z0: float = 0.0, slope_x: float = 0.0, slope_y: float = 0.0) -> Surface:
        """z = z0 + slope_x x + slope_y y."""
    @staticmethod
    def quadric(z0: float = 0.0, a: float = 0.0, b: float = 0.0, c: float = 0.0, d: float = 0.0, e: float = 0.0) -> Surface:
        """z = z0 + a x^2 + b y^2 + c x y + d x + e y."""
    @staticmethod
    def hills(
        amplitude: float,
        wavelength_x: float,
        wavelength_y: float,
        phase_x: float = 0.0,
        phase_y: float = 0.0,
        z0: float = 0.0,
    ) -> Surface:
        """z = z0 + amplitude sin(2 pi x / wavelength_x + phase_x) sin(2 pi y / wavelength_y + phase_y)."""
    @staticmethod
    def gaussian(height: float, sigma: float, x0: float = 0.0, y0: float = 0.0, z0: float = 0.0) -> Surface:
        """z = z0 + height exp(-((x - x0)^2 + (y - y0)^2) / (2 sigma^2))."""
    @overload
    def __call__(self, x: float, y: float) -> float: ...
    @overload
    def __call__(self, x: _Coord, y: _Coord) -> _Value: ...
    @overload
    def z(self, x: float, y: float) -> float:
        """The height f(x, y) [m]: a float for scalars, else an array of the broadcast shape."""
    @overload
    def z(self, x: _Coord, y: _Coord) -> _Value: ...
    def gradient(self, x: _Coord, y: _Coord) -> Tuple[_Value, _Value]:
        """(fx, fy) at (x, y)."""
    def hessian(self, x: _Coord, y: _Coord) -> Tuple[_Value, _Value, _Value]:
        """(fxx, fxy, fyy) at (x, y) [1/m]."""
    def eval(self, x: _Coord, y: _Coord) -> Dict[str, _Value]:
        """{"z", "fx", "fy", "fxx", "fxy", "fyy"} at (x, y) in one pass."""
    def contains(self, x: _Coord, y: _Coord) -> Union[bool, npt.NDArray[np.bool_]]:
        """Whether (x, y) is finite and inside bounds (edges included)."""
    @property
    def bounds(self) -> Tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) [m]; infinite for analytic surfaces."""
    @property
    def kind(self) -> str:
        """'plane', 'quadric', 'hills', 'gaussian' or 'grid'."""
    @property
    def shape(self) -> Optional[Tuple[int, int]]:
        """(rows, cols) of a grid surface; None for analytic surfaces."""
    @property
    def cell_size(self) -> Optional[Tuple[float, float]]:
        """(dx, dy) [m] of a grid surface; None for analytic surfaces."""
    @property
    def origin(self) -> Optional[Tuple[float, float]]:
        """(x0, y0) of the north-west cell centre of a grid surface; None for analytic surfaces."""
    @property
    def params(self) -> Dict[str, float]:
        """The parameters by name (analytic constructor's, or dx, dy, x0, y0, rows, cols of a grid)."""

class VehicleParams:
    """The car (offroad::VehicleParams; Python: offroad.VehicleParams)."""

    wheelbase: float
    mass: float
    gravity: float
    def __init__(self, *args: Any, **fields: Any) -> None:
        """The fields in order or by name; the others keep their defaults. Nothing is checked: call validate()."""
    def validate(self) -> None:
        """The C++ check: ValueError "VehicleParams.field = value: expected rule" for the first bad field."""

class ControlGains:
    """Gains of the tracking controller (offroad::ControlGains)."""

    k1: float
    k2: float
    def __init__(self, *args: Any, **fields: Any) -> None:
        """The fields in order or by name; the others keep their defaults. Nothing is checked: call validate()."""
    def validate(self) -> None:
        """The C++ check: ValueError "ControlGains.field = value: expected rule" for the first bad field."""

class ActuatorLimits:
    """Actuator limits, inf (-inf for accel_min) for none (offroad::ActuatorLimits; Python: offroad.ActuatorLimits)."""

    delta_max: float
    gamma_max: float
    accel_min: float
    accel_max: float
    def __init__(self, *args: Any, **fields: Any) -> None:
        """The fields in order or by name; the others keep their defaults. Nothing is checked: call validate()."""
    def validate(self) -> None:
        """The C++ check: ValueError "ActuatorLimits.field = value: expected rule" for the first bad field."""

class ReversePoint(Enum):
    """The point the controller tracks when reversing."""

    front = 0
    mirror = 1

class SimulationOptions:
    """Options of a closed-loop run (offroad::SimulationOptions; see offroad.simulate)."""

    rtol: float
    atol: float
    output_dt: float
    output_times: List[float]
    max_samples: int
    control_rate: float
    initial_offset: Tuple[float, float]
    initial_state: Optional[Tuple[float, float, float, float, float]]
    t_start: float
    t_end: float
    bdf: bool
    max_steps: int
    min_speed: float
    reverse: bool
    reverse_point: ReversePoint
    def __init__(self, *args: Any, **fields: Any) -> None:
        """The fields in order or by name; the others keep their defaults. Nothing is checked: call validate()."""
    def validate(self) -> None:
        """The C++ check: ValueError "SimulationOptions.field = value: expected rule" for the first bad field."""

def vehicle_kinematics(
    x: float, y: float, psi: float, v: float, delta: float, surface: Surface, vehicle: VehicleParams = ...,
) -> Dict[str, Any]:
    """The model at one state: frames T and B, roll, pitch and their rates, r_dot, omega_T, omega_B, psi_dot."""

def simulate(
    trajectory: Trajectory, surface: Surface, vehicle: VehicleParams = ..., gains: ControlGains = ...,
    limits: ActuatorLimits = ..., options: SimulationOptions = ...,
) -> Dict[str, Any]:
    """Closed-loop tracking of a trajectory on a surface with CVODE (see offroad.simulate). Releases the GIL.

    Each struct is checked by its validate(); what depends on the trajectory (t_start, t_end, the sample
    counts against options.max_samples, a matched start's speed) is checked here.
    """

class JoinOptions:
    """Options of the join search (offroad::JoinOptions; see join_search)."""

    turning_radius: float
    start_direction: int
    first_cusp_min: float
    heading_bins: int
    step: float
    allow_reverse: bool
    reverse_factor: float
    cusp_penalty_m: float
    margin: float
    max_expansions: int
    analytic_reach: float
    analytic_targets: int
    analytic_every: int
    analytic_candidates: int
    improve_expansions: int
    max_seconds: float
    def __init__(self, *args: Any, **fields: Any) -> None:
        """The fields in order or by name; the others keep their defaults. Nothing is checked: call validate()."""
    def validate(self) -> None:
        """The C++ check: ValueError "JoinOptions.field = value: expected rule" for the first bad field."""

def join_search(
    blocked: npt.ArrayLike, elevation: npt.ArrayLike, cell_size: Union[float, Tuple[float, float]],
    slope_limit: float, values: npt.ArrayLike, alpha_m: float, alpha_d: float,
    start: Tuple[float, float, float], targets: npt.ArrayLike, target_costs: npt.ArrayLike,
    options: JoinOptions = ..., **fields: Any,
) -> Dict[str, Any]:
    """Hybrid-A* join search from the car's pose to a pose on the route, ended by a Reeds-Shepp path driven forward last.

    options: a JoinOptions (checked by its validate()); keyword arguments set its fields by name.

    Returns ok, reason, target, cost, length, reverse_length, expansions, seconds, segments (dicts: direction,
    length, waypoints (n, 2)), path (m, 4): x, y, travel heading, direction, cusps (c, 3): x, y, body heading.
    Releases the GIL.
    """

def reeds_shepp(
    from_: Tuple[float, float, float], to: Tuple[float, float, float], radius: float,
) -> List[Tuple[str, float]]:
    """The shortest Reeds-Shepp path as (kind, length) segments: kind 'L', 'S' or 'R'; length [m], < 0 in reverse."""

def free_run(
    blocked: npt.ArrayLike, elevation: npt.ArrayLike, cell_size: Union[float, Tuple[float, float]],
    slope_limit: float, pose: Tuple[float, float, float], direction: int, curvature: float, max_length: float,
    margin: float = -1.0,
) -> float:
    """Free length [m] along one arc (curvature > 0 turns left driven forward) or straight from pose, up to max_length."""
