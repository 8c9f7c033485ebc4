"""Hostile values for every parameter of the control layer.

Each case asserts the class of its outcome, one of:

- ``refused``: a clean ``ValueError`` (``offroad.OffroadError`` or the core's
  ``ValueError``) or ``TypeError`` whose message names the parameter and the value;
- ``accepted``: the value is taken and the result is checked against an oracle
  (closed forms, SciPy, the parameter stored as a float);
- ``run``: a simulation that returns, with every output finite and ``ok`` telling
  the truth (ok means driven to ``t_end`` or to the planned stop; a run that stops
  short is ``ok == False`` with the reason).

No case may crash, hang, allocate without bound or hand out NaN.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import offroad
from offroad import ActuatorLimits, OffroadError, Surface, TPSMConfig, VehicleParams, plan_local_path, simulate

NAN, INF = math.nan, math.inf
P = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)]
FLAT = Surface.plane(0.0, 0.0, 0.0)

# name -> (value, text its message must show)
HOSTILE = {
    "nan": (NAN, "nan"),
    "inf": (INF, "inf"),
    "-inf": (-INF, "-inf"),
    "zero": (0.0, "0"),
    "negative": (-1.0, "-1"),
    "huge": (1e300, "1e+300"),
    "true": (True, "True"),
    "false": (False, "False"),
    "np_bool": (np.bool_(True), "True"),
    "str": ("1", "'1'"),
    "none": (None, "None"),
}
# Values that must be accepted as the number 2.
NUMERIC = {"np_float": np.float64(2.0), "np_int": np.int64(2), "zero_d": np.array(2.0), "int": 2}


def refused(fn, *names, value_text=None):
    """fn() raises a clean ValueError/TypeError whose message names one of `names` (and the value)."""
    with pytest.raises((ValueError, TypeError)) as info:
        fn()
    msg = str(info.value)
    assert any(n in msg for n in names), f"{names} not in {msg!r}"
    if value_text is not None:
        assert value_text in msg, f"{value_text!r} not in {msg!r}"
    assert "bad_alloc" not in msg and "incompatible function arguments" not in msg, msg
    return msg


def check_run(r, *, t_end=None):
    """The run's class: finite outputs, and ok only when it got to t_end (or stopped as planned)."""
    assert isinstance(r, offroad.SimulationResult)
    for a in (r.t, r.state, r.desired, r.error, r.z, r.roll, r.pitch, r.normal_force, r.inputs):
        assert np.isfinite(a).all()
    assert math.isfinite(r.max_error) and math.isfinite(r.rms_error) and math.isfinite(r.completed_fraction)
    assert r.message
    if r.ok and not r.stopped:
        assert r.end_time == pytest.approx(r.t_end if t_end is None else t_end, abs=1e-12)
        assert r.t[-1] <= r.end_time + 1e-12
    if r.stopped:
        assert r.ok and r.trajectory_duration - r.end_time < 0.1
    if not r.ok:
        assert r.end_time <= r.t_end
    return r


def traj(cfg=None, wps=P, **kw):
    return plan_local_path(wps, cfg, **kw)


# --- TPSMConfig ---------------------------------------------------------------------------------

# field -> the hostile keys it accepts (the rest must be refused)
TPSM_ACCEPTS = {
    "v0": set(),
    "rho": {"huge"},
    "psi_dot_max": {"inf", "huge"},
    "accel_max": {"huge"},
    "decel_max": {"huge"},
    "lateral_accel_max": {"inf", "huge", "none"},
    "mass": {"huge"},
    "normal_force_margin": {"zero"},
    "normal_force_step": {"huge"},
    "v_start": {"zero", "none"},
    "v_end": {"zero", "none"},
    "gravity": {"huge"},
}


@pytest.mark.parametrize("field", sorted(TPSM_ACCEPTS))
@pytest.mark.parametrize("key", sorted(HOSTILE))
def test_tpsm_config_hostile(field, key):
    value, text = HOSTILE[key]
    accepted = key in TPSM_ACCEPTS[field]
    if not accepted:
        refused(lambda: TPSMConfig(**{field: value}), f"TPSMConfig.{field}",
                value_text=None if key in ("nan",) else text)
        return
    cfg = TPSMConfig(**{field: value})
    stored = getattr(cfg, field)
    if value is None or (field == "lateral_accel_max" and value == INF):
        assert stored is None
    else:
        assert isinstance(stored, float) and stored == float(value)
    # the profile plans and is finite, with the limits respected
    t = traj(cfg, surface=FLAT if field == "normal_force_step" else None)
    assert math.isfinite(t.duration) and t.duration > 0
    smp = t.sample(np.linspace(0.0, t.duration, 50))
    assert np.isfinite(smp.speed).all() and (smp.speed <= cfg.v0 * (1 + 1e-12)).all()
    if field == "rho":  # the corner's tangent length is cut to the 10 m leg: radius 10 m at 90 degrees
        assert t.corner_radii == pytest.approx([10.0])


@pytest.mark.parametrize("field", sorted(TPSM_ACCEPTS))
@pytest.mark.parametrize("key", sorted(NUMERIC))
def test_tpsm_config_numpy_numbers(field, key):
    value = NUMERIC[key] if field != "normal_force_margin" else np.float64(0.5)
    cfg = TPSMConfig(**{field: value})
    stored = getattr(cfg, field)
    assert type(stored) is float and stored == float(value)


