"""Shared command-line options, help formatting, output paths and printing."""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
from typing import Any

from timbertwin.errors import ConfigurationError


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's layout and shows every option's default.

    An option whose help already says its default (the word "default") is left as it
    is; a flag shows ``(default: off)``, an option without a value ``(default: not
    set)``, any other ``(default: VALUE)``. Applied to every sub-command by
    :func:`timbertwin.cli.build_parser`.
    """

    def _get_help_string(self, action: argparse.Action) -> str | None:
        help_text = action.help or ""
        if (
            "default" in help_text.lower()
            or action.default is argparse.SUPPRESS
            or action.required
            or not action.option_strings
            or isinstance(action, argparse._HelpAction | argparse._VersionAction)
        ):
            return action.help
        if isinstance(action, argparse._StoreTrueAction):
            shown = "on" if action.default else "off"
        elif isinstance(action, argparse._StoreFalseAction):
            shown = "off" if action.default else "on"
        elif action.default is None:
            shown = "not set"
        elif isinstance(action.default, list | tuple):
            shown = " ".join(str(v) for v in action.default)
        else:
            shown = "%(default)s"
        return f"{help_text} (default: {shown})" if help_text else f"(default: {shown})"


def step_label(index: int, stud: str | None = None) -> str:
    """How a plan step is named in every user-facing message: ``step N (stud S)``.

    ``N`` counts from 1 (:func:`timbertwin.design.plan.step_label`, the one rule).

    Args:
        index: the step's 0-based index in the plan (``AssemblyStep.index``).
        stud: the name of the stud the step places, if known.
    """
    from timbertwin.design.plan import step_label as label

    return label(index, stud)


def _why_not_a_folder(path: Path, error: OSError) -> str:
    for part in (path, *path.parents):
        if part.exists() and not part.is_dir():
            return f"{part} is a file, not a folder"
    return f"cannot create it: {error.strerror or error}"


def output_dir(path: Path, option: str = "--out", *, given: Path | None = None) -> Path:
    """Create the output folder ``path`` (and its parents), or refuse in one line.

    Every command checks its output paths with this (or :func:`output_file`) before
    it starts its work.

    Args:
        path: the folder.
        option: the command-line option that named it (for the message).
        given: the path as the user gave it, if ``path`` was derived from it.

    Raises:
        ConfigurationError: ``path`` cannot be a folder (a file is in the way, no
            permission, read-only file system); the message names the option, the path
            and the reason.
    """
    shown = given if given is not None else path
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ConfigurationError(
            f"{option} {shown}: {_why_not_a_folder(path, e)}; give {option} a place you can "
            "write to"
        ) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise ConfigurationError(
            f"{option} {shown}: the folder {path} is not writable; give {option} a place you "
            "can write to"
        )
    return path


def output_file(path: Path, option: str = "--out") -> Path:
    """Make sure the file ``path`` can be written (its folder is created), or refuse.

    Raises:
        ConfigurationError: ``path`` is a folder, or its folder cannot be created or
            written; the message names the option, the path and the reason.
    """
    if path.is_dir():
        raise ConfigurationError(
            f"{option} {path}: this is a folder; give {option} a file name (a file inside "
            "it, or elsewhere)"
        )
    output_dir(path.parent, option, given=path)
    if path.exists() and not os.access(path, os.W_OK):
        raise ConfigurationError(
            f"{option} {path}: this file is not writable; give {option} another file"
        )
    return path


def add_db_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--db",
        default=None,
        help="database: a SQLAlchemy URL or a SQLite file path "
        "(default: $TIMBERTWIN_DB, else sqlite:///timbertwin.db)",
    )


def add_json_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def strict_json(obj: Any, indent: int | None = None) -> str:
    """``obj`` as strict JSON text: NaN and infinities become ``null``."""
    return json.dumps(_finite(obj), default=_default, allow_nan=False, indent=indent)


def print_json(obj: Any) -> None:
    """Print ``obj`` as strict JSON (:func:`strict_json`)."""
    print(strict_json(obj))


def _finite(o: Any) -> Any:
    if isinstance(o, dict):
        return {k: _finite(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_finite(v) for v in o]
    if hasattr(o, "tolist") and not isinstance(o, str):  # numpy scalars and arrays
        return _finite(o.tolist())
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def _default(o: Any) -> Any:
    try:
        import numpy as np

        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
    except ImportError:  # pragma: no cover
        pass
    return str(o)
