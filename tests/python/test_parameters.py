"""Every field of every parameter set at the boundary values 0, inf, -inf and NaN, once.

Each parameter set has one check, the C++ ``validate()`` of its struct
(tests/cpp/test_parameters.cpp holds the same cases there). Here:

- the bound structs (``offroad._core``): each field accepted or refused as documented, a refusal
  a ValueError "Struct.field = value: expected rule";
- the Python dataclasses (``VehicleParams``, ``ActuatorLimits``, ``TPSMConfig``) give the same
  answer as the struct they convert to, with the message naming the Python class;
- the checks Python keeps: the types (bool and str refused where a number is expected), NaN where
  Python spells "free" as None, and TPSMConfig.rho (the path's radius).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import offroad
from offroad import ActuatorLimits, OffroadError, TPSMConfig, VehicleParams, _core

BOUNDARY = {"0": 0.0, "inf": math.inf, "-inf": -math.inf, "nan": math.nan}
KEYS = tuple(BOUNDARY)  # the order of the outcome strings below
A, R, T = "A", "R", "T"  # accepted, refused by validate(), refused as a type (an integer or flag field)

# Struct -> fields it needs set to pass validate() on its own.
BASE = {"JoinOptions": {"turning_radius": 2.0}}

# (struct, field): outcomes at 0, inf, -inf, NaN, the rule each struct documents.
RULES = {
    ("VehicleParams", "wheelbase"): "RRRR",
    ("VehicleParams", "mass"): "RRRR",
    ("VehicleParams", "gravity"): "RRRR",
    ("ControlGains", "k1"): "RRRR",
    ("ControlGains", "k2"): "RRRR",
    ("ActuatorLimits", "delta_max"): "RARR",  # inf: no limit
    ("ActuatorLimits", "gamma_max"): "RARR",
    ("ActuatorLimits", "accel_min"): "RRAR",  # -inf: no limit
    ("ActuatorLimits", "accel_max"): "RARR",
    ("SimulationOptions", "rtol"): "RRRR",
    ("SimulationOptions", "atol"): "RRRR",
    ("SimulationOptions", "output_dt"): "RRRR",
    ("SimulationOptions", "max_samples"): "RTTT",
    ("SimulationOptions", "control_rate"): "ARRR",  # 0: continuous control
    ("SimulationOptions", "t_start"): "ARRR",
    ("SimulationOptions", "t_end"): "RAAR",  # 0 is not after t_start = 0; < 0: the trajectory's duration
    ("SimulationOptions", "bdf"): "TTTT",
    ("SimulationOptions", "max_steps"): "RTTT",
    ("SimulationOptions", "min_speed"): "RRRR",
    ("SimulationOptions", "reverse"): "TTTT",
    ("ProfileLimits", "v0"): "RRRR",
    ("ProfileLimits", "psi_dot_max"): "RARR",  # inf: no limit
    ("ProfileLimits", "accel_max"): "RRRR",
    ("ProfileLimits", "decel_max"): "RRRR",
    ("ProfileLimits", "lateral_accel_max"): "RARR",  # inf: no limit
    ("ProfileLimits", "v_start"): "ARRA",  # NaN: as fast as the path allows
    ("ProfileLimits", "v_end"): "ARRA",  # NaN: free
    ("ProfileLimits", "mass"): "RRRR",
    ("ProfileLimits", "gravity"): "RRRR",
    ("ProfileLimits", "normal_force_margin"): "ARRR",
    ("ProfileLimits", "normal_force_step"): "RRRR",
    ("ProfileLimits", "max_samples"): "RTTT",
    ("JoinOptions", "turning_radius"): "RRRR",
    ("JoinOptions", "start_direction"): "ATTT",  # 0: at rest
    ("JoinOptions", "first_cusp_min"): "ARRR",
    ("JoinOptions", "heading_bins"): "RTTT",
    ("JoinOptions", "step"): "ARRR",  # <= 0: the default
    ("JoinOptions", "allow_reverse"): "TTTT",
    ("JoinOptions", "reverse_factor"): "RRRR",
    ("JoinOptions", "cusp_penalty_m"): "ARRR",  # < 0: turning_radius
    ("JoinOptions", "margin"): "ARRR",  # <= 0: the default
    ("JoinOptions", "max_expansions"): "RTTT",
    ("JoinOptions", "analytic_reach"): "ARRR",  # <= 0: the default
    ("JoinOptions", "analytic_targets"): "RTTT",
    ("JoinOptions", "analytic_every"): "RTTT",
    ("JoinOptions", "analytic_candidates"): "RTTT",
    ("JoinOptions", "improve_expansions"): "ATTT",
    ("JoinOptions", "max_seconds"): "ARAR",  # <= 0: no budget
    ("RepairOptions", "max_fraction"): "ARRR",
}
FLAGS = {k for k, rule in RULES.items() if rule == "TTTT"}  # True or False only
INTEGERS = {k for k, rule in RULES.items() if rule[1:] == "TTT"} - FLAGS  # 0 is given as the int 0
# Fields that are not single numbers, covered in their own tests below.
OTHER_FIELDS = {("SimulationOptions", name) for name in
                ("output_times", "initial_offset", "initial_state", "reverse_point")} | {
                ("ProfileLimits", "speed_limits")}


def text(v: float) -> str:
    """A number as the C++ messages show it (10 significant digits)."""
    return format(v, ".10g")


def boundary(struct: str, field: str, key: str):
    return 0 if key == "0" and (struct, field) in INTEGERS | FLAGS else BOUNDARY[key]


def expected_type(struct: str, field: str) -> str:
    return "True or False" if (struct, field) in FLAGS else "an integer" if (struct, field) in INTEGERS else "a number"


def struct_message(struct: str, field: str, value):
    """validate()'s message for the bound struct with one field set ("" when accepted)."""
    s = getattr(_core, struct)(**{**BASE.get(struct, {}), field: value})
    try:
        s.validate()
    except ValueError as exc:
        return str(exc)
    return ""