def test_tpsm_speeds_whose_squares_overflow_are_refused_and_the_profile_overflow_too():
    refused(lambda: TPSMConfig(v0=1e200), "TPSMConfig.v0", value_text="1e+200")
    refused(lambda: TPSMConfig(v_start=1e160), "TPSMConfig.v_start")
    refused(lambda: TPSMConfig(mass=1e308, gravity=10.0), "mass * gravity")
    refused(lambda: traj(TPSMConfig(v0=1e-320)), "overflows", value_text="v0 = ")
    # normal-force checks beyond max_samples are refused before they are made
    refused(lambda: traj(TPSMConfig(normal_force_step=1e-9), surface=FLAT), "normal_force_step", value_text="1e-09")


def test_v0_above_the_first_corner_starts_at_the_lower_limit():
    # corner 1 m ahead, radius 0.5 m at 0.1 rad/s: 0.05 m/s there; braking at 2 m/s^2 from v over 0.5 m
    t = traj(TPSMConfig(v0=5.0, psi_dot_max=0.1, rho=0.5), wps=[(0, 0), (1, 0), (1, 1)])
    line = t.pieces[0]["length"]
    assert t.tpsm_trace[0]["v0"] == pytest.approx(math.sqrt(0.05 ** 2 + 2 * 2.0 * line), rel=1e-12)
    refused(lambda: traj(TPSMConfig(v0=5.0, psi_dot_max=0.1, rho=0.5, v_start=5.0), wps=[(0, 0), (1, 0), (1, 1)]),
            "v_start", value_text="5 m/s")


# --- VehicleParams and ActuatorLimits -----------------------------------------------------------

@pytest.mark.parametrize("field", ["wheelbase", "mass", "gravity"])
@pytest.mark.parametrize("key", sorted(HOSTILE))
def test_vehicle_params_hostile(field, key):
    value, text = HOSTILE[key]
    if key != "huge":
        refused(lambda: VehicleParams(**{field: value}), f"VehicleParams.{field}",
                value_text=None if key == "nan" else text)
        return
    v = VehicleParams(**{field: value})  # 1e300 is a number; the run with it returns, finite and truthful
    r = check_run(simulate(traj(), FLAT, vehicle=v, output_dt=0.1))
    if field == "mass":  # on flat ground at constant speed F_N = m g on the straights
        assert r.normal_force[0] == pytest.approx(1e300 * 9.80665, rel=1e-9)


@pytest.mark.parametrize("key", sorted(NUMERIC))
def test_vehicle_params_numpy_numbers(key):
    v = VehicleParams(wheelbase=NUMERIC[key])
    assert type(v.wheelbase) is float and v.wheelbase == 2.0


@pytest.mark.parametrize("field", ["delta_max", "gamma_max"])
@pytest.mark.parametrize("key", sorted(HOSTILE))
def test_actuator_limits_hostile(field, key):
    value, text = HOSTILE[key]
    if key in ("none", "inf"):  # no limit, the same two ways
        assert getattr(ActuatorLimits(**{field: value}), field) is None
        assert ActuatorLimits(**{field: value}) == ActuatorLimits()
        return
    if key == "huge":
        lim = ActuatorLimits(**{field: value})
        r = check_run(simulate(traj(), FLAT, limits=lim, output_dt=0.1))
        free = simulate(traj(), FLAT, output_dt=0.1)
        assert r.ok and np.array_equal(r.state, free.state)  # a limit that never binds changes nothing
        return
    refused(lambda: ActuatorLimits(**{field: value}), f"ActuatorLimits.{field}",
            value_text=None if key == "nan" else text)


@pytest.mark.parametrize("accel, outcome", [
    ((-INF, INF), None), ((-1.0, INF), (-1.0, INF)), ((-INF, 2.0), (-INF, 2.0)), ((np.float64(-1), np.array(2.0)), (-1, 2)),
    ((NAN, 1.0), "refused"), ((-1.0, NAN), "refused"), ((1.0, 2.0), "refused"), ((-1.0, 0.0), "refused"),
    ((True, 1.0), "refused"), (("-1", 1.0), "refused"), ((-1.0,), "refused"), (3.0, "refused"), ("ab", "refused"),
    ((-1.0, 2.0, 3.0), "refused"),
])
def test_actuator_accel_pairs(accel, outcome):
    if outcome == "refused":
        refused(lambda: ActuatorLimits(accel=accel), "ActuatorLimits.accel")
    else:
        assert ActuatorLimits(accel=accel).accel == outcome


def test_tight_limits_still_give_a_truthful_run():
    lim = ActuatorLimits(delta_max=1e-300, gamma_max=1e-300, accel=(-1e-300, 1e-300))
    r = check_run(simulate(traj(), FLAT, limits=lim, output_dt=0.1))
    # it cannot steer: it reaches t_end (ok), far off the corner, with the limits flagged
    assert r.ok and r.max_error > 1.0 and (r.saturated != 0).any()


# --- simulate -----------------------------------------------------------------------------------

