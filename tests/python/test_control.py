"""The car on 3-D terrain, the feedback-linearising controller and the CVODE closed loop."""
from __future__ import annotations

import csv
import math
import threading
from pathlib import Path

import numpy as np
import pytest

import offroad
from offroad import _core

import vehicle_numpy as ref  # noqa: E402

PAPER = [(885.0, 418.5), (892.5, 411.0), (885.0, 403.5)]
MINNESOTA = Path(offroad.__file__).parent / "data" / "minnesota_lidar_1m.tif"
L = 2.5
CAR = _core.VehicleParams(wheelbase=L, mass=1500.0, gravity=9.80665)


def paper_trajectory():
    return offroad.plan_local_path(PAPER, offroad.TPSMConfig(v0=2.0, psi_dot_max=1.0, rho=6.0))


def dem_patch():
    """The paper's LPP example placed on a real DEM: a 100 x 100 m window of the Minnesota 1 m LiDAR DEM."""
    t = offroad.load_terrain(MINNESOTA).crop((150, 250), (150, 250))
    return offroad.Surface.from_grid(t.elevation, t.cell_size, origin=(840.0, 460.0))


HILL = offroad.Surface.hills(amplitude=2.0, wavelength_x=40.0, wavelength_y=30.0, phase_x=0.3, phase_y=1.1, z0=50.0)


def closed_form(t, e0, k1=10.0, k2=20.0):
    """E'' + k1 E' + k2 E = 0, E(0) = e0, E'(0) = 0 (roots -5 +- sqrt 5 for the paper's gains)."""
    r1, r2 = (-k1 + math.sqrt(k1 * k1 - 4 * k2)) / 2, (-k1 - math.sqrt(k1 * k1 - 4 * k2)) / 2
    return e0 * (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1)


def derivs(surface, x, y):
    e = surface.eval(x, y)
    return tuple(float(e[k]) for k in ("z", "fx", "fy", "fxx", "fxy", "fyy"))


# --- the model -----------------------------------------------------------------------------------

@pytest.mark.parametrize("delta", [-0.5, -0.1, 0.0, 0.2, 0.6])
def test_flat_ground_is_the_kinematic_bicycle(delta):
    flat = offroad.Surface.plane(12.0, 0.0, 0.0)
    k = _core.vehicle_kinematics(3.0, -4.0, 0.4, 2.5, delta, flat, CAR)
    assert k["psi_dot"] == pytest.approx(2.5 * math.sin(delta) / L, rel=1e-14, abs=1e-15)
    assert k["roll_rate"] == 0.0 and k["pitch_rate"] == 0.0
    np.testing.assert_allclose(k["velocity"], [2.5 * math.cos(0.4 + delta), 2.5 * math.sin(0.4 + delta), 0.0])


@pytest.mark.parametrize("seed", range(6))
def test_model_matches_an_independent_numpy_implementation(seed):
    rng = np.random.default_rng(seed)
    surface = HILL if seed % 2 else offroad.Surface.quadric(3.0, -0.02, 0.015, 0.01, 0.2, -0.1)
    x, y = rng.uniform(-30, 30, 2)
    state = (x, y, rng.uniform(-3, 3), rng.uniform(0.5, 5), rng.uniform(-0.6, 0.6))
    k = _core.vehicle_kinematics(*state, surface, CAR)
    r = ref.kinematics(state, derivs(surface, x, y), L)
    for a, b in [("roll", "phi"), ("pitch", "theta"), ("roll_rate", "phi_dot"), ("pitch_rate", "theta_dot"),
                 ("psi_dot", "psi_dot")]:
        assert k[a] == pytest.approx(r[b], rel=1e-12, abs=1e-14), a
    for a in ("i_t", "j_t", "k_t", "i_b", "j_b", "omega_t", "omega_b"):
        np.testing.assert_allclose(k[a], r[a], rtol=1e-12, atol=1e-14, err_msg=a)
    np.testing.assert_allclose(k["velocity"], r["rdot"], rtol=1e-12, atol=1e-14)