def test_the_table_covers_every_field_of_every_struct():
    structs = {s for s, _ in RULES}
    assert structs == {"VehicleParams", "ControlGains", "ActuatorLimits", "SimulationOptions", "ProfileLimits",
                       "JoinOptions", "RepairOptions"}
    for struct in structs:
        fields = {n for n in dir(getattr(_core, struct)) if not n.startswith("_") and n != "validate"}
        assert fields == {f for s, f in set(RULES) | OTHER_FIELDS if s == struct}, struct


@pytest.mark.parametrize("struct, field", sorted(RULES))
@pytest.mark.parametrize("key", KEYS)
def test_struct_field_at_boundary(struct, field, key):
    outcome = RULES[struct, field][KEYS.index(key)]
    value = boundary(struct, field, key)
    if outcome == T:
        with pytest.raises(TypeError) as info:
            getattr(_core, struct)(**{field: value})
        assert str(info.value) == f"{struct}.{field} = {value!r}: expected {expected_type(struct, field)}"
        return
    msg = struct_message(struct, field, value)
    if outcome == A:
        assert msg == ""
    else:
        assert msg.startswith(f"{struct}.{field} = {text(value)}: expected "), msg


@pytest.mark.parametrize("struct, field", sorted(RULES))
def test_struct_field_refuses_a_string(struct, field):
    with pytest.raises(TypeError) as info:
        getattr(_core, struct)(**{field: "1"})
    assert str(info.value) == f"{struct}.{field} = '1': expected {expected_type(struct, field)}"


@pytest.mark.parametrize("struct, field, value", [
    ("SimulationOptions", "max_steps", 2 ** 31 - 1), ("JoinOptions", "heading_bins", 4),
    ("JoinOptions", "heading_bins", 7200), ("JoinOptions", "start_direction", 1),
    ("JoinOptions", "start_direction", -1), ("RepairOptions", "max_fraction", 1.0),
])
def test_integer_and_fraction_ranges_accept_their_ends(struct, field, value):
    assert struct_message(struct, field, value) == ""


@pytest.mark.parametrize("struct, field, value", [
    ("SimulationOptions", "max_steps", 2 ** 31), ("SimulationOptions", "max_steps", -1),
    ("JoinOptions", "heading_bins", 3), ("JoinOptions", "heading_bins", 7201),
    ("JoinOptions", "start_direction", 2), ("JoinOptions", "start_direction", -2),
    ("JoinOptions", "max_expansions", -1), ("JoinOptions", "improve_expansions", -1),
    ("RepairOptions", "max_fraction", 1.5),
])
def test_integer_and_fraction_ranges_refuse_beyond_their_ends(struct, field, value):
    assert struct_message(struct, field, value).startswith(f"{struct}.{field} = {text(value)}: expected ")


