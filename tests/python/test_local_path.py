"""The local path planner: fillets, the TPSM table, trajectories and their derivatives."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import RegularGridInterpolator

import offroad
from offroad import TPSMConfig, plan_local_path

PAPER = [(885.0, 418.5), (892.5, 411.0), (885.0, 403.5)]
MINNESOTA = Path(offroad.__file__).parent / "data" / "minnesota_lidar_1m.tif"


# --- the paper's example ---------------------------------------------------------------------

@pytest.mark.parametrize("rho, printed", [(6.0, [4.6066, 14.0314, 18.6380]), (4.0, [6.6066, 12.8898, 19.4964])])
def test_paper_example_breakpoints(rho, printed):
    t = plan_local_path(PAPER, TPSMConfig(v0=2.0, psi_dot_max=1.0, rho=rho))
    np.testing.assert_allclose(t.breakpoints_s, printed, atol=5e-5)  # the paper prints 4 decimals
    leg = math.hypot(7.5, 7.5)
    np.testing.assert_allclose(t.breakpoints_s, [leg - rho, leg - rho + rho * math.pi / 2, 2 * (leg - rho) + rho * math.pi / 2],
                               rtol=1e-14)
    assert t.corner_radii.tolist() == [rho]


@pytest.mark.parametrize("rho", [6.0, 4.0])
def test_paper_example_is_cv_throughout_at_v0(rho):
    t = plan_local_path(PAPER, TPSMConfig(v0=2.0, psi_dot_max=1.0, rho=rho))
    assert [p["output"] for p in t.tpsm_trace] == ["CV"]
    phase = t.tpsm_trace[0]
    assert phase["rule"] == 5 and phase["propositions"]["p4"] and phase["propositions"]["p3"]
    smp = t.sample(np.linspace(0, t.duration, 101))
    np.testing.assert_allclose(smp.speed, 2.0, rtol=1e-14)
    assert t.duration == pytest.approx(t.length / 2.0, rel=1e-14)


# --- geometry ------------------------------------------------------------------------------------

def zigzag():
    return np.array([(0, 0), (12, 0), (16, 9), (5, 14), (-4, 6), (-10, 12)], float)


def test_tangent_continuity_and_curvature_per_piece():
    t = plan_local_path(zigzag(), TPSMConfig(rho=3.0))
    for b in t.breakpoints_s[:-1]:
        (p0, p1), (t0, t1), _ = t.evaluate([b - 1e-9, b + 1e-9])
        assert np.linalg.norm(p0 - p1) < 1e-8 and np.linalg.norm(t0 - t1) < 1e-8
    for piece in t.pieces:
        s = piece["s0"] + np.linspace(0.05, 0.95, 9) * piece["length"]
        _, tan, kappa = t.evaluate(s)
        np.testing.assert_allclose(np.linalg.norm(tan, axis=1), 1.0, rtol=1e-14)
        if piece["kind"] == "line":
            assert (kappa == 0).all()
        else:
            np.testing.assert_allclose(np.abs(kappa), 1 / piece["radius"], rtol=1e-14)
            # curvature from the positions themselves (finite differences of the tangent angle)
            pos, _, _ = t.evaluate(s + 1e-4)
            pos_m, _, _ = t.evaluate(s - 1e-4)
            pos_0, _, _ = t.evaluate(s)
            d1, d2 = (pos - pos_m) / 2e-4, (pos - 2 * pos_0 + pos_m) / 1e-8
            k_fd = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.linalg.norm(d1, axis=1) ** 3
            np.testing.assert_allclose(k_fd, kappa, rtol=1e-3)
    # the path starts and ends at the first and last waypoints
    (a, b), _, _ = t.evaluate([0, t.length])
    np.testing.assert_allclose(a, zigzag()[0], atol=1e-12)
    np.testing.assert_allclose(b, zigzag()[-1], atol=1e-9)


def test_close_corners_get_a_lower_radius():
    w = [(0, 0), (10, 0), (10, 2), (20, 2)]  # two right angles 2 m apart
    t = plan_local_path(w, TPSMConfig(rho=5.0))
    np.testing.assert_allclose(t.corner_radii, [1.0, 1.0])
    far = plan_local_path([(0, 0), (10, 0), (10, 20), (20, 20)], TPSMConfig(rho=5.0))
    np.testing.assert_allclose(far.corner_radii, [5.0, 5.0])
    # and the lower radius lowers the speed there: psi_dot_max * r
    cfg = TPSMConfig(rho=5.0, v0=3.0, psi_dot_max=1.0)
    slow = plan_local_path(w, cfg)
    arcs = [p for p in slow.pieces if p["kind"] == "arc"]
    for arc in arcs:
        smp = slow.sample(slow.time_at(arc["s0"] + 0.5 * arc["length"]))
        assert smp.speed[0] <= 1.0 * arc["radius"] * (1 + 1e-12)


def test_arcs_are_kept_out_of_obstacles():
    z = np.zeros((30, 30))
    blocked = np.zeros((30, 30), bool)
    blocked[8:11, 18:21] = True  # inside the corner of an L-shaped path
    terrain = offroad.Terrain(z, 1.0, obstacles=blocked)
    # north from (25, 25) to (5, 25), then west to (5, 5): the blocked cells sit inside the corner
    w = np.column_stack(terrain.metric_xy_of(np.array([25, 5, 5]), np.array([25, 25, 5])))
    free_path = plan_local_path(w, TPSMConfig(rho=12.0))
    kept = plan_local_path(w, TPSMConfig(rho=12.0), terrain)
    assert kept.corner_radii[0] < free_path.corner_radii[0] == 12.0
    s = np.linspace(0, kept.length, 4000)
    pos, _, _ = kept.evaluate(s)
    col = np.floor(pos[:, 0] / 1.0 + 0.5).astype(int)
    row = 29 - np.floor(pos[:, 1] / 1.0 + 0.5).astype(int)
    assert not blocked[row, col].any()
    pos_f, _, _ = free_path.evaluate(s)
    col_f = np.floor(pos_f[:, 0] + 0.5).astype(int)
    row_f = 29 - np.floor(pos_f[:, 1] + 0.5).astype(int)
    assert blocked[row_f, col_f].any()  # the big fillet would have crossed them


# --- the trajectory ------------------------------------------------------------------------------

def test_derivatives_match_finite_differences():
    cfg = TPSMConfig(v0=3.0, rho=4.0, psi_dot_max=0.5, v_start=0.0, v_end=0.0, accel_max=0.8, decel_max=1.5)
    t = plan_local_path(zigzag(), cfg)
    h = 1e-5
    times = np.linspace(0.01, t.duration - 0.01, 2000)
    near = np.min(np.abs(times[:, None] - t.breakpoints_t[None, :]), axis=1) < 3 * h
    times = times[~near]
    c, p, m = t.sample(times), t.sample(times + h), t.sample(times - h)
    np.testing.assert_allclose((p.position - m.position) / (2 * h), c.velocity, atol=1e-6)
    np.testing.assert_allclose((p.velocity - m.velocity) / (2 * h), c.acceleration, atol=1e-5)
    np.testing.assert_allclose((p.s - m.s) / (2 * h), c.speed, atol=1e-6)
    # the tangential acceleration is constant between breakpoints
    assert len(t.breakpoints_t) > 5
    for a, b in zip(np.concatenate([[0], t.breakpoints_t[:-1]]), t.breakpoints_t):
        tt = np.linspace(a + 1e-6, b - 1e-6, 7)
        acc = t.sample(tt).tangential_acceleration
        assert np.ptp(acc) == 0.0


@settings(max_examples=25, deadline=None)
@given(v0=st.floats(0.5, 8.0), psi=st.floats(0.1, 2.0), a=st.floats(0.2, 3.0), b=st.floats(0.2, 3.0),
       rho=st.floats(0.5, 8.0), lat=st.one_of(st.none(), st.floats(0.3, 3.0)), stop=st.booleans())
def test_speed_never_above_the_limits(v0, psi, a, b, rho, lat, stop):
    cfg = TPSMConfig(v0=v0, psi_dot_max=psi, accel_max=a, decel_max=b, rho=rho, lateral_accel_max=lat,
                     v_start=0.0, v_end=0.0 if stop else None)
    t = plan_local_path(zigzag(), cfg)
    times = np.linspace(0, t.duration, 3000)
    smp = t.sample(times)
    _, _, kappa = t.evaluate(smp.s)
    k = np.abs(kappa)
    eps = 1e-9 * (1 + v0)
    assert (smp.speed <= v0 + eps).all()
    assert (smp.speed * k <= psi + eps).all()
    if lat is not None:
        assert (smp.speed**2 * k <= lat * (1 + 1e-9)).all()
    acc = smp.tangential_acceleration
    assert (acc <= a + 1e-12).all() and (acc >= -b - 1e-12).all()
    assert set(np.unique(acc)) <= {a, 0.0, -b}
    if stop:
        assert smp.speed[-1] == pytest.approx(0.0, abs=1e-6)
    # the phases chain: continuous speed, times and arc lengths
    trace = t.tpsm_trace
    for p, q in zip(trace, trace[1:]):
        assert p["s1"] == pytest.approx(q["s0"], abs=1e-9) and p["t1"] == pytest.approx(q["t0"], abs=1e-9)
        assert p["v1"] == pytest.approx(q["v0"], abs=1e-9)


# --- the TPSM table ------------------------------------------------------------------------------

def crest(x, y):
    """z = 20 - 0.05 (x - 50)^2: a crest across the x axis at x = 50."""
    return -0.1 * (x - 50.0), 0.0, -0.1, 0.0, 0.0


def test_each_rule_of_the_table_is_covered():
    seen = {}
    sharp = plan_local_path([(0, 0), (40, 0), (40, 40)], TPSMConfig(v0=4.0, psi_dot_max=0.5, rho=6.0,
                                                                       v_start=0.0, v_end=0.0))
    hill = plan_local_path([(0, 0), (100, 0)], TPSMConfig(v0=10.0, accel_max=2.0, decel_max=3.0), surface=crest)
    for t in (sharp, hill):
        for p in t.tpsm_trace:
            seen.setdefault(p["rule"], p)
    assert sorted(seen) == [1, 2, 3, 4, 5]
    expect = {1: ("DEC", "normal_force"), 2: ("DEC", "turn"), 3: ("DEC", "end"), 4: ("ACC", "nominal")}
    for rule, (out, cap) in expect.items():
        assert (seen[rule]["output"], seen[rule]["cap"]) == (out, cap)
    assert seen[5]["output"] == "CV"
    assert not seen[1]["propositions"]["p0"]
    assert not seen[2]["propositions"]["p4"] and not seen[2]["propositions"]["p1"]
    assert seen[4]["propositions"]["p2"]
    assert all(p["propositions"]["p0"] for p in sharp.tpsm_trace)
    # on the sharp turn: brake to psi_dot_max * rho = 3 m/s before the arc, hold it on the arc
    arc = [p for p in sharp.pieces if p["kind"] == "arc"][0]
    on_arc = [p for p in sharp.tpsm_trace if p["s0"] >= arc["s0"] - 1e-9 and p["s1"] <= arc["s0"] + arc["length"] + 1e-9]
    assert [p["output"] for p in on_arc] == ["CV"] and on_arc[0]["v0"] == pytest.approx(3.0)
    assert on_arc[0]["cap"] == "turn" and not on_arc[0]["propositions"]["p4"]


def test_normal_force_check_slows_the_car_on_a_crest():
    cfg = TPSMConfig(v0=10.0, accel_max=2.0, decel_max=3.0, mass=1200.0, normal_force_margin=0.1)
    flat = plan_local_path([(0, 0), (100, 0)], cfg)
    hill = plan_local_path([(0, 0), (100, 0)], cfg, surface=crest)
    assert [p["output"] for p in flat.tpsm_trace] == ["CV"]
    mg = 1200.0 * 9.80665
    assert flat.normal_force(50.0, 10.0) == pytest.approx(mg)
    # at v0 over the crest: F_N = m (g - 0.1 v^2) / 1 < 0
    assert hill.normal_force(50.0, 10.0) == pytest.approx(1200.0 * (9.80665 - 0.1 * 100.0))
    assert hill.normal_force(50.0, 10.0) < 0
    smp = hill.sample(np.linspace(0, hill.duration, 4000))
    fn = np.array([hill.normal_force(s, v) for s, v in zip(smp.s, smp.speed)])
    assert fn.min() >= 0.1 * mg * (1 - 1e-9)
    v_crest = hill.sample(hill.time_at(50.0)).speed[0]
    n = 1.0  # grad f = 0 at the top
    assert v_crest <= math.sqrt(9.80665 * (1 - 0.1 * n) / 0.1) + 1e-9
    assert hill.duration > flat.duration


def test_start_too_fast_or_ground_too_steep_is_an_error():
    with pytest.raises(ValueError, match="v_start 5 m/s is above"):
        plan_local_path([(0, 0), (1, 0), (1, 1)], TPSMConfig(v0=5.0, v_start=5.0, psi_dot_max=0.1, rho=0.5))
    # v_start unset: v0 = 5 m/s is above what the corner allows, so the profile starts at the lower
    # limit, the speed from which it brakes at decel_max onto the corner's psi_dot_max * r
    t = plan_local_path([(0, 0), (1, 0), (1, 1)], TPSMConfig(v0=5.0, psi_dot_max=0.1, rho=0.5))
    line, r = t.pieces[0]["length"], t.corner_radii[0]
    assert t.tpsm_trace[0]["v0"] == pytest.approx(math.sqrt((0.1 * r) ** 2 + 2 * 2.0 * line), rel=1e-12)
    assert t.tpsm_trace[0]["output"] == "DEC"
    assert t.sample([t.time_at(line)]).speed[0] == pytest.approx(0.1 * r, rel=1e-9)
    cliff = lambda x, y: (12.0, 0.0, 0.0, 0.0, 0.0)  # noqa: E731 - |grad z| = 12: F_N < 0.1 m g at any speed
    with pytest.raises(ValueError, match="normal force cannot stay above"):
        plan_local_path([(0, 0), (10, 0)], TPSMConfig(), surface=cliff)


# --- bad input and configuration -----------------------------------------------------------------

@pytest.mark.parametrize("waypoints, pattern", [
    ([(0, 0)], "at least two"),
    ([(0, 0), (0, 0), (1, 1)], r"waypoints 0 and 1 are the same point \(0, 0\)"),
    ([(0, 0), (float("nan"), 1)], r"waypoint 1 \(nan, 1.0\) is not finite"),
    ([(0, 0), (1, 0), (0, 0)], "reverses at waypoint 1"),
    ([0, 1, 2], r"\(N, 2\) array"),
])
def test_bad_waypoints(waypoints, pattern):
    with pytest.raises(ValueError, match=pattern):
        plan_local_path(waypoints, TPSMConfig())


@pytest.mark.parametrize("kw, pattern", [
    # 0, inf, -inf and NaN of every field: test_parameters.py
    (dict(rho=-2.0), r"TPSMConfig.rho = -2: expected a finite radius > 0 m"),
    (dict(accel_max=-1.0), "TPSMConfig.accel_max = -1: expected a finite acceleration > 0"),
    (dict(v_end=-1.0), "TPSMConfig.v_end = -1: expected a speed >= 0 m/s"),
    (dict(normal_force_margin=1.0), r"TPSMConfig.normal_force_margin = 1: expected in \[0, 1\)"),
    (dict(mass="heavy"), "TPSMConfig.mass = 'heavy': expected a real number"),
])
def test_bad_config(kw, pattern):
    with pytest.raises(ValueError, match=pattern):
        TPSMConfig(**kw)


def test_config_from_toml(tmp_path):
    f = tmp_path / "car.toml"
    f.write_text('[tpsm]\nv0 = 3.5\nrho = 4\npsi_dot_max = 0.8\nlateral_accel_max = 2.0\nmass = 900\n')
    cfg = TPSMConfig.from_toml(f)
    assert cfg == TPSMConfig(v0=3.5, rho=4.0, psi_dot_max=0.8, lateral_accel_max=2.0, mass=900.0)
    assert TPSMConfig(**cfg.to_dict()) == cfg
    (tmp_path / "bad.toml").write_text("[tpsm]\nv0 = 3\nspeed = 4\n")
    with pytest.raises(ValueError, match=r"bad\.toml: unknown TPSM setting\(s\) speed"):
        TPSMConfig.from_toml(tmp_path / "bad.toml")
    (tmp_path / "neg.toml").write_text("[tpsm]\nrho = -1\n")
    with pytest.raises(ValueError, match=r"neg\.toml: TPSMConfig\.rho = -1: expected a finite radius > 0 m"):
        TPSMConfig.from_toml(tmp_path / "neg.toml")
    (tmp_path / "none.toml").write_text("[car]\nv0 = 1\n")
    with pytest.raises(ValueError, match=r"no \[tpsm\] table"):
        TPSMConfig.from_toml(tmp_path / "none.toml")
    assert TPSMConfig.from_toml(tmp_path / "none.toml", table="car").v0 == 1.0


# --- from a planned route ------------------------------------------------------------------------

def independent_segment_ok(terrain, a, b, limit):
    """Cells under the segment by dense sampling (plus corner neighbours), slope by scipy's bilinear."""
    rows, cols = terrain.shape
    (r0, c0), (r1, c1) = a, b
    n = int(max(abs(r1 - r0), abs(c1 - c0)) * 200) + 2
    f = np.linspace(0, 1, n)
    rr, cc = r0 + f * (r1 - r0), c0 + f * (c1 - c0)
    cells = set(zip(np.floor(rr + 0.5).astype(int), np.floor(cc + 0.5).astype(int)))
    if any(terrain.obstacles[r, c] for r, c in cells):
        return False
    interp = RegularGridInterpolator((np.arange(rows), np.arange(cols)), terrain.elevation)
    m = max(1, math.ceil(math.hypot(r1 - r0, c1 - c0) - 1e-12))
    g = np.linspace(0, 1, m + 1)
    z = interp(np.column_stack([r0 + g * (r1 - r0), c0 + g * (c1 - c0)]))
    step = math.hypot((r1 - r0) * terrain.cell_size[1], (c1 - c0) * terrain.cell_size[0]) / m
    return bool((np.abs(np.diff(z)) <= limit * step + 1e-12).all())


