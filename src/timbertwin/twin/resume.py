"""Resume keys: a stored run is resumed only by the same run.

A campaign or an assembly is stored under a unique name and resumed by running the
same name again. What was run is part of the record (its ``config``): running the
name again with a different plan, skill or option would skip steps or executions
that belong to another run, so :func:`check_resumable` refuses it and names what
differs. Values are compared as JSON (what the store gives back), so a tuple equals
the list it was stored as.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable, Mapping
from typing import Any

from timbertwin.errors import StoreError


class ResumeMismatchError(StoreError):
    """A stored run of this name was made with something else (plan, skill, options)."""


def sha256_of_json(obj: Any) -> str:
    """The SHA-256 (hex) of ``obj`` as canonical JSON (sorted keys, no spaces).

    The same content gives the same hash however the file was formatted.
    """
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _canonical(value: Any) -> Any:
    return json.loads(json.dumps(value, allow_nan=True)) if value is not None else None


def _shown(value: Any) -> str:
    if value is None:
        return "not recorded"
    if isinstance(value, str) and len(value) == 64 and all(c in "0123456789abcdef" for c in value):
        return f"sha256 {value[:12]}…"
    return json.dumps(value)


def resume_differences(
    stored: Mapping[str, Any],
    wanted: Mapping[str, Any],
    keys: Iterable[str] | None = None,
    labels: Mapping[str, str] | None = None,
) -> list[str]:
    """What differs between a stored run's key and the one asked for, one line each.

    Args:
        stored: the stored run's ``config``.
        wanted: the ``config`` of the run asked for.
        keys: the entries that identify the run (default: every entry of both).
        labels: how to name an entry in the message (default: its key).

    Returns:
        ``"<label>: stored <value>, now <value>"`` for each entry that differs, in the
        order of ``keys``; empty if the run is the same.
    """
    names = list(keys) if keys is not None else sorted(set(stored) | set(wanted))
    labels = labels or {}
    out = []
    for k in names:
        a, b = _canonical(stored.get(k)), _canonical(wanted.get(k))
        if a != b:
            out.append(f"{labels.get(k, k)}: stored {_shown(a)}, now {_shown(b)}")
    return out


def check_resumable(
    kind: str,
    name: str,
    stored: Mapping[str, Any],
    wanted: Mapping[str, Any],
    *,
    keys: Iterable[str] | None = None,
    labels: Mapping[str, str] | None = None,
    proceed: str,
) -> None:
    """Refuse to resume the stored ``kind`` ``name`` with a different run.

    Args:
        kind: ``"campaign"``, ``"assembly"``, ... (for the message).
        name: the run's name.
        stored, wanted, keys, labels: as in :func:`resume_differences`.
        proceed: what the user can do instead (e.g. "choose another --name").

    Raises:
        ResumeMismatchError: something differs; the message names each difference and
            ``proceed``.
    """
    diffs = resume_differences(stored, wanted, keys, labels)
    if diffs:
        raise ResumeMismatchError(
            f"{kind} {name!r} already exists with a different configuration, so it cannot "
            f"be resumed with this one ({'; '.join(diffs)}); {proceed}"
        )
