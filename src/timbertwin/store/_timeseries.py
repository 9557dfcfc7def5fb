"""Time series as bytes: a dict of numpy arrays <-> one ``.npz`` blob.

The ``.npz`` format (a zip of ``.npy`` files, numpy's own portable format) keeps every
array's dtype, shape and values bit for bit, reads back without pickle, and can be
opened by any numpy outside timbertwin. It is written uncompressed by default: float
trajectories hardly compress, and a ``(5000, 20)`` float64 array (800 kB) encodes in
about a millisecond.
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

from timbertwin.errors import ConfigurationError, StoreError

Timeseries = dict[str, NDArray[np.generic]]
"""Named arrays, e.g. ``{"t": (T,), "position": (T, 3), "quat_wxyz": (T, 4)}``."""


def check_timeseries(timeseries: Mapping[str, ArrayLike], *, where: str) -> Timeseries:
    """Convert the values to numpy arrays and check that they can be stored losslessly.

    Args:
        timeseries: a mapping from non-empty ``str`` names to array-likes of a numeric,
            bool or fixed-width string dtype (no Python objects).
        where: the name used in error messages.

    Returns:
        A new dict of numpy arrays (not copied when already arrays).

    Raises:
        ConfigurationError: not a mapping, a bad name, or an object dtype.
    """
    if not isinstance(timeseries, Mapping):
        raise ConfigurationError(
            f"{where} must be a dict of str -> array, got {type(timeseries).__name__}"
        )
    out: Timeseries = {}
    for name, values in timeseries.items():
        if not isinstance(name, str) or not name or "/" in name or name.startswith("."):
            raise ConfigurationError(
                f"{where}: array name {name!r} refused; names are non-empty str "
                "without '/' and not starting with '.'"
            )
        arr = np.asarray(values)
        if arr.dtype.hasobject or arr.dtype.kind not in "biufcSUmM":
            raise ConfigurationError(
                f"{where}[{name!r}]: dtype {arr.dtype} cannot be stored; "
                "allowed are numeric, bool, complex, fixed-width string and datetime dtypes"
            )
        out[name] = arr
    return out


def encode_timeseries(timeseries: Timeseries, *, compress: bool = False) -> bytes:
    """Pack checked arrays (see :func:`check_timeseries`) into ``.npz`` bytes.

    Written member by member (``<name>.npy`` in a zip, as :func:`numpy.savez` does) so
    that any array name is allowed, including ones such as ``"file"``.
    """
    buffer = io.BytesIO()
    method = zipfile.ZIP_DEFLATED if compress else zipfile.ZIP_STORED
    with zipfile.ZipFile(buffer, mode="w", compression=method, allowZip64=True) as archive:
        for name, arr in timeseries.items():
            with archive.open(f"{name}.npy", mode="w", force_zip64=True) as member:
                np.lib.format.write_array(member, np.asanyarray(arr), allow_pickle=False)
    return buffer.getvalue()


def decode_timeseries(blob: bytes, *, where: str) -> Timeseries:
    """Unpack ``.npz`` bytes into a dict of arrays, in the order they were stored.

    Raises:
        StoreError: the bytes are not a readable ``.npz`` archive.
    """
    if blob[:4] not in (b"PK\x03\x04", b"PK\x05\x06"):
        raise StoreError(f"{where}: stored time series is not an .npz archive")
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as archive:
            return {name: archive[name] for name in archive.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise StoreError(f"{where}: stored time series cannot be read ({exc})") from exc
