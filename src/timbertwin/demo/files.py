"""Demonstration files: CSV (readable, documented header) and NPZ (compact, exact).

The formats are described in ``docs/demonstration_format.md`` and in the package
docstring of :mod:`timbertwin.demo`. Both round-trip bit for bit: CSV numbers are
written with Python's shortest exact ``repr``.

Every problem with a file raises :class:`~timbertwin.errors.DemonstrationFileError`
whose message starts with the file name and names the line and column (CSV) or the
array (NPZ). A save writes a temporary file in the target's directory, fsyncs it and
renames it over the target (``os.replace``), so the target is either the old file or
the complete new one, never half written.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

import numpy as np

from timbertwin.demo.columns import ROTVEC_COLUMNS, ColumnMap
from timbertwin.demo.demonstration import (
    FORMAT_NAME,
    FORMAT_VERSION,
    DemoMetadata,
    Demonstration,
    SampleError,
)
from timbertwin.errors import DemonstrationError, DemonstrationFileError
from timbertwin.spatial import quat_wxyz_from_rotvec

#: Column names (with units) of each array, in file order.
COLUMNS: dict[str, tuple[str, ...]] = {
    "t": ("t_s",),
    "position": ("x_m", "y_m", "z_m"),
    "quat_wxyz": ("qw", "qx", "qy", "qz"),
    "joints": tuple(f"j{i}_rad" for i in range(1, 7)),
    "wrench": ("fx_n", "fy_n", "fz_n", "mx_nm", "my_nm", "mz_nm"),
}
_REQUIRED = ("t", "position", "quat_wxyz")
_OPTIONAL = ("joints", "wrench")
_ALL_COLUMNS = [c for cols in COLUMNS.values() for c in cols]
_FORMAT_LINE = f"{FORMAT_NAME} {FORMAT_VERSION}"
_SUFFIXES = (".csv", ".npz")
PathLike = str | os.PathLike[str]


def _suffix(path: Path) -> str:
    s = path.suffix.lower()
    if s not in _SUFFIXES:
        raise DemonstrationFileError(
            f"{path}: unsupported file suffix {path.suffix!r}; use .csv or .npz"
        )
    return s


# --- saving -----------------------------------------------------------------------


def _atomic_write(path: Path, write: Callable[[IO[bytes]], None]) -> None:
    directory = path.parent if str(path.parent) else Path(".")
    if not directory.is_dir():
        raise DemonstrationFileError(f"{path}: directory {directory} does not exist")
    fd, tmp_name = tempfile.mkstemp(dir=directory, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp_name, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp_name)
        raise
    try:  # make the rename itself durable (not possible on every platform)
        dir_fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dir_fd)
    except OSError:
        pass
    finally:
        os.close(dir_fd)


def _csv_text(demo: Demonstration) -> str:
    m = demo.metadata
    lines = [f"# format: {_FORMAT_LINE}"]
    lines += [f"# {key}: {getattr(m, key)}" for key in ("source", "robot", "frame")]
    lines += [f"# extra.{k}: {json.dumps(v, allow_nan=False)}" for k, v in m.extra.items()]
    names = [n for n in (*_REQUIRED, *_OPTIONAL) if getattr(demo, n) is not None]
    lines.append(",".join(c for n in names for c in COLUMNS[n]))
    arrays = [getattr(demo, n).reshape(demo.n_samples, -1) for n in names]
    table = np.concatenate(arrays, axis=1)
    lines += [",".join(map(repr, row)) for row in table.tolist()]
    return "\n".join(lines) + "\n"


def _npz_arrays(demo: Demonstration) -> dict[str, Any]:
    arrays: dict[str, Any] = {
        "format": np.array(_FORMAT_LINE),
        "metadata": np.array(json.dumps(demo.metadata.to_dict(), allow_nan=False)),
    }
    for name in (*_REQUIRED, *_OPTIONAL):
        a = getattr(demo, name)
        if a is not None:
            arrays[name] = a
    return arrays


def save_demonstration(demo: Demonstration, path: PathLike) -> Path:
    """Write ``demo`` to ``path``, format chosen by suffix (``.csv`` or ``.npz``), atomically.

    Args:
        demo: the demonstration.
        path: target file; its directory must exist. An existing file is replaced.

    Returns:
        The path written.

    Raises:
        DemonstrationFileError: unsupported suffix, missing directory, or an OS error
            while writing (the target is then left as it was).
    """
    if not isinstance(demo, Demonstration):
        raise DemonstrationError(f"save_demonstration needs a Demonstration, got {type(demo)}")
    p = Path(path)
    kind = _suffix(p)
    try:
        if kind == ".csv":
            data = _csv_text(demo).encode("utf-8")

            def write(f: IO[bytes]) -> None:
                f.write(data)

        else:
            arrays = _npz_arrays(demo)

            def write(f: IO[bytes]) -> None:
                np.savez(f, **arrays)

        _atomic_write(p, write)
    except OSError as e:
        raise DemonstrationFileError(f"{p}: cannot write: {e}") from e
    return p


# --- loading ----------------------------------------------------------------------


def load_demonstration(path: PathLike, *, columns: ColumnMap | None = None) -> Demonstration:
    """Read a demonstration written by :func:`save_demonstration` (or by hand, for CSV).

    Args:
        path: a ``.csv`` or ``.npz`` file.
        columns: for a CSV log with other column names (an RTDE log, xyzw quaternions,
            a rotation vector): which source column holds which native column
            (:class:`~timbertwin.demo.columns.ColumnMap`); the other columns are ignored,
            and the header may be separated by whitespace instead of commas. ``None``:
            the native header of ``docs/demonstration_format.md``.

    Returns:
        The validated demonstration.

    Raises:
        DemonstrationFileError: the file is missing, unreadable or malformed; the
            message names the file, the line and column (CSV) or array (NPZ), and
            the problem.
    """
    p = Path(path)
    kind = _suffix(p)
    if not p.is_file():
        raise DemonstrationFileError(f"{p}: no such file")
    if kind == ".csv":
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise DemonstrationFileError(f"{p}: cannot read as UTF-8 text: {e}") from e
        return _parse_csv(p, text, columns)
    if columns is not None:
        raise DemonstrationFileError(f"{p}: a column mapping applies to CSV files only")
    return _load_npz(p)


def _metadata_line(p: Path, lineno: int, line: str, meta: dict[str, Any], seen: set[str]) -> None:
    body = line[1:].strip()
    key, sep, value = body.partition(":")
    key, value = key.strip(), value.strip()
    if not sep or not key:
        raise DemonstrationFileError(
            f"{p}: line {lineno}: metadata lines must read '# key: value', got {line!r}"
        )
    if key == "format":
        if value != _FORMAT_LINE:
            raise DemonstrationFileError(
                f"{p}: line {lineno}: format {value!r} is not supported; expected {_FORMAT_LINE!r}"
            )
        return
    if key in seen:
        raise DemonstrationFileError(f"{p}: line {lineno}: metadata key {key!r} repeated")
    seen.add(key)
    if key in ("source", "robot", "frame"):
        meta[key] = value
    elif key.startswith("extra.") and len(key) > len("extra."):
        try:
            meta.setdefault("extra", {})[key[len("extra.") :]] = json.loads(value)
        except json.JSONDecodeError as e:
            raise DemonstrationFileError(
                f"{p}: line {lineno}: value of {key!r} is not JSON ({e.msg}): {value!r}"
            ) from e
    else:
        raise DemonstrationFileError(
            f"{p}: line {lineno}: unknown metadata key {key!r}; "
            "allowed: format, source, robot, frame, extra.<name>"
        )


def _hint(name: str) -> str:
    low = name.lower()
    for c in _ALL_COLUMNS:
        if low == c or low == c.rsplit("_", 1)[0]:
            return f" (did you mean {c!r}? column names are lower case and carry the unit)"
    return ""


def _header(p: Path, lineno: int, line: str) -> dict[str, int]:
    names = [n.strip() for n in line.split(",")]
    index: dict[str, int] = {}
    for j, name in enumerate(names):
        if name not in _ALL_COLUMNS:
            raise DemonstrationFileError(
                f"{p}: line {lineno}, column {j + 1}: unknown column {name!r}{_hint(name)}; "
                f"allowed: {', '.join(_ALL_COLUMNS)}"
            )
        if name in index:
            raise DemonstrationFileError(
                f"{p}: line {lineno}, column {j + 1}: column {name!r} repeated "
                f"(first at column {index[name] + 1})"
            )
        index[name] = j
    for group in (*_REQUIRED, *_OPTIONAL):
        missing = [c for c in COLUMNS[group] if c not in index]
        if missing and (group in _REQUIRED or len(missing) < len(COLUMNS[group])):
            raise DemonstrationFileError(
                f"{p}: line {lineno}: header lacks column(s) {', '.join(missing)}; "
                f"'{group}' needs all of {', '.join(COLUMNS[group])}"
                + ("" if group in _REQUIRED else " or none")
            )
    return index


def _mapped_header(p: Path, lineno: int, line: str, columns: ColumnMap) -> dict[str, int]:
    names = [n.strip() for n in (line.split(",") if "," in line else line.split())]
    where = {n: j for j, n in reversed(list(enumerate(names)))}
    index: dict[str, int] = {}
    for native, source in columns.source_of.items():
        if source not in where:
            raise DemonstrationFileError(
                f"{p}: line {lineno}: the column mapping reads {native} from column "
                f"{source!r}, which the header does not have; it has {', '.join(names)}"
            )
        if names.count(source) > 1:
            raise DemonstrationFileError(f"{p}: line {lineno}: column {source!r} repeated")
        index[native] = where[source]
    return index


def _parse_csv(p: Path, text: str, columns: ColumnMap | None = None) -> Demonstration:
    meta: dict[str, Any] = {}
    seen: set[str] = set()
    names: dict[int, str] = {}
    width = 0
    split: str | None = ","  # the mapped reader also takes whitespace-separated logs
    wanted: list[int] = []
    header: dict[str, int] | None = None
    header_line = 0
    rows: list[list[float]] = []
    row_lines: list[int] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            if header is not None:
                raise DemonstrationFileError(
                    f"{p}: line {lineno}: '#' line after the header row; metadata lines "
                    "go before it"
                )
            _metadata_line(p, lineno, line, meta, seen)
            continue
        if header is None:
            if columns is None:
                header = _header(p, lineno, line)
            else:
                header = _mapped_header(p, lineno, line, columns)
                split = "," if "," in line else None
                width = len(line.split(split))
            header_line = lineno
            names = {j: c for c, j in header.items()}
            if columns is not None:
                names = {j: f"{columns.source_of[c]}, read as {c}" for c, j in header.items()}
            width = width or len(header)
            wanted = sorted(header.values())
            continue
        fields = line.split(split)
        if len(fields) != width:
            raise DemonstrationFileError(
                f"{p}: line {lineno}: expected {width} values (as in the header on "
                f"line {header_line}), got {len(fields)}"
            )
        row = []
        for j, field in ((j, fields[j]) for j in wanted):
            try:
                v = float(field)
            except ValueError:
                raise DemonstrationFileError(
                    f"{p}: line {lineno}, column {j + 1} ({names[j]}): cannot read "
                    f"{field.strip()!r} as a number"
                ) from None
            if not np.isfinite(v):
                raise DemonstrationFileError(
                    f"{p}: line {lineno}, column {j + 1} ({names[j]}): value {field.strip()!r} "
                    "is not finite"
                )
            row.append(v)
        rows.append(row)
        row_lines.append(lineno)
    if header is None:
        raise DemonstrationFileError(
            f"{p}: no header row; expected e.g. '{','.join(_ALL_COLUMNS[:8])}' "
            "after the '#' metadata lines"
        )
    table = np.zeros((len(rows), width))
    if rows:
        table[:, wanted] = np.array(rows, dtype=np.float64)
    if columns is not None and columns.rotvec:
        # Convert at the boundary: UR's axis-angle rotation vector -> quat_wxyz.
        quat = quat_wxyz_from_rotvec(table[:, [header[c] for c in ROTVEC_COLUMNS]])
        table = np.concatenate([table, quat], axis=1)
        header = {**header, **{c: width + k for k, c in enumerate(COLUMNS["quat_wxyz"])}}
    arrays = {
        g: table[:, [header[c] for c in COLUMNS[g]]]
        for g in (*_REQUIRED, *_OPTIONAL)
        if COLUMNS[g][0] in header
    }
    try:
        metadata = DemoMetadata(**meta)
        return Demonstration(
            t=arrays["t"][:, 0],
            position=arrays["position"],
            quat_wxyz=arrays["quat_wxyz"],
            joints=arrays.get("joints"),
            wrench=arrays.get("wrench"),
            metadata=metadata,
        )
    except SampleError as e:
        lineno = row_lines[e.sample_index]
        col = COLUMNS[e.array][e.column or 0]
        if columns is not None and columns.rotvec and e.array == "quat_wxyz":
            col = ROTVEC_COLUMNS[0]
        source = col if columns is None else f"{columns.source_of[col]}, read as {col}"
        raise DemonstrationFileError(
            f"{p}: line {lineno}, column {header[col] + 1} ({source}): {e}"
        ) from e
    except DemonstrationError as e:
        raise DemonstrationFileError(f"{p}: {e}") from e


def _load_npz(p: Path) -> Demonstration:
    try:
        with np.load(p, allow_pickle=False) as z:
            names = set(z.files)
            allowed = {"format", "metadata", *_REQUIRED, *_OPTIONAL}
            unknown = sorted(names - allowed)
            if unknown:
                raise DemonstrationFileError(
                    f"{p}: unknown array(s) {unknown}; allowed: {', '.join(sorted(allowed))}"
                )
            missing = [k for k in ("format", "metadata", *_REQUIRED) if k not in names]
            if missing:
                raise DemonstrationFileError(f"{p}: missing array(s) {missing}")
            arrays = {k: z[k] for k in names}
    except DemonstrationFileError:
        raise
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as e:
        raise DemonstrationFileError(f"{p}: not a readable NPZ file: {e}") from e
    fmt = arrays.pop("format")
    if fmt.shape != () or str(fmt) != _FORMAT_LINE:
        raise DemonstrationFileError(f"{p}: array 'format' is {fmt!r}; expected {_FORMAT_LINE!r}")
    try:
        meta = json.loads(str(arrays.pop("metadata")))
        metadata = DemoMetadata.from_dict(meta)
    except (json.JSONDecodeError, DemonstrationError, TypeError) as e:
        raise DemonstrationFileError(f"{p}: array 'metadata': {e}") from e
    for name, a in arrays.items():
        if a.dtype.kind not in "fiu":
            raise DemonstrationFileError(
                f"{p}: array {name!r} has dtype {a.dtype}; numbers are required"
            )
    try:
        return Demonstration(
            t=arrays["t"],
            position=arrays["position"],
            quat_wxyz=arrays["quat_wxyz"],
            joints=arrays.get("joints"),
            wrench=arrays.get("wrench"),
            metadata=metadata,
        )
    except SampleError as e:
        raise DemonstrationFileError(f"{p}: array {e.array!r}, sample {e.sample_index}: {e}") from e
    except DemonstrationError as e:
        raise DemonstrationFileError(f"{p}: {e}") from e