def test_route_shortcuts_are_feasible_on_the_real_dem():
    terrain = offroad.load_terrain(MINNESOTA)
    limit = offroad.DRY_SLOPE_LIMIT
    sol = offroad.solve_grid(terrain, (200, 200), slope_limit=limit)
    route = sol.route((40, 330))
    assert route.reachable
    merged = offroad.route_waypoints(route, terrain, shortcut=False)
    cut = offroad.route_waypoints(route, terrain, slope_limit=limit)
    assert 2 <= len(cut) < len(merged) < route.cell_count
    # back to cells and check each new segment independently
    rows = terrain.shape[0]
    cells = np.column_stack([rows - 1 - np.rint(cut[:, 1]).astype(int), np.rint(cut[:, 0]).astype(int)])
    route_cells = {tuple(c) for c in route.cells.tolist()}
    assert all(tuple(c) in route_cells for c in cells.tolist())
    for a, b in zip(cells[:-1], cells[1:]):
        if max(abs(a - b)) > 1:
            assert independent_segment_ok(terrain, tuple(a), tuple(b), limit)
    traj = offroad.trajectory_from_route(route, terrain, TPSMConfig(v0=3.0, rho=4.0), slope_limit=limit)
    assert traj.length < route.length_m + 1e-9  # shortcuts and fillets only shorten
    assert traj.length > 0.8 * math.dist(cut[0], cut[-1])