def test_roll_and_pitch_rates_are_the_time_derivatives_along_the_motion():
    for surface in (HILL, dem_patch()):
        x, y = 888.37, 412.61  # off the spline's knots (cell centres), where f''' jumps
        k = _core.vehicle_kinematics(x, y, 0.7, 3.0, 0.1, surface, CAR)
        vx, vy, _ = k["velocity"]
        h = 1e-5
        kp = _core.vehicle_kinematics(x + vx * h, y + vy * h, 0.7, 3.0, 0.1, surface, CAR)
        km = _core.vehicle_kinematics(x - vx * h, y - vy * h, 0.7, 3.0, 0.1, surface, CAR)
        assert (kp["roll"] - km["roll"]) / (2 * h) == pytest.approx(k["roll_rate"], rel=1e-6, abs=1e-10)
        assert (kp["pitch"] - km["pitch"]) / (2 * h) == pytest.approx(k["pitch_rate"], rel=1e-6, abs=1e-10)


# --- the closed loop -----------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["dem", "hill"])
def test_started_on_the_trajectory_the_error_stays_at_tolerance(name):
    surface = dem_patch() if name == "dem" else HILL
    traj = paper_trajectory()
    r = offroad.simulate(traj, surface)
    assert r.ok, r.message
    assert r.max_error <= 1e-6
    assert r.t[-1] == pytest.approx(traj.duration)
    assert r.restarts >= len(traj.breakpoints_t) - 1


@pytest.mark.parametrize("name", ["dem", "hill"])
def test_started_half_a_metre_off_the_error_follows_the_closed_form(name):
    surface = dem_patch() if name == "dem" else HILL
    r = offroad.simulate(paper_trajectory(), surface, initial_offset=(0.3, 0.4), output_dt=0.005)
    assert r.ok, r.message
    assert r.error[0] == pytest.approx(0.5, abs=1e-12)
    np.testing.assert_allclose(r.error, closed_form(r.t, 0.5), atol=1e-5)
    # the direction of E does not change either (both components obey the same ODE)
    big = r.error > 1e-2  # where the integrator's own error is small beside E
    np.testing.assert_allclose(r.error_xy[big] / r.error[big, None], [[0.6, 0.8]] * int(big.sum()), atol=1e-4)


def test_gains_change_the_response():
    r = offroad.simulate(paper_trajectory(), HILL, gains=(6.0, 5.0), initial_offset=(0.5, 0.0), output_dt=0.005)
    assert r.ok
    np.testing.assert_allclose(r.error, closed_form(r.t, 0.5, 6.0, 5.0), atol=1e-5)
    assert offroad.control.closed_form_error(1.0, 0.5, 6.0, 5.0) == pytest.approx(closed_form(1.0, 0.5, 6.0, 5.0))


def test_sampled_control_error_grows_as_the_rate_falls():
    traj = paper_trajectory()
    errors = []
    for rate in (200.0, 50.0, 20.0, 10.0):
        r = offroad.simulate(traj, HILL, control_rate=rate)
        assert r.ok, r.message
        errors.append(r.max_error)
    assert all(a < b for a, b in zip(errors, errors[1:])), errors
    assert errors[0] > 1e-6  # sampling costs accuracy even at 200 Hz


def test_steering_limit_is_reported_when_it_binds():
    traj = paper_trajectory()
    free = offroad.simulate(traj, HILL)
    tight = offroad.simulate(traj, HILL, limits=offroad.ActuatorLimits(delta_max=0.15, gamma_max=2.0))
    assert free.time_saturated == 0.0 and not free.saturated.any()
    assert tight.ok and tight.time_saturated > 0.5
    assert (tight.saturated & 4).any()  # the steering stop
    assert np.abs(tight.state[:, 4]).max() <= 0.15 + 1e-6
    assert tight.max_error > 100 * max(free.max_error, 1e-9)


