"""The type stubs (python/gazeprompt/_core/*.pyi) name exactly what the extension defines (module
level and each class's public members), and the public API has docstrings."""

import ast
import pathlib

import gazeprompt as gp
from gazeprompt import _core

STUBS = pathlib.Path(gp.__file__).parent / "_core"
ALIASES = {"Point", "PathLike", "ImageU8"}  # type aliases that exist only in the stub


def parse(path):
    """{name: set of member names (classes) or None}"""
    out = {}
    for node in ast.parse(path.read_text()).body:
        if isinstance(node, ast.ClassDef):
            members = set()
            for item in node.body:
                if isinstance(item, ast.FunctionDef):
                    members.add(item.name)
                elif isinstance(item, ast.AnnAssign):
                    members.add(item.target.id)
            out[node.name] = members
        elif isinstance(node, ast.FunctionDef):
            out[node.name] = None
        elif isinstance(node, ast.AnnAssign):
            out[node.target.id] = None
        elif isinstance(node, ast.Assign):
            out.update({t.id: None for t in node.targets})
    return out


def public(names):
    return {n for n in names if not n.startswith("__") or n == "__version__"}


def test_stubs_match_the_extension():
    stub = parse(STUBS / "__init__.pyi")
    assert public(stub) - ALIASES == public(dir(_core)) - {"stats", "sim"}
    for name, members in stub.items():
        if members is None:
            continue
        cls = getattr(_core, name)
        own = {n for n in public(dir(cls)) if not n.startswith("__")}
        inherited = set().union(*(public(dir(b)) for b in cls.__mro__[1:]))
        assert {m for m in members if not m.startswith("__")} == own - (inherited - set(cls.__dict__)), name
    assert public(parse(STUBS / "stats.pyi")) == public(dir(_core.stats))
    assert public(parse(STUBS / "sim.pyi")) == public(dir(_core.sim))


def test_public_api_has_docstrings():
    for name in gp.__all__:
        obj = getattr(gp, name)
        if isinstance(obj, str):
            continue
        assert (obj.__doc__ or "").strip(), name