@pytest.mark.parametrize("fields, message", [
    (dict(initial_offset=(math.nan, 0.0)), "SimulationOptions.initial_offset = (nan, 0): expected finite"),
    (dict(initial_offset=(0.0, math.inf)), "SimulationOptions.initial_offset = (0, inf): expected finite"),
    (dict(initial_state=(0.0, 0.0, math.nan, 1.0, 0.0)),
     "SimulationOptions.initial_state = (0, 0, nan, 1, 0): expected finite (x, y, psi, v, delta)"),
    (dict(initial_state=(0.0, 0.0, 0.0, 0.0, 0.0)), "SimulationOptions.initial_state.v = 0: expected > min_speed"),
    (dict(initial_state=(0.0, 0.0, 0.0, -math.inf, 0.0), reverse=True),
     "SimulationOptions.initial_state = (0, 0, 0, -inf, 0): expected finite"),
    (dict(initial_state=(0.0, 0.0, 0.0, 1.0, 0.0), initial_offset=(0.5, 0.0)),
     "SimulationOptions.initial_offset = (0.5, 0): expected (0, 0) when initial_state is given"),
    (dict(output_times=[0.0, math.inf]), "SimulationOptions.output_times[1] = inf: expected a finite time"),
    (dict(t_start=2.0, t_end=1.0), "SimulationOptions.t_end = 1: expected a time > t_start"),
    (dict(speed_limits=[_core.SpeedLimit(0.0, 0.0, 1.0)]), "ProfileLimits.speed_limits[0] = (0, 0, 1): expected"),
    (dict(speed_limits=[_core.SpeedLimit(0.0, math.inf, 1.0)]), "ProfileLimits.speed_limits[0] = (0, inf, 1): expected"),
    (dict(speed_limits=[_core.SpeedLimit(math.nan, 1.0, 1.0)]), "ProfileLimits.speed_limits[0] = (nan, 1, 1): expected"),
    (dict(speed_limits=[_core.SpeedLimit(0.0, 1.0, -math.inf)]), "ProfileLimits.speed_limits[0] = (0, 1, -inf): expected"),
])
def test_fields_that_are_not_one_number(fields, message):
    struct = "ProfileLimits" if "speed_limits" in fields else "SimulationOptions"
    s = getattr(_core, struct)(**fields)
    with pytest.raises(ValueError) as info:
        s.validate()
    assert str(info.value).startswith(message), str(info.value)


def test_structs_take_fields_in_order_or_by_name_and_refuse_unknown_ones():
    assert repr(_core.VehicleParams(3.0, gravity=10.0)) == "VehicleParams(wheelbase=3.0, mass=1500.0, gravity=10.0)"
    assert _core.SpeedLimit(1.0, 2.0, 0.5).v == 0.5
    assert _core.SimulationOptions(reverse_point=_core.ReversePoint.front).reverse_point == _core.ReversePoint.front
    with pytest.raises(TypeError, match=r"VehicleParams has no field 'wheel_base' \(fields: wheelbase, mass, gravity\)"):
        _core.VehicleParams(wheel_base=3.0)
    with pytest.raises(TypeError, match=r"VehicleParams\(\) got wheelbase twice"):
        _core.VehicleParams(3.0, wheelbase=3.0)
    with pytest.raises(TypeError, match=r"at most 1 positional"):
        _core.RepairOptions(0.1, 0.2)


# --- the Python dataclasses: the same answer as the struct they convert to -------------------------

def _accel_low(v):
    return dict(accel=(v, 1.0))


def _accel_high(v):
    return dict(accel=(-1.0, v))


# (Python class, its field, kwargs from a value, C++ struct, C++ field)
DATACLASS_FIELDS = [
    *[(VehicleParams, f, None, "VehicleParams", f) for f in ("wheelbase", "mass", "gravity")],
    (ActuatorLimits, "delta_max", None, "ActuatorLimits", "delta_max"),
    (ActuatorLimits, "gamma_max", None, "ActuatorLimits", "gamma_max"),
    (ActuatorLimits, "accel", _accel_low, "ActuatorLimits", "accel_min"),
    (ActuatorLimits, "accel", _accel_high, "ActuatorLimits", "accel_max"),
    *[(TPSMConfig, f, None, "ProfileLimits", f) for f in (
        "v0", "psi_dot_max", "accel_max", "decel_max", "lateral_accel_max", "mass", "normal_force_margin",
        "normal_force_step", "v_start", "v_end", "gravity")],
]
NAN_IS_NONE = {(TPSMConfig, "v_start"), (TPSMConfig, "v_end")}  # C++'s NaN ("free") is Python's None