def test_contact_loss_is_detected_over_a_crest():
    # a straight run at 20 m/s over z = -0.02 (x - 50)^2, planned without the surface so it does not slow down
    path = [(30.0, 0.0), (70.0, 0.0)]
    traj = offroad.plan_local_path(path, offroad.TPSMConfig(v0=20.0))
    crest = offroad.Surface.quadric(0.0, -0.02, 0.0, 0.0, 2.0, 0.0)
    r = offroad.simulate(traj, crest, vehicle=offroad.VehicleParams(mass=1200.0))
    assert r.ok and r.contact_lost
    assert r.min_normal_force < 0 and "leave the ground" in r.message
    assert 45 < r.state[np.argmin(r.normal_force), 0] < 55
    # F_N = m (g + v^2 t'Ht) / N at the top, from the closed loop's own numbers
    top = np.argmin(np.abs(r.state[:, 0] - 50.0))
    v = r.state[top, 3]
    assert r.normal_force[top] == pytest.approx(1200.0 * (9.80665 - 0.04 * v * v), rel=1e-3)
    slow = offroad.plan_local_path(path, offroad.TPSMConfig(v0=20.0), surface=crest)
    assert any(p["rule"] == 1 for p in slow.tpsm_trace)
    s = offroad.simulate(slow, crest, vehicle=offroad.VehicleParams(mass=1200.0))
    assert s.ok and not s.contact_lost  # the LPP's normal-force cap prevents it
    assert s.min_normal_force >= 0.1 * 1200.0 * 9.80665 * (1 - 1e-3)


def test_frames_orthonormal_and_z_on_the_surface_along_the_run():
    surface = dem_patch()
    r = offroad.simulate(paper_trajectory(), surface, initial_offset=(0.2, -0.1), output_dt=0.1)
    np.testing.assert_allclose(r.z, surface(r.state[:, 0], r.state[:, 1]), rtol=1e-15)
    # and on the DEM itself: SciPy's interpolating bicubic spline (the same not-a-knot spline) through the patch
    from scipy.interpolate import RectBivariateSpline

    t = offroad.load_terrain(MINNESOTA).crop((150, 250), (150, 250))
    xs, ys = 840.0 + np.arange(100), 460.0 - np.arange(100)[::-1]
    spline = RectBivariateSpline(xs, ys, t.elevation[::-1].T, kx=3, ky=3, s=0)
    np.testing.assert_allclose(r.z, spline(r.state[:, 0], r.state[:, 1], grid=False), atol=1e-8)
    for x, y, psi, v, delta in r.state:
        k = _core.vehicle_kinematics(x, y, psi, v, delta, surface, CAR)
        m = np.array([k["i_b"], k["j_b"], k["k_b"]])
        np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-13)
        assert np.dot(k["velocity"], k["k_t"]) == pytest.approx(0.0, abs=1e-12)


def test_failures_are_reported_with_the_flag_and_no_nans():
    r = offroad.simulate(paper_trajectory(), HILL, max_steps=3)
    assert not r.ok and "CV_TOO_MUCH_WORK" in r.message and "t = " in r.message
    assert np.isfinite(r.state).all() and np.isfinite(r.normal_force).all()
    small = offroad.Surface.from_grid(np.zeros((5, 5)), 1.0, origin=(884.0, 419.0))
    off = offroad.simulate(paper_trajectory(), small)
    assert not off.ok and "left the surface" in off.message
    assert np.isfinite(off.state).all()
    # the run stopped 2.1 s in: everything recorded up to there is finite
    assert len(off.t) > 200 and off.t[-1] == pytest.approx(2.12, abs=0.01)
    for a in (off.error, off.normal_force, off.inputs, off.roll, off.pitch, off.z):
        assert np.isfinite(a).all()


def test_output_at_requested_times():
    times = [0.5, 1.0, 2.345, 7.0]
    r = offroad.simulate(paper_trajectory(), HILL, initial_offset=(0.5, 0.0), output_times=times)
    np.testing.assert_array_equal(r.t, times)
    np.testing.assert_allclose(r.error, closed_form(np.array(times), 0.5), atol=1e-5)
    with pytest.raises(ValueError, match=r"output_times must increase strictly.*output_times\[1\] = 0.2"):
        offroad.simulate(paper_trajectory(), HILL, output_times=[0.5, 0.2])


