"""Reverse driving in the closed loop (offroad.simulate(..., reverse=True))."""
from __future__ import annotations

import math

import numpy as np
import pytest

import offroad
from offroad import OffroadError

FLAT = offroad.Surface.plane(0.0, 0.0, 0.0)
L = 2.5


def wrap(a):
    return np.remainder(np.asarray(a) + math.pi, 2 * math.pi) - math.pi


def pure_arc(radius, theta, **config):
    a = radius * math.tan(theta / 2)
    w = [(0.0, 0.0), (a, 0.0), (a + a * math.cos(theta), a * math.sin(theta))]
    return offroad.plan_local_path(w, offroad.TPSMConfig(rho=radius, **config))


def test_straight_reverse_follows_the_reference_with_the_body_pointing_back():
    tr = offroad.plan_local_path([(0.0, 0.0), (0.0, 15.0)], offroad.TPSMConfig(v_start=0.5))  # travel north
    r = offroad.simulate(tr, FLAT, reverse=True)
    assert r.ok and not r.stopped and r.reverse, r.message
    assert "reversing" in r.message and "reverse" in repr(r)
    assert r.direction.dtype == np.int8 and (r.direction == -1).all() and len(r.direction) == len(r.t)
    sample = tr.sample(r.t)
    assert np.abs(r.state[:, :2] - sample.position).max() < 1e-8
    assert np.abs(wrap(r.state[:, 2] - (math.pi / 2 + math.pi))).max() < 1e-10
    np.testing.assert_allclose(r.state[:, 3], -sample.speed, rtol=1e-8, atol=1e-12)
    assert r.summary()["reverse"] is True
    fwd = offroad.simulate(tr, FLAT)
    assert not fwd.reverse and (fwd.direction == 1).all() and fwd.summary()["reverse"] is False


def test_reverse_arc_holds_the_steady_turn_steering():
    tr = pure_arc(6.0, 1.0, v0=1.5)
    kappa = tr.pieces[0]["curvature"]
    r = offroad.simulate(tr, FLAT, reverse=True, output_dt=0.05)
    assert r.ok, r.message
    # psi_dot = v sin(delta) / l = kappa |v| with v < 0: sin(delta) = -l kappa
    np.testing.assert_allclose(r.state[:, 4], -math.asin(L * kappa), rtol=1e-7)
    np.testing.assert_allclose(r.state[:, 3], -1.5, rtol=1e-9)
    assert r.max_error < 1e-8


def test_planned_stop_at_the_end_of_a_reverse_trajectory():
    tr = offroad.plan_local_path([(0.0, 0.0), (10.0, 0.0)], offroad.TPSMConfig(v_end=0.0))
    r = offroad.simulate(tr, FLAT, reverse=True)
    assert r.ok and r.stopped, r.message
    assert r.state[-1, 3] == pytest.approx(-0.05, rel=1e-6)
    assert r.end_time == pytest.approx(tr.duration - 0.025, rel=1e-6)


def test_reverse_refusals():
    tr = offroad.plan_local_path([(0.0, 0.0), (10.0, 0.0)])
    with pytest.raises(ValueError, match="SimulationOptions.initial_state.v = 1: expected < -min_speed = -0.05 m/s reversing"):
        offroad.simulate(tr, FLAT, reverse=True, initial_state=(0, 0, math.pi, 1.0, 0))
    with pytest.raises(ValueError, match="SimulationOptions.initial_state.v = -0.05: expected < -min_speed"):
        offroad.simulate(tr, FLAT, reverse=True, initial_state=(0, 0, math.pi, -0.05, 0))
    with pytest.raises(ValueError, match="give reverse = true"):
        offroad.simulate(tr, FLAT, initial_state=(0, 0, math.pi, -1.0, 0))
    with pytest.raises(OffroadError, match="reverse must be True or False"):
        offroad.simulate(tr, FLAT, reverse=1)


def test_cusp_forward_to_rest_then_reverse_from_its_last_state():
    a = offroad.plan_local_path([(0.0, 0.0), (10.0, 5.0)], offroad.TPSMConfig(v_end=0.0))
    ra = offroad.simulate(a, FLAT)
    assert ra.ok and ra.stopped, ra.message
    rest = ra.state[-1].copy()
    b = offroad.plan_local_path([tuple(rest[:2]), (2.0, 1.0)], offroad.TPSMConfig(v_start=0.1, v_end=0.0))
    start = rest.copy()
    start[3] = -2 * 0.05
    rb = offroad.simulate(b, FLAT, reverse=True, initial_state=start)
    assert rb.ok and rb.stopped, rb.message
    np.testing.assert_array_equal(rb.state[0, :3], rest[:3])  # continuous in position and heading
    assert rb.max_error < 1e-8
    assert (rb.state[:, 3] < 0).all()
    assert np.abs(wrap(rb.state[:, 2] - math.atan2(5, 10))).max() < 1e-9  # the body keeps its heading
    assert np.hypot(*(rb.state[-1, :2] - (2.0, 1.0))) < 1e-3


def test_reverse_through_a_joint_front_point_jackknifes_mirror_point_follows():
    th = math.pi / 3
    tr = offroad.plan_local_path([(0.0, 0.0), (6.0, 0.0), (6 + 6 * math.cos(th), 6 * math.sin(th))])
    assert [p["kind"] for p in tr.pieces] == ["line", "arc", "line"]
    front = offroad.simulate(tr, FLAT, reverse=True, reverse_point="front")
    assert np.abs(front.state[:, 4]).max() > 2.5  # the body swung round (the front axle still on r_d)
    mirror = offroad.simulate(tr, FLAT, reverse=True)  # 'mirror' is the default
    assert mirror.ok and mirror.max_error < 1e-6, mirror.message
    assert np.abs(mirror.state[:, 4]).max() < 0.6
    assert mirror.summary()["reverse_point"] == "mirror"
    with pytest.raises(OffroadError, match="reverse_point must be 'mirror' or 'front'"):
        offroad.simulate(tr, FLAT, reverse=True, reverse_point="rear")


def test_mirror_point_heading_error_decays_front_point_grows():
    tr = offroad.plan_local_path([(0.0, 0.0), (12.0, 0.0)])
    start = (0.0, 0.0, math.pi + 0.05, -2.0, 0.0)
    grow = offroad.simulate(tr, FLAT, reverse=True, reverse_point="front", initial_state=start)
    decay = offroad.simulate(tr, FLAT, reverse=True, initial_state=start)
    assert grow.ok and decay.ok
    assert abs(wrap(grow.state[-1, 2] - math.pi)) > 1.0
    assert abs(wrap(decay.state[-1, 2] - math.pi)) < 0.002
    assert decay.max_error < 0.25 and decay.error[-1] < 0.01
