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
from offroad.scenarios import reachable_with_full_knowledge, synthetic_terrain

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
