"""Feedback control (the paper's FC layer): the car on z = f(x, y) tracking a trajectory, integrated with CVODE.

The model and controller are those of docs/vehicle_model.md and docs/controller.md, with the paper's errata
fixed (the yaw-rate sign, sin(phi) in R_phi, the theta_dot formula, r_d on
k_G). With continuous control the position error E = (x, y) - (x_d, y_d) obeys
E'' + k1 E' + k2 E = 0 exactly, so a run started on the trajectory stays on it
to the integrator's tolerance and a run started off it follows the closed form;
sampled control (zero-order hold), actuator limits or a mismatch between model
and plant are what make errors of the paper's size.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Optional, Tuple

import numpy as np

from . import _core
from .base import checks
from .base.errors import OffroadError
from .base.files import atomic_write_text, csv_text
from .base.limits import core_max_samples
from .base.params import short_repr, typed_field, validated

__all__ = ["VehicleParams", "ActuatorLimits", "SimulationResult", "simulate", "closed_form_error"]


# --- the parameter sets: Python checks the types, C++ (the structs' validate()) the values ---------







@dataclass(frozen=True)
class VehicleParams:
    """The car (docs/vehicle_model.md#conventions).

    Parameters
    ----------
    wheelbase : float
        l, front to rear axle [m]. Default 2.5 m (a mid-size off-road car).
    mass : float
        m [kg], for the normal force. Default 1500 kg.
    gravity : float
        g [m/s^2]. Default 9.80665.
    """

    wheelbase: float = 2.5
    mass: float = 1500.0
    gravity: float = 9.80665

    def __post_init__(self):
        for name in ("wheelbase", "mass", "gravity"):
            object.__setattr__(self, name, typed_field("VehicleParams", name, getattr(self, name)))
        validated(self.to_core())

    def to_core(self) -> _core.VehicleParams:
        """The bound C++ struct (``offroad._core.VehicleParams``) with these values."""
        return _core.VehicleParams(wheelbase=self.wheelbase, mass=self.mass, gravity=self.gravity)


@dataclass(frozen=True)
class ActuatorLimits:
    """Actuator limits; None (or ``math.inf``, the same) = no limit.

    Parameters
    ----------
    delta_max : float, optional
        |delta| [rad]: the steering stops there (gamma cannot push it further).
        > 0; ``math.inf`` (no limit, as in C++) is stored as None.
    gamma_max : float, optional
        |gamma| [rad/s], the steering rate. > 0; ``math.inf`` is stored as None.
    accel : (float, float), optional
        (a_min < 0, a_max > 0) bounds on a_T [m/s^2] (C++: accel_min, accel_max);
        either may be infinite (-inf, inf) for no bound on that side, and
        (-inf, inf) is stored as None.

    The values are checked by the C++ ``ActuatorLimits`` (``validate()``), its
    messages naming ``accel_min`` and ``accel_max`` for the two sides of ``accel``.
    """

    delta_max: Optional[float] = None
    gamma_max: Optional[float] = None
    accel: Optional[Tuple[float, float]] = None

    def __post_init__(self):
        for name in ("delta_max", "gamma_max", "accel"):
            object.__setattr__(self, name, typed_field("ActuatorLimits", name, getattr(self, name), optional=True,
                                                  pair=name == "accel"))
        validated(self.to_core())
        for name in ("delta_max", "gamma_max"):  # inf: no limit, stored as None
            if getattr(self, name) == math.inf:
                object.__setattr__(self, name, None)
        if self.accel == (-math.inf, math.inf):
            object.__setattr__(self, "accel", None)

    def to_core(self) -> _core.ActuatorLimits:
        """The bound C++ struct (``offroad._core.ActuatorLimits``): inf where there is no limit."""
        inf = math.inf
        lo, hi = self.accel if self.accel is not None else (-inf, inf)
        return _core.ActuatorLimits(delta_max=inf if self.delta_max is None else self.delta_max,
                                    gamma_max=inf if self.gamma_max is None else self.gamma_max,
                                    accel_min=lo, accel_max=hi)


class SimulationResult:
    """A closed-loop run sampled at its output times.

    Attributes
    ----------
    t : (n,) times [s]
    state : (n, 5) x, y, psi, v_T, delta
    desired : (n, 2) x_d, y_d
    error : (n,) |E|, E = (x, y) - (x_d, y_d) [m]; ``error_xy`` (n, 2) the vector
    z, roll, pitch, yaw : (n,) the car's height on the surface [m] and attitude [rad]
    normal_force : (n,) F_N [N]
    inputs : (n, 2) a_T [m/s^2], gamma [rad/s] applied
    saturated : (n,) bit flags of the limits binding (1 accel, 2 gamma, 4 delta)
    max_error, rms_error : of |E| over the outputs [m]
    min_normal_force : [N]; ``contact_lost`` True if it went below 0 (at ``first_contact_loss`` s)
    time_saturated : output spacing summed over outputs where a limit binds [s]
    ok : True only when the trajectory was driven to ``t_end``, or to its planned
        stop (``stopped``: it ends braking to a ``v_end`` of at most 2 ``min_speed``,
        and the run ends where the speed falls to ``min_speed`` on that braking,
        since the control law is singular at v_T = 0). Anything else is False: a
        CVODE failure, the car leaving the surface, or the speed falling to
        ``min_speed`` elsewhere (a
        corner or crest whose cap is below it), with ``message`` saying what
        happened: the flag, the time, the arc length, the fraction driven, the
        cap that caused it and what to change
    trajectory_duration : the trajectory's duration [s] (not the run's)
    trajectory_length : its length [m]
    t_start, t_end : the run's requested start and end on the trajectory [s]
    end_time : the time the integration reached [s] (``t_end`` when ok and not stopped)
    s_end : the trajectory's arc length at ``end_time`` [m]
    completed_fraction : ``s_end / trajectory_length``
    steps, rhs_evals, restarts : CVODE's work
    reverse : True if the run drove the trajectory backwards (v_T < 0)
    direction : (n,) int8, +1 forward or -1 reverse at each output (as
        ``offroad.DriveResult.direction``)
    """

    def __init__(self, d: dict, trajectory, surface, vehicle: VehicleParams, gains, options: dict):
        self.t = d["t"]
        self.state = d["state"]
        self.desired = d["desired"]
        self.error_xy = d["error_xy"]
        self.error = np.hypot(self.error_xy[:, 0], self.error_xy[:, 1]) if len(self.error_xy) else np.zeros(0)
        self.z, self.roll, self.pitch, self.yaw = d["z"], d["roll"], d["pitch"], d["yaw"]
        self.normal_force = d["normal_force"]
        self.inputs = d["inputs"]
        self.saturated = d["saturated"]
        self.max_error = d["max_error"]
        self.rms_error = d["rms_error"]
        self.min_normal_force = d["min_normal_force"]
        self.time_saturated = d["time_saturated"]
        self.first_contact_loss = d["first_contact_loss"] if d["first_contact_loss"] >= 0 else None
        self.contact_lost = self.first_contact_loss is not None
        self.ok = d["ok"]
        self.stopped = d["stopped"]
        self.message = d["message"]
        self.steps, self.rhs_evals, self.restarts = d["steps"], d["rhs_evals"], d["restarts"]
        self.trajectory_duration = d["trajectory_duration"]
        self.trajectory_length = d["trajectory_length"]
        self.t_start, self.t_end, self.end_time = d["t_start"], d["t_end"], d["end_time"]
        self.s_end, self.completed_fraction = d["s_end"], d["completed_fraction"]
        self.reverse = bool(d["reverse"])
        self.direction = np.full(len(self.t), -1 if self.reverse else 1, dtype=np.int8)
        self.trajectory, self.surface, self.vehicle, self.gains, self.options = trajectory, surface, vehicle, gains, options

    def summary(self) -> dict:
        """The run's figures as a JSON-ready dict.

        Times: ``trajectory_duration_s`` (the trajectory's), ``t_end_s`` (the run's
        requested end), ``end_time_s`` (where the integration got to); progress:
        ``s_end_m`` and ``completed_fraction`` (of ``trajectory_length_m``).
        """
        return {
            "ok": self.ok, "stopped": self.stopped, "message": self.message,
            "trajectory_duration_s": self.trajectory_duration, "trajectory_length_m": self.trajectory_length,
            "t_end_s": self.t_end, "end_time_s": self.end_time, "s_end_m": self.s_end,
            "completed_fraction": self.completed_fraction,
            "max_error_m": self.max_error, "rms_error_m": self.rms_error,
            "min_normal_force_n": self.min_normal_force, "contact_lost": self.contact_lost,
            "first_contact_loss_s": self.first_contact_loss, "time_saturated_s": self.time_saturated,
            "steps": self.steps, "rhs_evals": self.rhs_evals, "restarts": self.restarts,
            "gains": list(self.gains), "vehicle": asdict(self.vehicle), **self.options,
        }

    def to_csv(self, path) -> None:
        """Writes the time series as CSV (whole or not at all). Columns: t, x, y, z, psi, v, delta, x_d, y_d,
        error, roll, pitch, normal_force, a_t, gamma, saturated."""
        cols = ["t", "x", "y", "z", "psi", "v", "delta", "x_d", "y_d", "error", "roll", "pitch",
                "normal_force", "a_t", "gamma", "saturated"]
        data = np.column_stack([self.t, self.state[:, 0], self.state[:, 1], self.z, self.state[:, 2], self.state[:, 3],
                                self.state[:, 4], self.desired, self.error, self.roll, self.pitch, self.normal_force,
                                self.inputs])
        atomic_write_text(path, csv_text(cols, ([*row.tolist(), int(k)] for row, k in zip(data, self.saturated))))

    def __repr__(self) -> str:
        return (f"<SimulationResult {'ok' if self.ok else 'FAILED'}{' reverse' if self.reverse else ''} "
                f"{len(self.t)} samples to t = "
                f"{self.end_time:.3f} s ({100 * self.completed_fraction:.1f} % of the trajectory), "
                f"max |E| {self.max_error:.3g} m, "
                f"min F_N {self.min_normal_force:.4g} N>")


def simulate(
    trajectory,
    surface,
    *,
    vehicle: Optional[VehicleParams] = None,
    gains=(10.0, 20.0),
    initial_offset=(0.0, 0.0),
    control_rate: Optional[float] = None,
    limits: Optional[ActuatorLimits] = None,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    output_dt: float = 0.01,
    output_times=None,
    t_end: Optional[float] = None,
    method: str = "adams",
    max_steps: int = 200_000,
    min_speed: float = 0.05,
    initial_state=None,
    t_start: float = 0.0,
    reverse: bool = False,
    reverse_point: str = "mirror",
) -> SimulationResult:
    """Simulates the car tracking ``trajectory`` on ``surface`` with the feedback-linearising controller.

    Parameters
    ----------
    trajectory : offroad.Trajectory
        From :func:`offroad.plan_local_path`; its x, y are the surface's.
    surface : offroad.Surface
    vehicle : VehicleParams, optional
    gains : (k1, k2)
        Velocity and position gains; (10, 20) as in the paper.
    initial_offset : (dx, dy)
        The start minus r_d(t_start) [m]; heading, speed and steering are matched to
        the desired velocity (so E'(0) = 0), the steering to the path's
        curvature at the start (delta = atan(l kappa)).
    initial_state : (x, y, psi, v, delta), optional
        Start from this state instead (then ``initial_offset`` must be (0, 0)):
        to continue a run (its ``state[-1]``, with ``t_start`` its last time),
        or to put a new trajectory under a car already moving. ``v`` must be
        above ``min_speed`` (in reverse: below ``-min_speed``; at a cusp, where
        the car rests, continue with ``v = -2 * min_speed``).
    t_start : float
        Time on the trajectory at which the run starts [s] (default 0); the
        outputs and control samples count from there.
    control_rate : float, optional
        Hz; None (or 0) for continuous control, else the inputs are computed at
        this rate and held (zero-order hold).
    limits : ActuatorLimits, optional
    rtol, atol : float
        CVODE tolerances, in (0, 1).
    output_dt : float
        Output spacing [s]; the end is always an output. At most
        ``offroad.limits.max_samples`` outputs (and control samples): more is
        refused up front, naming the count and the limit.
    output_times : array_like, optional
        Output at exactly these times instead (increasing, within [t_start, t_end]).
    t_end : float, optional
        Default: the trajectory's duration. With ``t_start`` and
        ``initial_state`` a trajectory can be driven stretch by stretch.
    method : 'adams' or 'bdf'
        CVODE's Adams method with fixed-point iteration (non-stiff, default) or BDF with Newton and a dense solver.
    max_steps : int
        CVODE steps per segment (between restarts), in [1, 2**31 - 1].
    min_speed : float
        The control law is singular at v_T = 0: the run ends where the speed
        falls to this (found between outputs too). At the trajectory's planned
        stop (its final braking to a ``v_end`` of at most twice this: the car
        lags a little) that is a normal end (``ok`` and ``stopped``); anywhere
        else ``ok`` is False and ``message`` names the speed cap that caused
        it (a tight corner: raise ``rho`` or ``psi_dot_max``; a crest: the
        normal-force margin) or says the car could not follow. The start must
        be above it: ``initial_state``'s ``v``, or started matched to the
        trajectory its speed at ``t_start`` (refused up front otherwise: a
        fall that starts at ``min_speed`` would not be seen).

    reverse : bool
        Drive the trajectory backwards (default False): the front axle follows
        r_d(t) with v_T < 0 and the body against the direction of travel; the
        run ends where ``|v_T|`` falls to ``min_speed``. ``run.reverse`` and
        ``run.direction`` say so.
    reverse_point : 'mirror' or 'front'
        Reversing only: the point the controller tracks. 'front' tracks the
        front axle exactly (matched start: psi = travel heading + pi - delta,
        delta = -asin(l kappa)), but its heading (internal) dynamics are
        unstable reversing: a heading error grows with an e-folding length of
        about the wheelbase (0.05 rad becomes 0.16, 0.53 and 2.5 rad after 3, 6
        and 12 m straight) and through a line-arc joint the body jackknifes.
        'mirror' (default, the remedy) tracks P = r - 2 l i_B (the front axle
        mirrored about the rear one) to r_d - 2 l (cos psi*, sin psi*), psi*(s)
        the bounded body heading that keeps the front axle on the path: its
        internal dynamics are those of driving forwards, so a heading error
        decays (0.05 rad to 0.03, 0.01 and 0.001 rad after 3, 6 and 12 m) with
        a lateral error of the front axle of up to about 4 l times it
        meanwhile, and a car on psi* (a matched start: psi = psi*(s); on a
        long line or an arc the steady turn, ahead of a turn swung into it)
        drives with the front axle exactly on r_d. Exact on flat ground; on a
        surface the terrain's rotation is left out of the inputs' effect.

    Returns
    -------
    SimulationResult
        Never NaNs: a failure ends the run with ``ok == False`` and the reason;
        ``ok`` is True only for a run driven to ``t_end`` or to the planned stop.
        The integrator restarts at the trajectory's breakpoints and at each control sample; the GIL is released.
    """
    vehicle = VehicleParams() if vehicle is None else vehicle
    if not isinstance(vehicle, VehicleParams):
        raise OffroadError(f"vehicle must be an offroad.VehicleParams, got {type(vehicle).__name__}")
    limits = ActuatorLimits() if limits is None else limits
    if not isinstance(limits, ActuatorLimits):
        raise OffroadError(f"limits must be an offroad.ActuatorLimits, got {type(limits).__name__}")
    core_traj = getattr(trajectory, "_core", trajectory)
    if not isinstance(core_traj, _core.Trajectory):
        raise OffroadError(f"trajectory must be an offroad.Trajectory (from plan_local_path), got "
                           f"{type(trajectory).__name__}")
    if not isinstance(surface, _core.Surface):
        raise OffroadError(f"surface must be an offroad.Surface, got {type(surface).__name__}")
    k1, k2 = typed_field("simulate", "gains", gains, pair=True)
    gains_struct = validated(_core.ControlGains(k1=k1, k2=k2))
    ox, oy = typed_field("SimulationOptions", "initial_offset", initial_offset, pair=True)
    if not isinstance(method, str) or method not in ("adams", "bdf"):
        raise OffroadError(f"method must be 'adams' or 'bdf', got {method!r}"[:300])
    if not isinstance(reverse, (bool, np.bool_)):
        raise OffroadError(f"reverse must be True or False, got {reverse!r}"[:300])
    reverse = bool(reverse)
    if not isinstance(reverse_point, str) or reverse_point not in ("mirror", "front"):
        raise OffroadError(f"reverse_point must be 'mirror' or 'front', got {reverse_point!r}"[:300])
    if isinstance(max_steps, (np.integer,)) and not checks.is_bool(max_steps):
        max_steps = int(max_steps)
    if checks.is_bool(max_steps) or not isinstance(max_steps, int) or abs(max_steps) >= 2 ** 63:
        raise OffroadError(f"SimulationOptions.max_steps = {short_repr(max_steps)}: expected an integer "
                           f"(CVODE steps per segment)"[:300])
    real = {name: typed_field("SimulationOptions", name, v) for name, v in
            (("rtol", rtol), ("atol", atol), ("output_dt", output_dt), ("min_speed", min_speed), ("t_start", t_start))}
    rate = 0.0 if control_rate is None else typed_field("SimulationOptions", "control_rate", control_rate)
    t_end_v = -1.0 if t_end is None else typed_field("SimulationOptions", "t_end", t_end)
    if t_end is not None and t_end_v < 0:  # to the core a t_end < 0 means "the duration": Python's is None
        raise OffroadError(f"SimulationOptions.t_end = {short_repr(t_end)}: expected a time in (t_start, duration] s, "
                           f"or None for the duration")
    state0 = None
    if initial_state is not None:
        try:  # the core names a value that is not finite
            st = checks.real_array(initial_state, "initial_state", "(x, y, psi, v, delta)", flatten=True, finite=False)
        except OffroadError:
            st = None
        if st is None or st.size != 5:
            raise OffroadError(f"SimulationOptions.initial_state = {short_repr(initial_state)}: expected "
                               f"(x, y, psi, v, delta)"[:300])
        state0 = [float(v) for v in st]
    times = [] if output_times is None else checks.real_array(output_times, "output_times", "times in seconds", finite=False)
    if output_times is not None and len(times) == 0:
        raise OffroadError("output_times must hold at least one time (None for every output_dt)")
    options_struct = validated(_core.SimulationOptions(
        **real, output_times=[float(v) for v in times], max_samples=core_max_samples(), control_rate=rate,
        initial_offset=(ox, oy), initial_state=state0, t_end=t_end_v, bdf=method == "bdf", max_steps=max_steps,
        reverse=reverse, reverse_point=getattr(_core.ReversePoint, reverse_point),
    ))
    # The core checks t_start and t_end against the duration, and counts the outputs and control samples
    # against max_samples before it allocates them, naming offroad.limits.max_samples.
    d = _core.simulate(core_traj, surface, vehicle.to_core(), gains_struct, limits.to_core(), options_struct)
    rtol, atol, output_dt, min_speed, t_start = (real[k] for k in ("rtol", "atol", "output_dt", "min_speed", "t_start"))
    options = {"rtol": rtol, "atol": atol, "output_dt": output_dt, "control_rate": control_rate,
               "initial_offset": [ox, oy], "method": method, "t_start": t_start,
               "initial_state": state0, "min_speed": min_speed, "reverse": reverse,
               "reverse_point": reverse_point}
    return SimulationResult(d, trajectory, surface, vehicle, (k1, k2), options)


def closed_form_error(t, e0: float, k1: float = 10.0, k2: float = 20.0, de0: float = 0.0) -> np.ndarray:
    """|E(t)| of E'' + k1 E' + k2 E = 0 with E(0) = e0, E'(0) = de0 (distinct real or complex roots)."""
    t = np.asarray(t, dtype=float)
    disc = k1 * k1 - 4 * k2
    if disc > 0:
        r1, r2 = (-k1 + math.sqrt(disc)) / 2, (-k1 - math.sqrt(disc)) / 2
        c1 = (de0 - r2 * e0) / (r1 - r2)
        c2 = e0 - c1
        return np.abs(c1 * np.exp(r1 * t) + c2 * np.exp(r2 * t))
    if disc == 0:
        r = -k1 / 2
        return np.abs((e0 + (de0 - r * e0) * t) * np.exp(r * t))
    a, w = -k1 / 2, math.sqrt(-disc) / 2
    return np.abs(np.exp(a * t) * (e0 * np.cos(w * t) + (de0 - a * e0) / w * np.sin(w * t)))
