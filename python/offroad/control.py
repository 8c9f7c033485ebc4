"""Feedback control (the paper's FC layer): the car on z = f(x, y) tracking a trajectory, integrated with CVODE.

The model and controller are NOTES sections 3 and 4 with the paper's errata
fixed (the yaw-rate sign, sin(phi) in R_phi, the theta_dot formula, r_d on
k_G). With continuous control the position error E = (x, y) - (x_d, y_d) obeys
E'' + k1 E' + k2 E = 0 exactly, so a run started on the trajectory stays on it
to the integrator's tolerance and a run started off it follows the closed form;
sampled control (zero-order hold), actuator limits or a mismatch between model
and plant are what make errors of the paper's size.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass
from typing import Optional, Tuple

import numpy as np

from . import _core
from ._core import OffroadError

__all__ = ["VehicleParams", "ActuatorLimits", "SimulationResult", "simulate", "closed_form_error"]


def _number(owner: str, name: str, v, *, positive=True, allow_inf=False) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise OffroadError(f"{owner}.{name} must be a number, got {v!r}")
    v = float(v)
    if math.isnan(v) or (math.isinf(v) and not allow_inf) or (positive and not v > 0):
        raise OffroadError(f"{owner}.{name} must be {'> 0' if positive else 'finite'}, got {v!r}")
    return v


@dataclass(frozen=True)
class VehicleParams:
    """The car (NOTES section 3).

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
            object.__setattr__(self, name, _number("VehicleParams", name, getattr(self, name)))


