"""Offscreen pictures of the cell: a MuJoCo renderer wrapper and a small PNG writer.

Offscreen rendering needs an OpenGL backend chosen *before* mujoco is imported:
``MUJOCO_GL=egl`` (GPU or Mesa EGL, works on this machine) or ``MUJOCO_GL=osmesa``.
Without one, :func:`make_renderer` raises :class:`~timbertwin.errors.RobotError` with
that advice, and tests skip.
"""

from __future__ import annotations

import os
import struct
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from timbertwin.errors import ConfigurationError, RobotError


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an (H, W, 3) uint8 RGB image as a PNG file; returns the path."""
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise ConfigurationError(f"image must be (H, W, 3) uint8, got {img.shape} {img.dtype}")
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data))
            + tag
            + data
            + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)
        )

    png = (
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
        + chunk(b"IDAT", zlib.compress(raw, 6))
        + chunk(b"IEND", b"")
    )
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_bytes(png)
    return p


def make_renderer(model: Any, width: int, height: int) -> Any:
    """A ``mujoco.Renderer``; RobotError with advice when no GL backend is available."""
    import mujoco

    if not (
        16 <= width <= model.vis.global_.offwidth and 16 <= height <= model.vis.global_.offheight
    ):
        raise ConfigurationError(
            f"render size must be within 16..{model.vis.global_.offwidth} x "
            f"16..{model.vis.global_.offheight} pixels, got {width} x {height}"
        )
    try:
        return mujoco.Renderer(model, height=height, width=width)
    except Exception as e:  # mujoco raises several types depending on the GL backend
        backend = os.environ.get("MUJOCO_GL", "<unset>")
        raise RobotError(
            f"offscreen rendering is not available (MUJOCO_GL={backend}): {e}. Set "
            f"MUJOCO_GL=egl (or osmesa) before Python starts, with the matching GL library"
        ) from e
