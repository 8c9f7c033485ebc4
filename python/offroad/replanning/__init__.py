"""Online replanning: obstacles sensed while driving flow back to the route planner.

:mod:`.replanner` (the value function kept up to date as cells change),
:mod:`.sensing` (what the sensor sees), :mod:`.geometry` (cells and masks in the
metric frame), :mod:`.drive` (the loop: sense, repair, replan, drive a stretch),
:mod:`.result` (what a drive returns), :mod:`.scenario` and :mod:`.scenarios`
(scenarios built to break the loop). See :func:`drive` for the loop itself.
"""
from .drive import drive
from .geometry import disc_mask, line_mask
from .replanner import SENSED_CODE, RepairStats, Replanner
from .result import DriveResult, ReplanEvent
from .scenario import Scenario, demo_scenario

__all__ = [
    "DriveResult",
    "RepairStats",
    "ReplanEvent",
    "Replanner",
    "SENSED_CODE",
    "Scenario",
    "demo_scenario",
    "disc_mask",
    "drive",
    "line_mask",
]