def _sim(**kw):
    kw.setdefault("output_dt", 0.1)
    return simulate(traj(), FLAT, **kw)


SCALAR_ARGS = {
    # name: {hostile key: "refused" | "run" | "accepted"}; unlisted keys are refused
    "rtol": {"huge": "refused"},
    "atol": {},
    "output_dt": {"huge": "accepted"},
    "control_rate": {"none": "accepted", "zero": "accepted", "huge": "refused"},  # 0: continuous, as None
    "min_speed": {"huge": "refused"},
    "t_start": {"zero": "accepted", "false": "refused"},
    "t_end": {"none": "accepted"},
    "max_steps": {},
}


@pytest.mark.parametrize("name", sorted(SCALAR_ARGS))
@pytest.mark.parametrize("key", sorted(HOSTILE))
def test_simulate_scalar_hostile(name, key):
    value, text = HOSTILE[key]
    outcome = SCALAR_ARGS[name].get(key, "refused")
    if outcome == "refused":
        refused(lambda: _sim(**{name: value}), name)
        return
    r = check_run(_sim(**{name: value}))
    assert r.ok
    if name == "output_dt":  # one output at the start and one at the end
        np.testing.assert_array_equal(r.t, [0.0, r.t_end])


def test_simulate_numbers_at_their_edges():
    check_run(_sim(rtol=1e-300, atol=1e-300))  # too much accuracy: CVODE's flag, not a hang
    assert not _sim(rtol=1e-300, atol=1e-300).ok and "TOO_MUCH_ACC" in _sim(rtol=1e-300, atol=1e-300).message
    assert check_run(_sim(min_speed=1e-12)).ok
    r = check_run(_sim(max_steps=3))
    assert not r.ok and "CV_TOO_MUCH_WORK" in r.message
    assert check_run(_sim(max_steps=np.int64(200000))).ok
    for v in (2.5, 1e30, 2 ** 40, 0):
        refused(lambda: _sim(max_steps=v), "max_steps")
    assert check_run(_sim(control_rate=np.float64(20.0))).ok
    refused(lambda: _sim(control_rate=1e12), "control_rate", value_text="limit")
    refused(lambda: _sim(output_dt=1e-7), "output_dt", value_text="offroad.limits.max_samples")
    d = traj().duration
    refused(lambda: _sim(t_start=d), "t_start")
    refused(lambda: _sim(t_start=d * (1 - 1e-15)), "t_end")  # a span of 1e-14 s
    refused(lambda: _sim(t_end=-1.0), "t_end")
    r = check_run(_sim(t_start=np.float64(1.0), t_end=np.array(2.0)))
    assert r.ok and r.t[0] == 1.0 and r.t[-1] == 2.0


@pytest.mark.parametrize("name", ["gains", "initial_offset"])
@pytest.mark.parametrize("value", [(NAN, 1.0), (INF, 1.0), (1.0, -INF), (True, 1.0), ("1", 1.0), None, 5.0, "ab",
                                   (1.0,), (1.0, 2.0, 3.0), np.bool_(False)])
def test_simulate_pairs_hostile(name, value):
    if name == "gains" and value is None:
        return  # gains=None: refused below with the others
    refused(lambda: _sim(**{name: value}), *(("gains", "k1", "k2") if name == "gains" else ("initial_offset",)))


def test_simulate_pair_edges():
    refused(lambda: _sim(gains=None), "gains")
    refused(lambda: _sim(gains=(0.0, 20.0)), "k1")
    refused(lambda: _sim(gains=(10.0, -1.0)), "k2")
    r = check_run(_sim(gains=(1e300, 1e300)))  # stiff beyond CVODE: it says so
    assert not r.ok and "CVODE failed" in r.message
    r = check_run(_sim(gains=(np.float64(10), np.array(20.0))))
    assert r.ok and r.max_error < 1e-6
    r = check_run(_sim(initial_offset=(1e300, 0.0)))
    assert not r.ok
    r = check_run(_sim(initial_offset=(0.5, 0.0), output_times=[0.5]))
    assert r.ok and r.error[0] == pytest.approx(offroad.control.closed_form_error(0.5, 0.5), abs=1e-5)


@pytest.mark.parametrize("state, outcome", [
    ((0, 0, 0, 2.0, 0), "run"),
    ((0, 0, 1e300, 2.0, 0), "run"),
    ((1e300, 0, 0, 2.0, 0), "run"),
    ((0, 0, 0, 1e300, 0), "run"),
    ((0, 0, 0, 0.0, 0), "refused"),
    ((0, 0, 0, -1.0, 0), "refused"),
    ((NAN, 0, 0, 2.0, 0), "refused"),
    ((0, INF, 0, 2.0, 0), "refused"),
    ((0, 0, 0, 2.0), "refused"),
    ("abcde", "refused"),
    ((True, 0, 0, 2.0, 0), "refused"),
    ([[0, 0, 0, 2.0, 0]], "run"),  # (1, 5): ravelled
])
def test_simulate_initial_state(state, outcome):
    if outcome == "refused":
        refused(lambda: _sim(initial_state=state), "initial_state")
    else:
        check_run(_sim(initial_state=state))


