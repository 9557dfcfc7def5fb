"""Shared test configuration: the helpers' path for subprocesses, and the ``sim`` marker.

Shared helpers are the ``support`` package beside this file (``tests/support/``), on
``sys.path`` through ``pythonpath = ["tests"]`` in pyproject.toml's pytest options (one
mechanism, whatever the import mode or the directory pytest runs from). A subprocess
does not inherit ``sys.path``: pass it ``env=subprocess_env``.

A test that needs an extra skips with a reason when the extra is not installed: a
module that imports it at its top calls ``pytest.importorskip(name, reason=...)``
first; a test marked ``sim`` is skipped here when MuJoCo is not importable.
"""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent


def _installed(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    if _installed("mujoco"):
        return
    skip = pytest.mark.skip(reason="needs MuJoCo (the sim extra): pip install -e '.[sim]'")
    for item in items:
        if item.get_closest_marker("sim") is not None:
            item.add_marker(skip)


@pytest.fixture
def subprocess_env() -> dict[str, str]:
    """The environment for a Python subprocess that imports ``support``."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(TESTS), env.get("PYTHONPATH")) if p)
    return env