@dataclass(frozen=True)
class ActuatorLimits:
    """Actuator limits; None = no limit.

    Parameters
    ----------
    delta_max : float, optional
        |delta| [rad]: the steering stops there (gamma cannot push it further).
    gamma_max : float, optional
        |gamma| [rad/s], the steering rate.
    accel : (float, float), optional
        (a_min < 0, a_max > 0) bounds on a_T [m/s^2].
    """

    delta_max: Optional[float] = None
    gamma_max: Optional[float] = None
    accel: Optional[Tuple[float, float]] = None

    def __post_init__(self):
        for name in ("delta_max", "gamma_max"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _number("ActuatorLimits", name, v))
        if self.accel is not None:
            try:
                lo, hi = (float(v) for v in self.accel)
            except (TypeError, ValueError):
                raise OffroadError(f"ActuatorLimits.accel must be (a_min, a_max), got {self.accel!r}") from None
            if not (lo < 0 < hi):
                raise OffroadError(f"ActuatorLimits.accel must have a_min < 0 < a_max, got {self.accel!r}")
            object.__setattr__(self, "accel", (lo, hi))

    def _core_args(self):
        inf = math.inf
        lo, hi = self.accel if self.accel is not None else (-inf, inf)
        return dict(delta_max=self.delta_max or inf, gamma_max=self.gamma_max or inf, accel_min=lo, accel_max=hi)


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
    ok : the run reached its end time, or ``stopped``: the trajectory brought the
        car to rest (``v_end = 0``) and the run ended there, since the control law
        is singular at v_T = 0; ``message`` says what happened (CVODE's flag name
        and the time on failure)
    steps, rhs_evals, restarts : CVODE's work
    """

    def __init__(self, d: dict, trajectory, surface, vehicle: VehicleParams, gains, options: dict):
        self.t = d["t"]
        self.state = d["state"]
        self.desired = d["desired"]
        self.error_xy = d["error_xy"]
        self.error = np.linalg.norm(self.error_xy, axis=1)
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
        self.trajectory, self.surface, self.vehicle, self.gains, self.options = trajectory, surface, vehicle, gains, options

    def summary(self) -> dict:
        """The run's figures as a JSON-ready dict."""
        return {
            "ok": self.ok, "stopped": self.stopped, "message": self.message, "duration_s": float(self.t[-1]) if len(self.t) else 0.0,
            "max_error_m": self.max_error, "rms_error_m": self.rms_error,
            "min_normal_force_n": self.min_normal_force, "contact_lost": self.contact_lost,
            "first_contact_loss_s": self.first_contact_loss, "time_saturated_s": self.time_saturated,
            "steps": self.steps, "rhs_evals": self.rhs_evals, "restarts": self.restarts,
            "gains": list(self.gains), "vehicle": asdict(self.vehicle), **self.options,
        }

    def to_csv(self, path) -> None:
        """Writes the time series as CSV (whole or not at all). Columns: t, x, y, z, psi, v, delta, x_d, y_d,
        error, roll, pitch, normal_force, a_t, gamma, saturated."""
        from .io import atomic_write_text, csv_text

        cols = ["t", "x", "y", "z", "psi", "v", "delta", "x_d", "y_d", "error", "roll", "pitch",
                "normal_force", "a_t", "gamma", "saturated"]
        data = np.column_stack([self.t, self.state[:, 0], self.state[:, 1], self.z, self.state[:, 2], self.state[:, 3],
                                self.state[:, 4], self.desired, self.error, self.roll, self.pitch, self.normal_force,
                                self.inputs])
        atomic_write_text(path, csv_text(cols, ([*row.tolist(), int(k)] for row, k in zip(data, self.saturated))))

    def __repr__(self) -> str:
        return (f"<SimulationResult {'ok' if self.ok else 'FAILED'} {len(self.t)} samples to t = "
                f"{self.t[-1] if len(self.t) else 0:.3f} s, max |E| {self.max_error:.3g} m, "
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
        at least ``min_speed``.
    t_start : float
        Time on the trajectory at which the run starts [s] (default 0); the
        outputs and control samples count from there.
    control_rate : float, optional
        Hz; None for continuous control, else the inputs are computed at this
        rate and held (zero-order hold).
    limits : ActuatorLimits, optional
    rtol, atol : float
        CVODE tolerances.
    output_dt : float
        Output spacing [s]; the end is always an output.
    output_times : array_like, optional
        Output at exactly these times instead (increasing, within [t_start, t_end]).
    t_end : float, optional
        Default: the trajectory's duration. With ``t_start`` and
        ``initial_state`` a trajectory can be driven stretch by stretch.
    method : 'adams' or 'bdf'
        CVODE's Adams method with fixed-point iteration (non-stiff, default) or BDF with Newton and a dense solver.

    Returns
    -------
    SimulationResult
        Never NaNs: a failure ends the run with ``ok == False`` and the reason.
        The integrator restarts at the trajectory's breakpoints and at each control sample; the GIL is released.
    """
    vehicle = VehicleParams() if vehicle is None else vehicle
    if not isinstance(vehicle, VehicleParams):
        raise OffroadError(f"vehicle must be an offroad.VehicleParams, got {type(vehicle).__name__}")
    limits = ActuatorLimits() if limits is None else limits
    if not isinstance(limits, ActuatorLimits):
        raise OffroadError(f"limits must be an offroad.ActuatorLimits, got {type(limits).__name__}")
    try:
        k1, k2 = (float(g) for g in gains)
    except (TypeError, ValueError):
        raise OffroadError(f"gains must be (k1, k2), got {gains!r}") from None
    try:
        ox, oy = (float(v) for v in initial_offset)
    except (TypeError, ValueError):
        raise OffroadError(f"initial_offset must be (dx, dy) in metres, got {initial_offset!r}") from None
    if method not in ("adams", "bdf"):
        raise OffroadError(f"method must be 'adams' or 'bdf', got {method!r}")
    rate = 0.0 if control_rate is None else _number("simulate", "control_rate", control_rate)
    state0 = None
    if initial_state is not None:
        try:
            state0 = [float(v) for v in np.asarray(initial_state, dtype=float).ravel()]
        except (TypeError, ValueError):
            state0 = []
        if len(state0) != 5:
            raise OffroadError(f"initial_state must be (x, y, psi, v, delta), got {initial_state!r}")
    if isinstance(t_start, bool) or not isinstance(t_start, numbers.Real):
        raise OffroadError(f"t_start must be a time in seconds, got {t_start!r}")
    core_traj = getattr(trajectory, "_core", trajectory)
    d = _core.simulate(
        core_traj, surface, vehicle.wheelbase, vehicle.mass, vehicle.gravity, k1, k2, rtol=float(rtol),
        atol=float(atol), output_dt=float(output_dt), control_rate=rate, initial_offset=(ox, oy),
        t_end=-1.0 if t_end is None else float(t_end), bdf=method == "bdf", max_steps=int(max_steps),
        min_speed=float(min_speed), output_times=[] if output_times is None else
        [float(v) for v in np.atleast_1d(np.asarray(output_times, dtype=float))], initial_state=state0,
        t_start=float(t_start), **limits._core_args(),
    )
    options = {"rtol": float(rtol), "atol": float(atol), "output_dt": float(output_dt), "control_rate": control_rate,
               "initial_offset": [ox, oy], "method": method, "t_start": float(t_start),
               "initial_state": state0}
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