@pytest.mark.parametrize("times, outcome", [
    ([0.5, 0.2], "output_times[1] = 0.2"),
    ([0.5, 0.5], "output_times[1] = 0.5"),
    ([NAN], "output_times[0] = nan"),
    ([INF], "output_times[0] = inf"),
    ([-1.0], "output_times[0] = -1"),
    ([0.0, 100.0], "output_times[1] = 100"),
    (["0.5"], "output_times"),
    ([True, 1.0], "output_times"),
    ([[0.0, 1.0], [2.0, 3.0]], "1-D"),
    ([], "at least one"),
    ("0.5", "output_times"),
    ([0.5, 1.0, 2.0], "ok"),
    (np.array(1.5), "ok"),
])
def test_simulate_output_times(times, outcome):
    if outcome != "ok":
        refused(lambda: _sim(output_times=times), "output_times", value_text=outcome)
        return
    r = check_run(_sim(output_times=times))
    np.testing.assert_array_equal(r.t, np.atleast_1d(times))


@pytest.mark.parametrize("method", ["rk4", "", None, 1, b"adams", ["adams"], np.str_("bdf")])
def test_simulate_method(method):
    if isinstance(method, str) and method in ("adams", "bdf"):
        assert check_run(_sim(method=method)).ok
        return
    refused(lambda: _sim(method=method), "method")


def test_simulate_resource_limits_follow_the_setting(monkeypatch):
    monkeypatch.setattr(offroad.limits, "max_samples", 50)
    # the core counts them, naming the Python setting
    for kw, name in ((dict(output_dt=0.1), "output_dt"), (dict(output_dt=1.0, control_rate=20.0), "control_rate")):
        msg = refused(lambda: _sim(**kw), name, value_text="above max_samples 50")
        assert "offroad.limits.max_samples" in msg
    refused(lambda: _sim(output_times=np.linspace(0, 1, 51)), "output_times", value_text="51")
    refused(lambda: traj().sample(np.zeros(51)), "Trajectory.sample")
    refused(lambda: plan_local_path(np.column_stack([np.arange(60.0), np.zeros(60)])), "waypoints",
            value_text="60")
    assert check_run(_sim(output_dt=1.0)).ok


@pytest.mark.parametrize("cap", [2 ** 63 - 1, 2 ** 63, 10 ** 30])
def test_a_max_samples_beyond_64_bits_means_no_limit(monkeypatch, cap):
    monkeypatch.setattr(offroad.limits, "max_samples", cap)
    t = traj(surface=FLAT)
    assert t.corner_radii.tolist() == [6.0]
    r = check_run(_sim())
    assert r.ok and len(r.t) == 89
    assert offroad.base.limits.core_max_samples() == 2 ** 63 - 1


def test_a_max_samples_that_is_not_positive_is_refused_by_the_core(monkeypatch):
    monkeypatch.setattr(offroad.limits, "max_samples", -(2 ** 70))
    refused(lambda: _sim(), "max_samples")
    refused(lambda: traj(surface=FLAT), "max_samples")


def test_wrong_kinds_of_object():
    refused(lambda: simulate("traj", FLAT), "trajectory")
    refused(lambda: simulate(traj(), "flat"), "surface")
    refused(lambda: simulate(traj(), FLAT, vehicle=VehicleParams), "vehicle")
    refused(lambda: simulate(traj(), FLAT, limits=(1, 2)), "limits")


# --- runs that stop short, and the planned stop ---------------------------------------------------

def test_a_tight_corner_stops_the_run_short_and_says_why():
    t = traj(TPSMConfig(rho=0.01, psi_dot_max=0.5))
    r = check_run(simulate(t, FLAT))
    assert not r.ok and not r.stopped
    # braking from 0.05 to the corner's 0.005 m/s at 2 m/s^2 ends (0.05^2 - 0.005^2) / 4 m before the arc
    s_fall = t.pieces[0]["length"] - (0.05 ** 2 - 0.005 ** 2) / 4
    assert r.s_end == pytest.approx(s_fall, rel=1e-6)
    assert r.completed_fraction == pytest.approx(s_fall / t.length, rel=1e-6)
    assert r.end_time < r.t_end == r.trajectory_duration == t.duration
    for part in ("min_speed 0.05", "'turn' cap", "waypoint 1", "psi_dot_max 0.5", "raise rho", "lower min_speed"):
        assert part in r.message
    s = r.summary()
    assert s["ok"] is False and s["trajectory_duration_s"] == t.duration and s["end_time_s"] == r.end_time
    assert s["completed_fraction"] == r.completed_fraction and "duration_s" not in s
    # the profile says the same up front
    (st,) = t.slow_stretches(0.05)
    assert st["cap"] == "turn" and st["cap_speed"] == pytest.approx(0.005) and not st["at_end"]


def test_a_hairpin_is_a_tiny_fillet():
    t = traj(TPSMConfig(rho=0.001), wps=[(0, 0), (10, 0), (0, 0.01)])
    assert t.corner_radii[0] == pytest.approx(0.001, rel=1e-6)
    r = check_run(simulate(t, FLAT, output_dt=0.1))
    assert not r.ok and "'turn' cap" in r.message and 0.45 < r.completed_fraction < 0.5