def test_bdf_and_adams_agree():
    a = offroad.simulate(paper_trajectory(), HILL, initial_offset=(0.5, 0.0), method="adams", rtol=1e-9, atol=1e-9)
    b = offroad.simulate(paper_trajectory(), HILL, initial_offset=(0.5, 0.0), method="bdf", rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(a.state, b.state, atol=1e-5)


@pytest.mark.parametrize("kw, pattern", [
    (dict(gains=(0.0, 20.0)), "ControlGains.k1 = 0: expected a finite gain > 0"),
    (dict(gains=(10.0,)), r"simulate.gains = \(10.0,\): expected a pair of real numbers"),
    (dict(rtol=-1.0), r"SimulationOptions.rtol = -1: expected a tolerance in \(0, 1\)"),
    (dict(output_dt=0.0), "SimulationOptions.output_dt = 0: expected a finite time > 0"),
    (dict(control_rate=-5.0), "SimulationOptions.control_rate = -5: expected a finite rate >= 0 Hz"),
    (dict(t_end=100.0), r"t_end must be in \(0, 9.31"),
    (dict(initial_offset=(float("nan"), 0.0)), r"SimulationOptions.initial_offset = \(nan, 0\): expected finite"),
    (dict(method="rk4"), "method must be 'adams' or 'bdf'"),
    (dict(vehicle=offroad.VehicleParams), "vehicle must be an offroad.VehicleParams"),
])
def test_bad_simulation_input(kw, pattern):
    with pytest.raises(ValueError, match=pattern):
        offroad.simulate(paper_trajectory(), HILL, **kw)


def test_bad_vehicle_and_limits():
    with pytest.raises(ValueError, match=r"VehicleParams.wheelbase = -1: expected a finite length > 0 m"):
        offroad.VehicleParams(wheelbase=-1.0)
    with pytest.raises(ValueError, match=r"ActuatorLimits.accel_min = 1: expected < 0 m/s\^2"):
        offroad.ActuatorLimits(accel=(1.0, 2.0))


def test_csv_and_summary(tmp_path):
    r = offroad.simulate(paper_trajectory(), HILL, initial_offset=(0.5, 0.0), output_dt=0.1)
    out = tmp_path / "sim.csv"
    r.to_csv(out)
    with out.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(r.t)
    assert list(rows[0]) == ["t", "x", "y", "z", "psi", "v", "delta", "x_d", "y_d", "error", "roll", "pitch",
                             "normal_force", "a_t", "gamma", "saturated"]
    assert float(rows[5]["error"]) == pytest.approx(r.error[5], rel=1e-15)
    s = r.summary()
    assert s["ok"] and s["max_error_m"] == pytest.approx(0.5) and s["gains"] == [10.0, 20.0]


def test_simulations_run_in_parallel_threads_with_the_same_results():
    traj = paper_trajectory()
    out = [None, None]

    def run(i):
        out[i] = offroad.simulate(traj, HILL, initial_offset=(0.5, 0.0))

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    np.testing.assert_array_equal(out[0].state, out[1].state)


def test_plots_of_the_run(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from offroad.output.plots import plot_path_3d, plot_tracking

    r = offroad.simulate(paper_trajectory(), HILL, initial_offset=(0.5, 0.0))
    fig = plot_tracking(r)
    assert len(fig.axes) == 3
    fig2 = plot_path_3d(r)
    assert fig2.axes[0].name == "3d"
    for f in (fig, fig2):
        f.savefig(tmp_path / "x.png")
        plt.close(f)


def test_readme_control_example_runs(tmp_path, monkeypatch):
    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    start = text.index("## Vehicle on 3-D terrain and feedback control")
    block = text[text.index("```python", start) + 9: text.index("```", text.index("```python", start) + 9)]
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(block, "README.md", "exec"), ns)
    assert ns["run"].ok and ns["run"].max_error == pytest.approx(0.5)
    assert (tmp_path / "run.csv").stat().st_size > 1000


def test_a_run_continues_from_a_state_at_t_start():
    traj = paper_trajectory()
    whole = offroad.simulate(traj, HILL, initial_offset=(0.2, 0.1))
    first = offroad.simulate(traj, HILL, initial_offset=(0.2, 0.1), t_end=3.0)
    rest = offroad.simulate(traj, HILL, initial_state=first.state[-1], t_start=3.0)
    assert rest.ok and rest.t[0] == 3.0 and rest.t[-1] == pytest.approx(traj.duration)
    np.testing.assert_array_equal(rest.state[0], first.state[-1])
    np.testing.assert_allclose(rest.state[-1], whole.state[-1], rtol=0, atol=1e-7)
    assert rest.summary()["t_start"] == 3.0 and rest.summary()["initial_state"] == list(first.state[-1])
    with pytest.raises(ValueError, match=r"SimulationOptions.initial_state = \(1.0, 2.0, 3.0\): expected \(x, y, psi, v, "
                                         r"delta\)"):
        offroad.simulate(traj, HILL, initial_state=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match=r"SimulationOptions.initial_offset = \(0.1, 0\): expected \(0, 0\) when "
                                         r"initial_state is given"):
        offroad.simulate(traj, HILL, initial_state=first.state[-1], initial_offset=(0.1, 0.0), t_start=3.0)
    with pytest.raises(ValueError, match=r"t_start must be in \[0, 9.31"):
        offroad.simulate(traj, HILL, t_start=100.0)
    with pytest.raises(ValueError, match="SimulationOptions.initial_state.v = 0: expected > min_speed"):
        offroad.simulate(traj, HILL, initial_state=(885.0, 418.5, -0.78, 0.0, 0.0))


def test_a_trajectory_that_stops_at_its_end_is_a_normal_end():
    traj = offroad.plan_local_path(PAPER, offroad.TPSMConfig(v0=2.0, psi_dot_max=1.0, rho=6.0, v_end=0.0))
    r = offroad.simulate(traj, HILL, initial_offset=(0.3, 0.4))
    assert r.ok and r.stopped and "brought the car to rest" in r.message
    # the run ends where v_T falls to min_speed (0.05 m/s), 0.05 / 2 s before the end at decel_max 2 m/s^2
    assert r.state[-1, 3] == pytest.approx(0.05, rel=1e-6)
    assert r.end_time == r.t[-1] == pytest.approx(traj.duration - 0.025, abs=2e-3)  # the offset leaves a lag
    assert r.trajectory_duration == traj.duration and r.completed_fraction == pytest.approx(1.0, abs=1e-4)
    s = r.summary()
    assert s["trajectory_duration_s"] == traj.duration and s["end_time_s"] == r.end_time and "duration_s" not in s
    going = offroad.simulate(paper_trajectory(), HILL)
    assert going.ok and not going.stopped


def test_a_run_stopped_short_by_a_corner_is_not_ok():
    # rho 0.05 m at psi_dot_max 0.5 rad/s: 0.025 m/s on the arc, below min_speed 0.05 m/s
    traj = offroad.plan_local_path(PAPER, offroad.TPSMConfig(v0=2.0, psi_dot_max=0.5, rho=0.05))
    r = offroad.simulate(traj, HILL)
    assert not r.ok and not r.stopped
    assert "'turn' cap" in r.message and "raise rho" in r.message and "psi_dot_max" in r.message
    assert r.end_time < traj.duration / 2 and r.completed_fraction == pytest.approx(r.s_end / traj.length)
    assert r.s_end < traj.breakpoints_s[0]  # it fell to min_speed braking for the arc, before it
    assert r.summary()["completed_fraction"] == r.completed_fraction
    ok = offroad.simulate(traj, HILL, min_speed=0.01)  # below the corner's 0.025 m/s it gets through
    assert ok.ok and ok.end_time == traj.duration


def test_actuator_limits_take_inf_as_no_limit():
    assert offroad.ActuatorLimits(delta_max=math.inf, gamma_max=math.inf, accel=(-math.inf, math.inf)) == \
        offroad.ActuatorLimits()
    assert offroad.ActuatorLimits(accel=(-2.0, math.inf)).accel == (-2.0, math.inf)
    a = offroad.simulate(paper_trajectory(), HILL, limits=offroad.ActuatorLimits(gamma_max=math.inf))
    b = offroad.simulate(paper_trajectory(), HILL)
    np.testing.assert_array_equal(a.state, b.state)


# --- min_speed: the start, the planned stop and what a fall is blamed on --------------------------------

SLOW_CORNER = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)]  # rho 0.01 m at 0.5 rad/s: 0.005 m/s in the turn
FLAT = offroad.Surface.plane(0.0, 0.0, 0.0)


