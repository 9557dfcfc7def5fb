"""Shared command-line options and printing."""

from __future__ import annotations

import argparse
import json
from typing import Any


def add_db_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--db",
        default=None,
        help="database: a SQLAlchemy URL or a SQLite file path "
        "(default: $TIMBERTWIN_DB, else sqlite:///timbertwin.db)",
    )


def add_json_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")


def print_json(obj: Any) -> None:
    print(json.dumps(obj, default=_default))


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