def test_a_sharp_crest_stops_the_run_short_on_the_normal_force():
    # curvature -height / sigma^2 = -4000 1/m at the top: F_N >= 0.1 m g needs v <= sqrt(0.9 g / 4000) = 0.047 m/s
    bump = Surface.gaussian(height=0.00625, sigma=0.00125, x0=5.0, y0=0.0)
    t = traj(TPSMConfig(normal_force_step=0.0002), wps=[(0, 0), (10, 0)], surface=bump)
    (st,) = t.slow_stretches(0.05)
    assert st["cap"] == "normal_force" and st["lowest"] == pytest.approx(math.sqrt(0.9 * 9.80665 / 4000), rel=1e-3)
    r = check_run(simulate(t, bump, output_dt=0.1))
    assert not r.ok and "'normal_force' cap" in r.message and "normal_force_margin" in r.message


def test_the_planned_stop_is_ok_and_a_crawl_is_refused_up_front():
    t = traj(TPSMConfig(v_end=0.0))
    for dt in (0.01, 5.0):
        r = check_run(simulate(t, FLAT, output_dt=dt))
        assert r.ok and r.stopped and r.end_time == pytest.approx(t.duration - 0.025, abs=1e-6)
    refused(lambda: simulate(traj(TPSMConfig(v0=0.01)), FLAT), "min_speed", value_text="0.01 m/s")
    refused(lambda: simulate(traj(TPSMConfig(v_start=0.0)), FLAT), "min_speed", value_text="v_start")


# --- plan_local_path ------------------------------------------------------------------------------

@pytest.mark.parametrize("wps, text", [
    ([(0, 0), (0, 0), (1, 1)], "waypoints 0 and 1 are the same point"),
    ([(0, 0), (1e-9, 0)], "are the same point"),
    ([(0, 0), (1, 0), (0, 0)], "reverses at waypoint 1"),
    ([(0, 0), (NAN, 1)], "waypoint 1 (nan, 1.0) is not finite"),
    ([(0, 0), (INF, 1)], "is not finite"),
    ([(0, 0), (1e300, 0)], "waypoint 1 (1e+300, 0) is out of range"),
    ([(0, 0)], "at least two"),
    ([], "(N, 2) array"),
    (np.zeros((2, 2, 2)), "(N, 2) array"),
    ([0, 1, 2], "(N, 2) array"),
    ("0,0;1,1", "(N, 2) array"),
    ([("0", "0"), ("1", "1")], "(N, 2) array"),
    ([(True, False), (False, True)], "(N, 2) array"),
    (None, "(N, 2) array"),
    ([(0, 0), (1, 2, 3)], "(N, 2) array"),
])
def test_bad_waypoints(wps, text):
    refused(lambda: plan_local_path(wps), "waypoint", value_text=text)


def test_waypoints_that_are_valid_if_odd():
    t = plan_local_path([(0, 0), (1, 0), (2, 0)])  # collinear: no arc
    assert t.corner_radii == [0.0] and t.length == pytest.approx(2.0, rel=1e-15)
    t = plan_local_path(np.array([(0, 0), (2e-9, 0)], dtype=np.float32))
    assert t.length == pytest.approx(2e-9, rel=1e-6)
    t = plan_local_path([(-1e150, 0), (1e150, 0)])
    assert t.length == pytest.approx(2e150) and math.isfinite(t.duration)
    refused(lambda: simulate(t, FLAT), "output_dt", value_text="limit")  # 1e150 s of outputs
    t = plan_local_path([(0, 0), (10, 0), (10, 10), (0, 10), (0, 0)])  # a closed loop
    assert len(t.corner_radii) == 3 and check_run(simulate(t, FLAT, output_dt=0.5)).ok


def _clipping_terrain():
    """A flat 12 x 12 m terrain whose obstacle cell (x 6.5..7.5, y 0.5..1.5) the rho = 6 m arc of P clips.

    That arc runs from (4, 0) to (10, 6) about (4, 6): it crosses the cell for about 1.1 m, between its
    start, middle and end, which are all in free cells. Halved (3 m, from (7, 0) about (7, 3)) it stays
    below y = 0.5 up to x = 7.5, clear of the cell; the legs (y = 0 and x = 10) never touch it.
    """
    obstacles = np.zeros((12, 12), dtype=bool)
    obstacles[10, 7] = True  # row 10 is y = 1; column 7 is x = 7
    return offroad.Terrain(np.zeros((12, 12)), 1.0, obstacles=obstacles)


def _in_the_obstacle(t) -> bool:
    pos = t.evaluate(np.linspace(0.0, t.length, 4001))[0]
    return bool(((np.abs(pos[:, 0] - 7.0) < 0.5) & (np.abs(pos[:, 1] - 1.0) < 0.5)).any())


@pytest.mark.parametrize("key", sorted(HOSTILE))
def test_arc_sample_step_hostile(key):
    value, text = HOSTILE[key]
    terrain = _clipping_terrain()
    if key == "none":  # the default, a quarter cell: the clipping arc is found and halved
        t = plan_local_path(P, TPSMConfig(rho=6.0), terrain, arc_sample_step=value)
        assert t.corner_radii.tolist() == [3.0] and not _in_the_obstacle(t)
        assert t.corner_radii.tolist() == plan_local_path(P, TPSMConfig(rho=6.0), terrain).corner_radii.tolist()
        return
    if key == "huge":  # one step an arc: only its ends and middle are tested, and they miss the obstacle
        t = plan_local_path(P, TPSMConfig(rho=6.0), terrain, arc_sample_step=value)
        assert t.corner_radii.tolist() == [6.0] and _in_the_obstacle(t)
        return
    refused(lambda: plan_local_path(P, TPSMConfig(rho=6.0), terrain, arc_sample_step=value), "arc_sample_step",
            value_text=None if key == "nan" else text.lstrip("'").rstrip("'"))


