"""The type stub of the compiled module names what the module has, and no more."""
import ast
from importlib import resources

import offroad._core as core


# the parameter structs, bound field by field
STRUCTS = ("VehicleParams", "ControlGains", "ActuatorLimits", "SimulationOptions", "ProfileLimits", "SpeedLimit",
           "JoinOptions", "RepairOptions")


def _stub_names():
    tree = ast.parse((resources.files("offroad") / "_core.pyi").read_text())
    top, members = set(), {}
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            top.add(node.name)
        elif isinstance(node, ast.AnnAssign):
            top.add(node.target.id)
        if isinstance(node, ast.ClassDef):
            members[node.name] = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
            members[node.name] |= {n.target.id for n in node.body if isinstance(n, ast.AnnAssign)}  # struct fields
    return top, members


def test_stub_matches_module():
    top, members = _stub_names()
    public = {n for n in dir(core) if not n.startswith("_")} | {"__version__"}
    assert top == public
    for cls in ("Route", "GridSolution", "Replanner", "FilletPath", "Trajectory", "Surface", *STRUCTS):
        have = {n for n in dir(getattr(core, cls)) if not n.startswith("_")}
        assert {n for n in members[cls] if not n.startswith("_")} == have, cls
        for n in members[cls] - have:  # the special methods the stub declares (e.g. __call__) exist too
            assert n.startswith("__") and n in vars(getattr(core, cls)), f"{cls}.{n}"


def test_public_items_have_docstrings():
    functions = [name for name in dir(core) if not name.startswith("_") and callable(getattr(core, name))]
    assert len(functions) > 10
    for name in functions:
        assert getattr(core, name).__doc__, name
    for cls in (core.Route, core.GridSolution, core.Replanner, core.FilletPath, core.Trajectory, core.Surface,
                *(getattr(core, name) for name in STRUCTS)):
        members = [name for name in vars(cls) if not name.startswith("_")]
        assert members, cls.__name__
        for name in members:
            assert vars(cls)[name].__doc__, f"{cls.__name__}.{name}"
