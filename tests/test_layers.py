"""The layer table of DESIGN.md ("Layers — imports only point down this list") holds.

Every module under ``src/timbertwin`` is parsed with :mod:`ast`; every import in it
(module level, inside functions, under ``TYPE_CHECKING``) of another ``timbertwin``
package must be one its row allows. ``timbertwin.errors`` (the one error root) and the
package root (``__version__``) may be imported from anywhere.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"

_BELOW_EXPERIMENTS = {"spatial", "dmp", "demo", "design", "robot", "store", "twin"}

#: package -> the packages it may import (DESIGN.md's "may import" column)
ALLOWED: dict[str, set[str]] = {
    "spatial": set(),
    "dmp": {"spatial"},
    "demo": {"spatial"},
    "design": {"spatial"},
    "robot": {"spatial", "design"},
    "twin": {"spatial", "dmp", "demo", "design", "robot", "store"},
    "store": {"spatial", "demo", "dmp"},
    "experiments": _BELOW_EXPERIMENTS,
    "server": _BELOW_EXPERIMENTS | {"experiments"},
}
#: importable from every layer
ANYWHERE = {"", "errors"}
#: the whole program: no restriction
TOP = {"cli", "__main__"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """``(line, imported module)`` of every import in the file; ``from a import b``
    gives ``a.b`` (``b`` may be a module, e.g. ``from timbertwin.robot import sim``)."""
    module = _module_name(path)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            for a in node.names:
                # from timbertwin import __version__ (the root) vs import of a package
                sub = SRC.joinpath(*base.split("."), a.name)
                root_attr = base == "timbertwin" and not (
                    sub.is_dir() or sub.with_suffix(".py").exists()
                )
                found.append((node.lineno, base if root_attr else f"{base}.{a.name}"))
    return [(line, name) for line, name in found if name.split(".")[0] == "timbertwin"]


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def _is_sim_robot(imported: str) -> bool:
    """``timbertwin.robot.sim...`` or the lazily loaded ``timbertwin.robot.SimRobot``."""
    return imported.startswith("timbertwin.robot.sim") or imported == "timbertwin.robot.SimRobot"


def violations(root: Path = SRC / "timbertwin") -> list[str]:
    """Each import that points up the table, as ``module:line imports name (why)``."""
    out: list[str] = []
    for path in sorted(root.rglob("*.py")):
        module = _module_name(path)
        layer = _layer(module)
        for line, imported in _imports(path):
            target = _layer(imported)
            where = f"{module}:{line} imports {imported}"
            if layer in TOP or layer == "" or target in ANYWHERE or target == layer:
                pass
            elif target not in ALLOWED.get(layer, set()):
                out.append(f"{where} ({layer} may import {sorted(ALLOWED.get(layer, set()))})")
            if (
                layer == "twin"
                and not module.startswith("timbertwin.twin.sim")
                and _is_sim_robot(imported)
            ):
                out.append(f"{where} (inside twin, only twin.sim may import robot.sim)")
    return out


def test_no_import_points_up_the_layer_table() -> None:
    found = violations()
    assert not found, "imports against DESIGN.md's layer table:\n" + "\n".join(found)


def test_every_package_is_in_the_table() -> None:
    packages = {p.name for p in (SRC / "timbertwin").iterdir() if (p / "__init__.py").exists()}
    assert packages <= set(ALLOWED) | TOP, packages - set(ALLOWED) - TOP


@pytest.mark.parametrize(
    ("module_file", "source", "expected"),
    [
        ("dmp/x.py", "from timbertwin.twin import Skill\n", "dmp may import"),
        ("twin/x.py", "def f():\n    from timbertwin.robot.sim import cell\n", "only twin.sim"),
        ("twin/x.py", "from timbertwin.robot import SimRobot\n", "only twin.sim"),
        ("twin/x.py", "from ..experiments import stats\n", "twin may import"),
        ("store/x.py", "from timbertwin.design import plan\n", "store may import"),
    ],
)
def test_the_check_catches_an_upward_import(
    tmp_path: Path, module_file: str, source: str, expected: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    root = tmp_path / "timbertwin"
    path = root / module_file
    path.parent.mkdir(parents=True)
    (root / "__init__.py").write_text("")
    (path.parent / "__init__.py").write_text("")
    path.write_text(source)
    monkeypatch.setattr(f"{__name__}.SRC", tmp_path)
    found = violations(root)
    assert len(found) == 1 and expected in found[0], found


def test_allowed_imports_pass(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    root = tmp_path / "timbertwin"
    (root / "twin" / "sim").mkdir(parents=True)
    for d in (root, root / "twin", root / "twin" / "sim"):
        (d / "__init__.py").write_text("")
    (root / "twin" / "sim" / "x.py").write_text("from timbertwin.robot.sim import cell\n")
    (root / "twin" / "y.py").write_text(
        "from timbertwin.errors import SkillError\nfrom timbertwin.store import Store\n"
        "from . import sim\nfrom timbertwin.robot import Robot\n"
        "from timbertwin import __version__\n"
    )
    monkeypatch.setattr(f"{__name__}.SRC", tmp_path)
    assert violations(root) == []