def test_trajectory_queries_hostile():
    t = traj()
    for bad in ("1", [NAN], [[0.0, 1.0]], [True], None):
        refused(lambda: t.sample(bad), "t")
    for bad in ("1", [INF], [[0.0, 1.0]]):
        refused(lambda: t.evaluate(bad), "s")
    refused(lambda: t.time_at([NAN]), "s")
    refused(lambda: t.normal_force(True, 1.0), "s")
    refused(lambda: t.slow_stretches(0.0), "min_speed")
    assert t.time_at(np.array([[0.0, t.length]])).shape == (1, 2)
    # a bool is refused inside a list too (NumPy would make [True, 1.0] the floats [1.0, 1.0]), as for output_times
    for fn in (t.sample, t.evaluate, t.time_at):
        refused(lambda: fn([True, 1.0]), "t", "s", value_text="not bools")
        refused(lambda: fn([[1.0], [np.bool_(False)]]), "t", "s", value_text="not bools")
        assert np.isfinite(fn([0, 1.0]) if fn is t.time_at else fn([0, 1.0])[1]).all()
    refused(lambda: _sim(output_times=[1.0, np.bool_(True)]), "output_times", value_text="not bools")
    refused(lambda: plan_local_path([(0.0, 0.0), (True, 1.0)]), "waypoints")


@pytest.mark.parametrize("surface", [None, FLAT])
def test_normal_force_hostile(surface):
    t = traj(surface=surface)
    for key, (value, text) in HOSTILE.items():
        if key in ("zero", "negative", "huge"):  # speeds of either sign and 1e300 m/s^2... 1e300 squares to inf
            continue
        refused(lambda: t.normal_force(1.0, value), "v", value_text=None if key == "nan" else text)
        refused(lambda: t.normal_force(value, 1.0), "s", value_text=None if key == "nan" else text)
    refused(lambda: t.normal_force(1.0, 1e160), "v", value_text="1e+160")  # its square overflows: not NaN
    refused(lambda: t.normal_force(1.0, 10 ** 400), "v")
    assert t.normal_force(1.0, 1e150) == pytest.approx(1500.0 * 9.80665)  # flat: m g at any speed
    assert t.normal_force(1.0, -2.0) == t.normal_force(1.0, 2.0) == t.normal_force(-5.0, 0.0)
    assert t.normal_force(np.float64(1.0), np.array(2.0)) == t.normal_force(1, 2)


# --- Surface constructors -------------------------------------------------------------------------

ANALYTIC = {
    # kind: (factory, parameters in call order with default values, formula z(x, y, **p))
    "plane": (Surface.plane, dict(z0=1.0, slope_x=0.1, slope_y=-0.2),
              lambda x, y, p: p["z0"] + p["slope_x"] * x + p["slope_y"] * y),
    "quadric": (Surface.quadric, dict(z0=1.0, a=0.01, b=-0.02, c=0.005, d=0.1, e=0.2),
                lambda x, y, p: p["z0"] + p["a"] * x * x + p["b"] * y * y + p["c"] * x * y + p["d"] * x + p["e"] * y),
    "hills": (Surface.hills, dict(amplitude=2.0, wavelength_x=40.0, wavelength_y=30.0, phase_x=0.3, phase_y=1.1, z0=5.0),
              lambda x, y, p: p["z0"] + p["amplitude"] * math.sin(2 * math.pi * x / p["wavelength_x"] + p["phase_x"])
              * math.sin(2 * math.pi * y / p["wavelength_y"] + p["phase_y"])),
    "gaussian": (Surface.gaussian, dict(height=5.0, sigma=20.0, x0=3.0, y0=-4.0, z0=1.0),
                 lambda x, y, p: p["z0"] + p["height"] * np.exp(-0.5 * (np.hypot(x - np.float64(p["x0"]),
                                                                                 y - np.float64(p["y0"]))
                                                                        / np.float64(p["sigma"])) ** 2)),
}
POSITIVE = {"wavelength_x", "wavelength_y", "sigma"}
CASES = [(kind, name) for kind, (_, params, _) in ANALYTIC.items() for name in params]


