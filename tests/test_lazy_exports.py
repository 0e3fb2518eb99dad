"""The package faces load their names on first use, by one mechanism
(``hoverkit.lazy_exports.lazy_exports``): importing a package imports none of the modules its
names live in (so importing one submodule, which runs the package's ``__init__``, does not import
the others), each name is its home module's object, and an unknown name is an
``AttributeError``."""

from __future__ import annotations

import importlib
import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = ("api", "numerics", "model", "formats", "alloc", "export", "feasibility", "sim")
FOLDERS += ("study", "figures", "report", "cli", "bench")


def _package(init: Path) -> str:
    parts = init.parent.relative_to(ROOT).parts
    return (
        ".".join(("hoverkit", *parts[1:])) if parts[0] == "api" else "hoverkit." + ".".join(parts)
    )


INITS = sorted(p for folder in FOLDERS for p in (ROOT / folder).rglob("__init__.py"))
#: the packages whose face holds names of their submodules
FACES = sorted(_package(p) for p in INITS if "lazy_exports(" in p.read_text(encoding="utf-8"))


def _homes(package: str) -> dict[str, str]:
    """The face's name -> the absolute name of its home module."""
    face = importlib.import_module(package)
    homes = getattr(face, "_API", None) or face._HOME
    return {name: importlib.util.resolve_name(home, package) for name, home in homes.items()}


def test_every_face_is_made_by_the_one_mechanism():
    """No ``__init__`` writes its own ``__getattr__``; the faces are the packages that re-export
    (the api, alloc, sim and the feasibility sub-packages)."""
    own = [str(p.relative_to(ROOT)) for p in INITS if "def __getattr__" in p.read_text("utf-8")]
    assert own == []
    assert {"hoverkit", "hoverkit.alloc", "hoverkit.sim", "hoverkit.feasibility.static"} <= set(
        FACES
    )
    assert len(FACES) >= 8


@pytest.mark.parametrize("package", FACES)
def test_each_name_is_its_home_modules_object(package):
    face = importlib.import_module(package)
    homes = _homes(package)
    assert set(face.__all__) - {"__version__"} == set(homes)
    for name, home in homes.items():
        value = getattr(face, name)  # the public API wraps a function whose argument it checks
        assert getattr(value, "__wrapped__", value) is getattr(importlib.import_module(home), name)
        assert name in vars(face) and name in dir(face)  # kept: the next look-up is plain
    with pytest.raises(AttributeError, match=f"module '{package}' has no attribute 'no_such'"):
        face.no_such  # noqa: B018


PROBE = """
import importlib, importlib.util, json, sys
faces = json.loads(sys.argv[1])
for package in faces:
    importlib.import_module(package)
loaded = sorted(sys.modules)
first = {}
for package in faces:
    face = sys.modules[package]
    homes = getattr(face, "_API", None) or face._HOME
    name = sorted(homes)[0]
    getattr(face, name)
    home = importlib.util.resolve_name(homes[name], package)
    first[package] = [name, home, home in sys.modules, name in vars(face)]
print(json.dumps({"loaded": loaded, "first": first}))
"""


def test_importing_the_faces_imports_none_of_their_homes():
    """In a fresh interpreter: every face imported, not one module a name of theirs lives in
    is; asking for a name imports its home and keeps the name."""
    out = subprocess.run(
        [sys.executable, "-c", PROBE, json.dumps(FACES)],
        capture_output=True,
        text=True,
        check=True,
        timeout=300,
    )
    record = json.loads(out.stdout)
    homes = {home for package in FACES for home in _homes(package).values()}
    assert sorted(homes & set(record["loaded"])) == []
    assert "numpy" not in record["loaded"]
    for package, (name, home, imported, kept) in record["first"].items():
        assert imported and kept, (package, name, home)