def _dataclass_id(case):
    cls, field, kwargs, _, cpp = case
    return f"{cls.__name__}.{field}" + ("" if kwargs is None else f"->{cpp}")


@pytest.mark.parametrize("case", DATACLASS_FIELDS, ids=_dataclass_id)
@pytest.mark.parametrize("key", KEYS)
def test_dataclass_agrees_with_its_struct(case, key):
    cls, field, kwargs, struct, cpp_field = case
    value = BOUNDARY[key]
    py_value = None if key == "nan" and (cls, field) in NAN_IS_NONE else value
    outcome = RULES[struct, cpp_field][KEYS.index(key)]
    assert (struct_message(struct, cpp_field, value) == "") == (outcome == A)  # the struct, as documented
    build = (lambda: cls(**kwargs(py_value))) if kwargs else (lambda: cls(**{field: py_value}))
    if outcome == A:
        build()
        return
    with pytest.raises(OffroadError) as info:  # a ValueError, as before
        build()
    assert str(info.value).startswith(f"{cls.__name__}.{cpp_field} = {text(value)}: expected "), str(info.value)


@pytest.mark.parametrize("cls, field", [(TPSMConfig, "v_start"), (TPSMConfig, "v_end")])
def test_python_spells_free_as_none_not_nan(cls, field):
    with pytest.raises(OffroadError, match=rf"^{cls.__name__}\.{field} = nan: expected a real number or None"):
        cls(**{field: math.nan})
    assert getattr(cls(**{field: None}), field) is None


@pytest.mark.parametrize("key", KEYS)
def test_tpsm_rho_the_path_radius_refuses_every_boundary(key):
    # rho is the FilletPath's radius, not a ProfileLimits field: TPSMConfig checks it with the path's rule
    with pytest.raises(OffroadError, match=rf"^TPSMConfig\.rho = {key}: expected a finite radius > 0 m$"):
        TPSMConfig(rho=BOUNDARY[key])


@pytest.mark.parametrize("cls, field, kwargs", [
    *[(VehicleParams, f, None) for f in ("wheelbase", "mass", "gravity")],
    (ActuatorLimits, "delta_max", None), (ActuatorLimits, "gamma_max", None),
    (ActuatorLimits, "accel[0]", lambda v: dict(accel=(v, 1.0))),
    (ActuatorLimits, "accel[1]", lambda v: dict(accel=(-1.0, v))),
    *[(TPSMConfig, f, None) for f in ("v0", "rho", "psi_dot_max", "accel_max", "decel_max", "lateral_accel_max",
                                     "mass", "normal_force_margin", "normal_force_step", "v_start", "v_end",
                                     "gravity")],
])
@pytest.mark.parametrize("bad", [True, np.bool_(False), "1"], ids=["bool", "numpy-bool", "str"])
def test_dataclass_refuses_bool_and_str(cls, field, kwargs, bad):
    build = (lambda: cls(**kwargs(bad))) if kwargs else (lambda: cls(**{field: bad}))
    with pytest.raises(OffroadError) as info:
        build()
    assert str(info.value).startswith(f"{cls.__name__}.{field} = {bad!r}: expected a real number"), str(info.value)


def test_actuator_limits_store_no_limit_as_none_as_before():
    assert ActuatorLimits() == ActuatorLimits(delta_max=math.inf, gamma_max=math.inf, accel=(-math.inf, math.inf))
    assert ActuatorLimits(delta_max=math.inf).delta_max is None
    assert ActuatorLimits(accel=(-math.inf, 2.0)).accel == (-math.inf, 2.0)
    with pytest.raises(OffroadError, match=r"^ActuatorLimits\.accel = 3\.0: expected a pair of real numbers"):
        ActuatorLimits(accel=3.0)


