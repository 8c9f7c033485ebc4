"""Shared pytest configuration: Hypothesis profiles.

The default profile keeps the property tests quick (grids are at most 40 x 40).
Select another with OFFROAD_HYPOTHESIS_PROFILE, e.g. ``thorough`` for a long run.
"""
import os

from hypothesis import HealthCheck, settings

settings.register_profile("default", max_examples=40, deadline=None)
settings.register_profile("quick", max_examples=10, deadline=None)
settings.register_profile(
    "thorough", max_examples=1000, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("OFFROAD_HYPOTHESIS_PROFILE", "default"))