@pytest.mark.parametrize("kind, name", CASES)
@pytest.mark.parametrize("key", sorted(HOSTILE))
def test_analytic_surface_hostile(kind, name, key):
    factory, params, formula = ANALYTIC[kind]
    value, text = HOSTILE[key]
    p = dict(params, **{name: value})
    if key in ("nan", "inf", "-inf", "true", "false", "np_bool", "str", "none") or (
            name in POSITIVE and key in ("zero", "negative")):
        refused(lambda: factory(**p), name, value_text=None if key == "nan" else text)
        return
    if key == "huge":  # 1e300 alone overflows nothing of any kind: a surface, and the formula's finite value
        s = factory(**p)
        z = s(0.5, 0.25)
        with np.errstate(over="ignore", under="ignore"):
            want = formula(0.5, 0.25, p)
        assert math.isfinite(z) and z == pytest.approx(want, rel=1e-9)
        return
    s = factory(**p)  # 0 and -1 are ordinary values here
    for x, y in ((0.0, 0.0), (7.5, -3.25), (-20.0, 40.0)):
        assert s(x, y) == pytest.approx(formula(x, y, p), rel=1e-12, abs=1e-12)


# Parameters at the edge of a float, each with its one outcome: refused (a curvature that overflows,
# named), an error where a value overflows at (0.5, 0.25) (not inf), or the formula's finite value.
EXTREME = [
    ("gaussian", "height", 1e308, "refused", "gaussian curvature height / sigma^2 overflows (height 1e+308"),
    ("gaussian", "sigma", 1e-160, "refused", "gaussian curvature height / sigma^2 overflows (height 5, sigma 1e-160)"),
    ("hills", "wavelength_y", 1e-300, "refused", "hills curvature amplitude (2 pi / wavelength_y)^2 overflows"),
    ("quadric", "a", 1e308, "overflow", "overflows at point (0.5, 0.25): z = 2.5e+307, fx = inf"),
    ("quadric", "b", 1e308, "overflow", "overflows at point (0.5, 0.25): z = 6.25e+306, fx = 0.11125, fy = inf"),
    ("quadric", "c", 1e308, "value", None),
    ("quadric", "d", 1.7e308, "value", None),
    ("plane", "slope_x", 1e308, "value", None),
    ("plane", "z0", 1.7e308, "value", None),
    ("hills", "amplitude", 1.7e308, "value", None),
    ("hills", "z0", 1.7976e308, "value", None),
    ("gaussian", "z0", 1.7e308, "value", None),
]


@pytest.mark.parametrize("kind, name, value, outcome, text", EXTREME)
def test_analytic_surface_extreme_parameters(kind, name, value, outcome, text):
    factory, params, formula = ANALYTIC[kind]
    p = dict(params, **{name: value})
    if outcome == "refused":
        with pytest.raises(ValueError) as info:
            factory(**p)
        assert text in str(info.value) and not isinstance(info.value, OffroadError)
        return
    s = factory(**p)
    if outcome == "overflow":
        with pytest.raises(OffroadError) as info:
            s(0.5, 0.25)
        assert text in str(info.value) and f"{kind} " in str(info.value)
        return
    assert outcome == "value"
    with np.errstate(over="ignore", under="ignore"):
        want = formula(0.5, 0.25, p)
    z = s(0.5, 0.25)
    assert math.isfinite(z) and z == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("kind, name", CASES)
def test_analytic_surface_int_beyond_float(kind, name):
    factory, params, _ = ANALYTIC[kind]
    msg = refused(lambda: factory(**dict(params, **{name: 10 ** 400})), f"{kind} {name}",
                  value_text="beyond the range of a float")
    assert "Unable to cast" not in msg and len(msg) < 400  # the 401 digits are cut short


@pytest.mark.parametrize("kind", sorted(ANALYTIC))
@pytest.mark.parametrize("key", sorted(NUMERIC))
def test_analytic_surface_numpy_numbers(kind, key):
    factory, params, formula = ANALYTIC[kind]
    name = list(params)[0]
    p = dict(params, **{name: NUMERIC[key]})
    assert factory(**p)(1.5, 2.5) == pytest.approx(formula(1.5, 2.5, {k: float(v) for k, v in p.items()}), rel=1e-12)


def test_analytic_surfaces_far_out_and_narrow():
    g = Surface.gaussian(height=1.0, sigma=1e-100)
    e = g.eval(1.0, 0.0)  # exp underflows: flat, not 0 * inf
    assert e["z"] == 0.0 and e["fxx"] == 0.0 and e["fxy"] == 0.0
    refused(lambda: Surface.gaussian(height=1.0, sigma=1e-300), "sigma", value_text="1e-300")
    refused(lambda: Surface.hills(1.0, 1e-300, 1.0), "wavelength_x", value_text="1e-300")
    steep = Surface.plane(slope_x=1e308)
    with pytest.raises(OffroadError, match=r"overflows at point \(x\[1\], y\[1\]\) = \(10, 0\)"):
        steep.z(np.array([1.0, 10.0]), np.zeros(2))


GRID_CELL = {"nan": "nan", "inf": "inf", "-inf": "-inf", "huge": "1e+300"}


@pytest.mark.parametrize("key", sorted(GRID_CELL))
def test_grid_elevation_hostile_cell(key):
    z = np.zeros((4, 5))
    z[2, 3] = HOSTILE[key][0]
    refused(lambda: Surface.from_grid(z, 1.0), "elevation", value_text=f"at cell (2, 3)")