@pytest.mark.parametrize("key", KEYS)
def test_replanner_max_fraction_agrees_with_repair_options(key):
    # offroad.Replanner checks max_fraction itself as well (replanning.py): the same answer
    accepted = struct_message("RepairOptions", "max_fraction", BOUNDARY[key]) == ""
    assert accepted == (RULES["RepairOptions", "max_fraction"][KEYS.index(key)] == A)
    build = lambda: offroad.Replanner(np.zeros((3, 3)), 1.0, (0, 0), slope_limit=1.0,  # noqa: E731
                                      max_fraction=BOUNDARY[key])
    if accepted:
        assert build().max_fraction == BOUNDARY[key]
    else:
        with pytest.raises(ValueError, match="max_fraction"):
            build()


# --- the parameter sets that live in Python only: their one check, at the same boundaries ----------------
# WeatherRules (its __post_init__): outcomes at 0, inf, -inf, NaN.
WEATHER_RULES = {
    "rain_mm": "ARRR", "snow_depth_mm": "ARRR", "snowfall_mm": "ARRR",
    "dry_slope_limit": "ARRR",  # with wet_slope_limit = 0, which may not exceed it
    "wet_slope_limit": "ARRR",
    "lookback_days": "RRRR",  # an integer 1..366: 0 too small, the floats not integers
}


@pytest.mark.parametrize("name", sorted(WEATHER_RULES))
@pytest.mark.parametrize("key", KEYS)
def test_weather_rules_at_boundary(name, key):
    from offroad import WeatherRules

    value = BOUNDARY[key]
    outcome = WEATHER_RULES[name][KEYS.index(key)]
    kwargs = {name: value, **({"wet_slope_limit": 0.0} if name == "dry_slope_limit" else {})}
    if outcome == A:
        assert getattr(WeatherRules(**kwargs), name) == value
    else:
        with pytest.raises(OffroadError) as info:
            WeatherRules(**kwargs)
        assert str(info.value).startswith(f"WeatherRules.{name} = "), str(info.value)
        assert ": expected " in str(info.value)


# drive()'s own options: outcomes at 0, inf, -inf, NaN. Refused before anything is solved; the accepted ones drive.
DRIVE_OPTIONS = {
    "sensor_range": "RRRR", "sense_interval": "RRRR", "output_dt": "RRRR", "min_speed": "RRRR",
    "reverse_speed": "RRRR", "near_obstacle_speed": "RRRR", "clearance": "RRRR", "field_of_view": "RRRR",
    "join_expansions": "RRRR", "max_time": "RARR",  # max_time inf: no limit
}
# drive()'s options that belong to a parameter set of the core, checked by its validate(): (set, outcomes)
DRIVE_DELEGATED = {"max_fraction": ("Replanner", "ARRR"), "control_rate": ("SimulationOptions", "ARRR"),
                   "rtol": ("SimulationOptions", "RRRR"), "atol": ("SimulationOptions", "RRRR")}


@pytest.fixture(scope="module")
def small_drive():
    z = np.zeros((12, 14))
    return dict(terrain=offroad.Terrain(z, 1.0), start=(6, 1), goal=(6, 12), true_obstacles=np.zeros(z.shape, bool),
                sensor_range=5.0, slope_limit=offroad.DRY_SLOPE_LIMIT)


@pytest.mark.parametrize("name", sorted(DRIVE_OPTIONS) + sorted(DRIVE_DELEGATED))
@pytest.mark.parametrize("key", KEYS)
def test_drive_options_at_boundary(small_drive, name, key):
    value = BOUNDARY[key]
    owner, rules = ("drive", DRIVE_OPTIONS[name]) if name in DRIVE_OPTIONS else DRIVE_DELEGATED[name]
    if rules[KEYS.index(key)] == A:
        assert offroad.drive(**{**small_drive, name: value}).reached
        return
    with pytest.raises(OffroadError) as info:
        offroad.drive(**{**small_drive, name: value})
    assert str(info.value).startswith(f"{owner}.{name} = "), str(info.value)
    assert ": expected " in str(info.value)


def test_the_drive_tables_cover_every_numeric_option():
    import inspect

    numeric = {n for n, p in inspect.signature(offroad.drive).parameters.items()
               if p.kind is p.KEYWORD_ONLY and any(k in str(p.annotation) for k in ("float", "int"))}
    assert "sensor_range" in numeric and "join_expansions" in numeric
    assert numeric == set(DRIVE_OPTIONS) | set(DRIVE_DELEGATED)