def test_shortcuts_refuse_obstacles_and_steep_stretches():
    z = np.zeros((20, 20))
    z[:, 12:] = np.arange(8)[None, :] * 0.5  # a ramp of 0.5 per cell east of column 12
    blocked = np.zeros((20, 20), bool)
    blocked[5:15, 6] = True
    terrain = offroad.Terrain(z, 1.0, obstacles=blocked)
    sol = offroad.solve_grid(terrain, (10, 19), slope_limit=math.inf)
    route = sol.route((10, 0))
    for limit in (0.1, math.inf):
        cut = offroad.route_waypoints(route, terrain, slope_limit=limit)
        cells = np.column_stack([19 - np.rint(cut[:, 1]).astype(int), np.rint(cut[:, 0]).astype(int)])
        long = [(a, b) for a, b in zip(cells[:-1], cells[1:]) if max(abs(a - b)) > 1]
        assert long, f"limit {limit}: no shortcut longer than one cell to check"
        for a, b in long:
            assert independent_segment_ok(terrain, tuple(a), tuple(b), limit)
    with pytest.raises(ValueError, match="needs slope_limit"):
        offroad.route_waypoints(route, terrain)


def test_plots_draw_the_path_and_the_profile(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from offroad.output.plots import plot_local_path, plot_speed_profile, save_figure

    t = plan_local_path(PAPER, TPSMConfig(rho=6.0))
    fig, (a, b) = plt.subplots(1, 2)
    plot_local_path(t, a)
    plot_speed_profile(plan_local_path(zigzag(), TPSMConfig(v0=3.0, rho=3.0, psi_dot_max=0.5, v_start=0.0)), b)
    labels = {line.get_label() for line in a.get_lines()}
    assert {"straight segment", "fillet arc", "breakpoints", "waypoints"} <= labels
    assert {"ACC", "CV", "DEC"} & {line.get_label() for line in b.get_lines()} == {"ACC", "CV", "DEC"}
    out = tmp_path / "lpp.png"
    save_figure(fig, out)
    assert out.stat().st_size > 10_000 and not list(tmp_path.glob("*.tmp*"))
    plt.close(fig)


def test_readme_lpp_examples_run(monkeypatch):
    root = Path(__file__).resolve().parents[2]
    text = root.joinpath("README.md").read_text()
    start = text.index("## Local path planning")
    end = text.index("## Vehicle on 3-D terrain")
    blocks = [b.split("```", 1)[0] for b in text[start:end].split("```python")[1:]]
    assert len(blocks) == 2
    monkeypatch.chdir(root)
    ns: dict = {}
    for b in blocks:
        exec(compile(b, "README.md", "exec"), ns)
    np.testing.assert_allclose(ns["traj"].breakpoints_s[-1], ns["traj"].length)
    assert ns["route"].reachable and ns["traj"].length < ns["route"].length_m


def test_normal_force_refuses_a_speed_whose_square_overflows():
    crest = offroad.Surface.quadric(z0=0.0, a=-0.005, b=-0.005)
    for surface in (None, crest):
        t = plan_local_path(PAPER, TPSMConfig(), surface=surface)
        with pytest.raises(ValueError, match=r"v must be a finite speed whose square is finite .*got 1e\+160"):
            t.normal_force(1.0, 1e160)  # was NaN on a surface: 1e320 (inf) times a curvature
        with pytest.raises(ValueError, match="s must be a finite arc length"):
            t.normal_force(math.inf, 1.0)
        assert math.isfinite(t.normal_force(1.0, 1e150))
    # the oracle: m (g + v^2 t'Ht) / sqrt(1 + |grad z|^2) at the start, heading (1, -1) / sqrt 2
    t = plan_local_path(PAPER, TPSMConfig(), surface=crest)
    x, y = PAPER[0]
    fx, fy = -0.01 * x, -0.01 * y
    tx, ty = 1 / math.sqrt(2), -1 / math.sqrt(2)
    k = -0.01 * tx * tx - 0.01 * ty * ty
    assert t.normal_force(0.0, 3.0) == pytest.approx(1500.0 * (9.80665 + 9.0 * k) / math.sqrt(1 + fx * fx + fy * fy),
                                                     rel=1e-12)


def test_queries_and_waypoints_refuse_bools_like_the_simulation_does():
    t = plan_local_path(PAPER, TPSMConfig())
    for fn, name in ((t.sample, "t"), (t.evaluate, "s"), (t.time_at, "s")):
        with pytest.raises(ValueError, match=rf"{name} must be a number or a 1-D array .*not bools"):
            fn([True, 1.0])
    with pytest.raises(ValueError, match=r"output_times must be a number or a 1-D array .*not bools"):
        offroad.simulate(t, offroad.Surface.plane(), output_times=[True, 1.0])
    with pytest.raises(ValueError, match=r"\(N, 2\) array"):
        plan_local_path([(0.0, 0.0), (1.0, True)], TPSMConfig())
    np.testing.assert_array_equal(t.sample([0, 1.0]).t, [0.0, 1.0])  # ints are numbers


def test_a_max_samples_beyond_64_bits_plans_as_no_limit(monkeypatch):
    monkeypatch.setattr(offroad.limits, "max_samples", 2 ** 64)
    t = plan_local_path(PAPER, TPSMConfig(), surface=offroad.Surface.plane())
    assert t.corner_radii.tolist() == [6.0]
