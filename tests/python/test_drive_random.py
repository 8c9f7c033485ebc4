"""Drives on seeded random scenes nobody tuned for: discs and logs anywhere, random start and goal columns.

Beyond the named suite: for each seed, with and without occlusion, the car reaches the goal exactly when a
full-knowledge route exists (else it stops saying the goal is sealed off), and never collides with a true
obstacle. Also at a higher speed with a wider turning radius, a shorter sensor and a 120 degree field of view.
"""
from __future__ import annotations

import numpy as np
import pytest

from offroad import DRY_SLOPE_LIMIT, TPSMConfig
from offroad.replanning import Scenario, disc_mask, line_mask
from offroad.replanning.scenarios import reachable_with_full_knowledge, synthetic_terrain

TERRAIN = synthetic_terrain()


def scene(seed, **kw):
    shape = TERRAIN.shape
    rng = np.random.default_rng(seed)
    hidden = np.zeros(shape, bool)
    for _ in range(rng.integers(10, 40)):
        if rng.random() < 0.5:
            hidden |= disc_mask(shape, tuple(rng.integers(15, 70, 2)), rng.uniform(0.8, 3.0))
        else:
            a = rng.integers(15, 70, 2)
            b = a + rng.integers(-12, 13, 2)
            hidden |= line_mask(shape, tuple(a), tuple(b), width=int(rng.integers(1, 3)))
    start, goal = (74, int(rng.integers(10, 70))), (8, int(rng.integers(10, 70)))
    hidden[max(0, start[0] - 2):start[0] + 3, max(0, start[1] - 2):start[1] + 3] = False
    hidden[max(0, goal[0] - 1):goal[0] + 2, max(0, goal[1] - 1):goal[1] + 2] = False
    args = dict(terrain=TERRAIN, start=start, goal=goal, true_obstacles=hidden, sensor_range=8.0,
                slope_limit=DRY_SLOPE_LIMIT, config=TPSMConfig(v0=2.0, rho=3.0))
    args.update(kw)
    return Scenario(**args)


def check(sc, occlusion):
    r = sc.drive(occlusion=occlusion)
    if reachable_with_full_knowledge(sc):
        assert r.reached, r.reason
    else:
        assert not r.reached and r.stopped and "sealed off" in r.reason, r.reason
    assert r.collisions == [] and r.violations == []


@pytest.mark.parametrize("occlusion", [False, True], ids=["all-seeing", "occluded"])
@pytest.mark.parametrize("seed", [101, 104, 107, 203, 211, 219])
def test_random_scene(seed, occlusion):
    check(scene(seed), occlusion)


@pytest.mark.parametrize("occlusion", [False, True], ids=["all-seeing", "occluded"])
@pytest.mark.parametrize("seed", [300, 305, 311])
def test_random_scene_fast_wide_narrow_view(seed, occlusion):
    check(scene(seed, sensor_range=6.0, field_of_view=120.0, config=TPSMConfig(v0=4.0, rho=5.0)), occlusion)


def _edge_case():
    from offroad import Terrain

    t = Terrain(np.zeros((40, 40)), cell_size=1.0)
    hidden = np.zeros((40, 40), bool)
    hidden[20, 0:30] = True
    return Scenario(terrain=t, start=(39, 0), goal=(0, 0), true_obstacles=hidden, sensor_range=6.0,
                    slope_limit=DRY_SLOPE_LIMIT, config=TPSMConfig(v0=2.0, rho=3.0))


def _nodata_case():
    from offroad import Terrain

    z = np.zeros((80, 80))
    z[30:40, 25:36] = np.nan  # nodata across the prior route
    return Scenario(terrain=Terrain(z, cell_size=1.0), start=(74, 30), goal=(10, 30),
                    true_obstacles=line_mask((80, 80), (50, 20), (50, 45), width=2), sensor_range=8.0,
                    slope_limit=DRY_SLOPE_LIMIT, config=TPSMConfig(v0=2.0, rho=3.0))


def _anisotropic_case():
    from offroad import Terrain

    hidden = line_mask((60, 120), (30, 20), (30, 100), width=1)
    hidden[30, 95:100] = False
    return Scenario(terrain=Terrain(np.zeros((60, 120)), cell_size=(0.5, 1.0)), start=(55, 60), goal=(5, 60),
                    true_obstacles=hidden, sensor_range=8.0, slope_limit=DRY_SLOPE_LIMIT,
                    config=TPSMConfig(v0=2.0, rho=3.0))


def _lidar_wet_case():
    from offroad import WET_SLOPE_LIMIT, load_terrain
    from offroad.app.demo import embedded_dem_path

    dem = load_terrain(embedded_dem_path())
    return Scenario(terrain=dem, start=(40, 330), goal=(5, 395), true_obstacles=line_mask(dem.shape, (30, 330),
                    (30, 345), width=2), sensor_range=10.0, slope_limit=WET_SLOPE_LIMIT,
                    config=TPSMConfig(v0=2.0, rho=4.0))


def _fast_u_trap():
    from offroad.replanning.scenarios import SCENARIOS

    sc = SCENARIOS["u_trap"]()
    sc.config = TPSMConfig(v0=6.0, rho=6.0)  # braking distance 9 m, beyond the 8 m sensor
    return sc


@pytest.mark.parametrize("occlusion", [False, True], ids=["all-seeing", "occluded"])
@pytest.mark.parametrize("build, kw", [
    (_edge_case, {}),            # start and goal on the map's edge: paths end on the surface's edge
    (_nodata_case, {}),          # nodata cells across the route
    (_anisotropic_case, dict(weights="balanced")),  # 0.5 x 1 m cells
    (_lidar_wet_case, {}),       # the real DEM under the wet limit: few directions are within it
    (_fast_u_trap, {}),          # faster than the sensor allows to stop for: brakes on its own path
], ids=["map-edge", "nodata", "anisotropic", "lidar-wet", "fast-u-trap"])
def test_scenes_found_to_break_earlier_versions(build, kw, occlusion):
    from offroad.replanning.scenarios import full_knowledge

    sc = build()
    r = sc.drive(occlusion=occlusion, **kw)
    assert full_knowledge(sc, weights=kw.get("weights", "paper")).reachable
    assert r.reached, r.reason
    assert r.collisions == [] and r.violations == []


def test_a_car_that_cannot_reverse_stops_in_the_u_trap_with_the_reason():
    from offroad.replanning.scenarios import SCENARIOS

    r = SCENARIOS["u_trap"]().drive(occlusion=True, allow_reverse=False)
    assert not r.reached and r.stopped and "no join" in r.reason
    assert r.reversals == 0 and r.collisions == []


def test_boxed_in_at_rest_the_car_backs_out_the_way_it_came():
    """random_field_3 with occlusion: the car stops in a pocket the join search cannot leave with its
    primitives; it backs out along the path it came by (known free), plans again there, and gets through."""
    from offroad.replanning.scenarios import SCENARIOS

    r = SCENARIOS["random_field_3"]().drive(occlusion=True)
    assert r.reached and r.collisions == [] and r.violations == []
    backs = [e for e in r.events if "backing out" in e.note]
    assert backs and all(len(e.legs) == 1 for e in backs)
    assert any("backing out" in c["reason"] for c in r.cusps)  # the change of direction at rest is a cusp