def slow_corner():
    return offroad.plan_local_path(SLOW_CORNER, offroad.TPSMConfig(rho=0.01, psi_dot_max=0.5))


def test_a_start_at_min_speed_is_refused_and_just_above_it_the_fall_is_found_at_once():
    traj = slow_corner()
    (st,) = traj.slow_stretches(0.05)
    ts = st["t0"] - 0.001  # the plan brakes through 0.052 m/s here
    x = float(traj.sample([ts]).position[0, 0])
    # CVODE would not see a fall from exactly min_speed (a root already 0 at the start is inactive):
    # the run went through the 0.005 m/s corner and said ok
    with pytest.raises(ValueError, match=r"SimulationOptions.initial_state.v = 0.05: expected > min_speed = 0.05 m/s"):
        offroad.simulate(traj, FLAT, initial_state=(x, 0.0, 0.0, 0.05, 0.0), t_start=ts, output_dt=5.0)
    r = offroad.simulate(traj, FLAT, initial_state=(x, 0.0, 0.0, 0.05 * (1 + 1e-12), 0.0), t_start=ts, output_dt=5.0)
    assert not r.ok and not r.stopped
    assert r.end_time - ts < 1e-6 and r.t[-1] == r.end_time and len(r.t) == 2  # not at the output 5 s later
    assert r.state[-1, 3] == pytest.approx(0.05, rel=1e-9)
    assert "'turn' cap" in r.message and "waypoint 1" in r.message
    # matched to a plan that holds exactly min_speed: refused too, naming both
    crawl = offroad.plan_local_path(PAPER, offroad.TPSMConfig(v0=0.05))
    with pytest.raises(ValueError, match=r"speed at t_start = 0 s is 0.05 m/s, at min_speed 0.05 m/s"):
        offroad.simulate(crawl, FLAT)