@pytest.mark.parametrize("elevation, text", [
    (np.zeros((1, 1)), "at least 2 rows and 2 columns"),
    (np.zeros((1, 2)), "at least 2 rows and 2 columns"),
    (np.zeros((3, 1)), "at least 2 rows and 2 columns"),
    (np.zeros((0, 0)), "at least 2 rows and 2 columns"),
    (np.zeros((2, 2, 2)), "2-D array"),
    (np.zeros(4), "2-D array"),
    (np.array([["a", "b"], ["c", "d"]]), "real numbers"),
    (np.ones((2, 2), dtype=bool), "real numbers"),
    (None, "2-D array"),
    ("abc", "2-D array"),
])
def test_grid_elevation_hostile_shape(elevation, text):
    refused(lambda: Surface.from_grid(elevation, 1.0), "elevation", value_text=text)


@pytest.mark.parametrize("key", sorted(HOSTILE))
def test_grid_cell_size_hostile(key):
    value, text = HOSTILE[key]
    z = np.arange(20.0).reshape(4, 5)
    refused(lambda: Surface.from_grid(z, value), "cell_size", value_text=None if key in ("nan",) else text)
    refused(lambda: Surface.from_grid(z, (1.0, value)), "cell_size")


@pytest.mark.parametrize("cell_size, origin, name", [
    (10 ** 400, (0.0, 0.0), "cell_size"),
    ((1.0, -(10 ** 400)), (0.0, 0.0), "cell_size dy"),
    (1.0, (10 ** 400, 0.0), "origin x0"),
    (1.0, (0.0, np.array(10 ** 300) * 10 ** 100), "origin"),  # an object array: not a real number
])
def test_grid_ints_beyond_float(cell_size, origin, name):
    z = np.arange(20.0).reshape(4, 5)
    msg = refused(lambda: Surface.from_grid(z, cell_size, origin=origin), name)
    assert "Unable to cast" not in msg and len(msg) < 400


def test_points_beyond_float():
    refused(lambda: FLAT(10 ** 400, 0.0), "x", value_text="is not a finite coordinate")
    refused(lambda: FLAT.gradient(0.0, -(10 ** 400)), "y", value_text="is not a finite coordinate")
    assert FLAT(10 ** 300, 0) == 0.0


@pytest.mark.parametrize("key", sorted(HOSTILE))
def test_grid_origin_hostile(key):
    value, text = HOSTILE[key]
    z = np.arange(20.0).reshape(4, 5)
    if key in ("zero", "negative"):
        s = Surface.from_grid(z, 1.0, origin=(value, value))
        assert s(value + 1.0, value - 2.0) == pytest.approx(z[2, 1], abs=1e-12)
        return
    refused(lambda: Surface.from_grid(z, 1.0, origin=(value, 0.0)), "origin")


def test_grid_tiny_and_numeric_cell_sizes_against_scipy():
    from scipy.interpolate import RectBivariateSpline

    rng = np.random.default_rng(3)
    for rows, cols in ((2, 2), (2, 3), (3, 2), (3, 3), (4, 5)):
        z = rng.normal(size=(rows, cols))
        for cs in (1.5, np.float64(1.5), np.array(1.5), (1.5, np.int64(2))):
            dx, dy = (float(cs), float(cs)) if np.ndim(cs) == 0 and not isinstance(cs, tuple) else map(float, cs)
            s = Surface.from_grid(z, cs, origin=(10.0, 20.0))
            xs = 10.0 + dx * np.arange(cols)
            ys = 20.0 - dy * np.arange(rows)
            # the oracle on increasing y: rows reversed; degree min(3, n - 1) per axis
            ref = RectBivariateSpline(ys[::-1], xs, z[::-1], kx=min(3, rows - 1), ky=min(3, cols - 1), s=0)
            px = rng.uniform(xs[0], xs[-1], 20)
            py = rng.uniform(ys[-1], ys[0], 20)
            np.testing.assert_allclose(s(px, py), ref.ev(py, px), rtol=1e-10, atol=1e-12)
            fx, fy = s.gradient(px, py)
            if cols > 2:  # SciPy differentiates only below the degree; a line's slope is the difference
                np.testing.assert_allclose(fx, ref.ev(py, px, dy=1), rtol=1e-9, atol=1e-11)
            else:
                np.testing.assert_allclose(fx, (ref.ev(py, xs[1] + 0 * px) - ref.ev(py, xs[0] + 0 * px)) / dx,
                                           rtol=1e-9, atol=1e-11)
            if rows > 2:
                np.testing.assert_allclose(fy, ref.ev(py, px, dx=1), rtol=1e-9, atol=1e-11)


def test_grid_limits_of_size_and_range():
    z = np.zeros((3, 3))
    refused(lambda: Surface.from_grid(z, 1e-7), "cell_size dx", value_text="1e-07")
    refused(lambda: Surface.from_grid(z, (1.0, 1e10)), "cell_size dy", value_text="1e+10")
    refused(lambda: Surface.from_grid(z, 1e-3, origin=(1e300, 0.0)), "origin", value_text="rounding")
    z[1, 1] = 2e12
    refused(lambda: Surface.from_grid(z, 1.0), "elevation", value_text="at cell (1, 1)")
    z[1, 1] = 1e12  # at the limit: accepted, and finite to the second derivatives
    s = Surface.from_grid(z, 1e-6)
    e = s.eval(np.linspace(0, 2e-6, 7), np.linspace(-2e-6, 0, 7))
    assert all(np.isfinite(v).all() for v in e.values())
