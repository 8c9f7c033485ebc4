"""Path slices, re-timed trajectories and the caller's speed limits."""
from __future__ import annotations

import math

import numpy as np
import pytest

import offroad
from offroad import OffroadError

FLAT = offroad.Surface.plane(0.0, 0.0, 0.0)
WAYPOINTS = [(0.0, 0.0), (20.0, 0.0), (30.0, 12.0), (34.0, 4.0), (50.0, 10.0)]


def test_slice_has_the_same_geometry_on_lines_mid_arc_and_at_joints():
    tr = offroad.plan_local_path(WAYPOINTS)
    path = tr._core.path
    bp = path.breakpoints
    arc = tr.pieces[1]
    assert arc["kind"] == "arc"
    mid = arc["s0"] + 0.4 * arc["length"]
    for s0, s1 in [(3.0, 11.0), (5.0, mid), (mid, bp[3] + 1.0), (bp[0], bp[2]), (0.0, tr.length)]:
        cut = path.slice(s0, s1)
        assert cut.length == pytest.approx(s1 - s0, rel=1e-14)
        s = np.linspace(s0, s1, 1001)
        p0, t0, k0, h0 = path.evaluate(s)
        p1, t1, k1, h1 = cut.evaluate(s - s0)
        assert np.abs(p0 - p1).max() < 1e-12
        assert np.abs(np.remainder(h0 - h1 + math.pi, 2 * math.pi) - math.pi).max() < 1e-12
        assert np.abs(k0[:-1] - k1[:-1]).max() < 1e-12  # at the end a joint gives the later piece's curvature
        assert len(cut.waypoints) == len(cut.corner_radii) + 2
        np.testing.assert_allclose(cut.waypoints[0], p0[0], atol=1e-12)
        np.testing.assert_allclose(cut.waypoints[-1], p0[-1], atol=1e-12)
    with pytest.raises(ValueError, match="slice"):
        path.slice(5.0, 5.0)


def test_retimed_starts_at_the_cars_speed_and_keeps_the_geometry():
    cfg = offroad.TPSMConfig(v0=2.0, v_end=0.0)
    tr = offroad.plan_local_path(WAYPOINTS, cfg)
    r = offroad.simulate(tr, FLAT, t_end=4.0)
    car = r.state[-1]
    s_now = float(r.s_end)
    new = tr.retimed(s_now, v_start=float(car[3]))
    assert new.length == pytest.approx(tr.length - s_now, rel=1e-12)
    assert new.tpsm_trace[0]["v0"] == pytest.approx(car[3])
    assert new.config.v_end == 0.0 and new.config.v_start == pytest.approx(car[3])  # v_end from the config
    assert new.tpsm_trace[-1]["v1"] == pytest.approx(0.0, abs=1e-9)
    s = np.linspace(0.0, new.length, 301)
    np.testing.assert_allclose(new.evaluate(s)[0], tr.evaluate(s + s_now)[0], atol=1e-12)
    # the car, continued on the retimed trajectory from its own state, drives it to its planned stop
    rest = offroad.simulate(new, FLAT, initial_state=car)
    assert rest.ok and rest.stopped, rest.message
    assert rest.max_error < 1e-3
    free = tr.retimed(2.0, 30.0, v_end=None)
    assert free.config.v_end is None and free.length == pytest.approx(28.0)
    stop = tr.retimed(0.0, 10.0, v_end=0.0)
    assert stop.tpsm_trace[-1]["v1"] == pytest.approx(0.0, abs=1e-9)
    for bad in (dict(s0=-1.0), dict(s0=5.0, s1=5.0), dict(s1=tr.length + 1)):
        with pytest.raises(OffroadError, match="retimed"):
            tr.retimed(**bad)
    with pytest.raises(OffroadError, match="v_end"):
        tr.retimed(v_end="free")
    with pytest.raises(OffroadError, match="v_start"):
        tr.retimed(v_start=-1.0)


def test_speed_limit_closed_form_braking():
    cfg = offroad.TPSMConfig(v0=2.0, decel_max=2.0)
    tr = offroad.plan_local_path([(0.0, 0.0), (60.0, 0.0)], cfg, speed_limits=[(20.0, 25.0, 0.5)])
    assert tr.speed_limits == [(20.0, 25.0, 0.5)]
    assert (20.0, 25.0, 0.5, "known space") in tr.speed_caps
    assert any(p["cap"] == "known space" and p["output"] == "DEC" for p in tr.tpsm_trace)
    assert any(p["cap"] == "known space" and p["output"] == "CV" for p in tr.tpsm_trace)
    t = np.linspace(0.0, tr.duration, 20001)
    smp = tr.sample(t)
    inside = (smp.s >= 20.0) & (smp.s <= 25.0)
    assert inside.any() and smp.speed[inside].max() <= 0.5 + 1e-12
    s_brake = 20.0 - (2.0 ** 2 - 0.5 ** 2) / (2 * 2.0)
    braking = (smp.s >= s_brake) & (smp.s <= 20.0)
    np.testing.assert_allclose(smp.speed[braking], np.sqrt(0.5 ** 2 + 2 * 2.0 * (20.0 - smp.s[braking])), rtol=1e-9)


def test_speed_limits_validated_sorted_and_carried_by_retimed():
    line = [(0.0, 0.0), (40.0, 0.0)]
    tr = offroad.plan_local_path(line, speed_limits=[(30.0, 35.0, 1.0), (10.0, 15.0, 0.7)])
    assert tr.speed_limits == [(10.0, 15.0, 0.7), (30.0, 35.0, 1.0)]
    part = tr.retimed(12.0, 32.0)
    assert part.speed_limits == [(0.0, 3.0, 0.7), (18.0, 20.0, 1.0)]
    assert part.tpsm_trace[0]["v0"] == pytest.approx(0.7)
    assert tr.retimed(12.0, 32.0, speed_limits=[]).speed_limits == []
    again = tr.retimed(5.0, speed_limits=[(20.0, 22.0, 0.3)])  # in this trajectory's arc length
    assert again.speed_limits == [(15.0, 17.0, 0.3)]
    for bad, msg in [([(5.0, 5.0, 1.0)], "s0 < s1"), ([(0.0, 5.0, -1.0)], r"speed_limits\[0\] = \(0, 5, -1\): expected \(s0, s1, v\) with a speed v >= 0"),
                     ([(0.0, math.inf, 1.0)], "finite"), ([(0.0, 5.0)], r"\(s0, s1, v\)"), ("fast", "list"),
                     ([(20.0, 25.0, 0.0)], "a limit of 0 m/s is a stop"), ([(0.0, 5.0, True)], "v")]:
        with pytest.raises(OffroadError, match=msg):
            offroad.plan_local_path(line, speed_limits=bad)