@pytest.mark.parametrize("v_end", [0.05, 0.0500000001, 0.051, 0.09])
@pytest.mark.parametrize("output_dt", [0.01, 5.0])
def test_braking_to_a_v_end_just_above_min_speed_with_sampled_control_is_the_planned_stop(v_end, output_dt):
    # The held inputs lag: the car falls to min_speed about a millisecond before the end. That is the
    # planned stop for any v_end up to 2 min_speed, the lag tolerance of the current speed's test too.
    traj = offroad.plan_local_path(SLOW_CORNER, offroad.TPSMConfig(v_end=v_end))
    r = offroad.simulate(traj, FLAT, control_rate=20.0, output_dt=output_dt)
    assert r.ok, r.message
    assert traj.duration - r.end_time < 0.01 and r.completed_fraction == pytest.approx(1.0, abs=1e-4)
    if r.stopped:
        assert "brought the car to rest" in r.message and r.state[-1, 3] == pytest.approx(0.05, rel=1e-6)
    else:
        assert r.end_time == traj.duration


def test_a_fall_where_the_trajectory_is_fast_is_the_car_not_following():
    traj = slow_corner()
    (st,) = traj.slow_stretches(0.05)
    ts = st["t0"] - 0.475  # the plan brakes through 1 m/s here, 0.475 s before the slow stretch
    smp = traj.sample([ts])
    assert smp.speed[0] == pytest.approx(1.0)
    # 1 m ahead of r_d at 0.06 m/s: the controller brakes hard and v falls to min_speed at once
    r = offroad.simulate(traj, FLAT, initial_state=(float(smp.position[0, 0]) + 1.0, 0.0, 0.0, 0.06, 0.0),
                         t_start=ts, output_dt=5.0)
    assert not r.ok and r.end_time - ts < 0.01
    assert "the car could not follow it" in r.message and "'turn' cap" not in r.message
    # braking into the corner with the plan, the same fall is the corner's
    going = offroad.simulate(traj, FLAT, output_dt=5.0)
    assert not going.ok and "'turn' cap" in going.message


def test_sample_limits_are_the_cores_naming_the_setting(monkeypatch):
    monkeypatch.setattr(offroad.limits, "max_samples", 100)
    with pytest.raises(ValueError, match=r"output_dt 0.01 s gives 933 outputs .*above max_samples 100 "
                                         r"\(Python: offroad.limits.max_samples\)"):
        offroad.simulate(paper_trajectory(), HILL)
    with pytest.raises(ValueError, match=r"control_rate 20 Hz gives 187 control samples .*above max_samples 100"):
        offroad.simulate(paper_trajectory(), HILL, output_dt=1.0, control_rate=20.0)
    with pytest.raises(ValueError, match=r"SimulationOptions.t_end = 0.5: expected a time > t_start"):  # a bad time first
        offroad.simulate(paper_trajectory(), HILL, t_start=1.0, t_end=0.5, output_dt=1e-9)
    assert offroad.simulate(paper_trajectory(), HILL, output_dt=0.1).ok
