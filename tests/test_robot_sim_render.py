"""Offscreen pictures of the cell (skipped with a message where no GL backend exists)."""

from __future__ import annotations

import zlib
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from timbertwin.errors import ConfigurationError, RobotError  # noqa: E402
from timbertwin.robot import SimRobot  # noqa: E402
from timbertwin.robot.sim.render import write_png  # noqa: E402

pytestmark = pytest.mark.sim


def test_png_writer_round_trip(tmp_path: Path) -> None:
    img = np.zeros((4, 5, 3), np.uint8)
    img[1, 2] = (255, 10, 3)
    p = write_png(tmp_path / "x.png", img)
    data = p.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    i = data.index(b"IDAT")
    n = int.from_bytes(data[i - 4 : i], "big")
    raw = zlib.decompress(data[i + 4 : i + 4 + n])
    rows = np.frombuffer(raw, np.uint8).reshape(4, 1 + 5 * 3)
    assert np.all(rows[:, 0] == 0)
    np.testing.assert_array_equal(rows[:, 1:].reshape(4, 5, 3), img)
    with pytest.raises(ConfigurationError, match=r"\(H, W, 3\) uint8"):
        write_png(tmp_path / "y.png", np.zeros((4, 5)))


def test_render_the_cell(tmp_path: Path) -> None:
    with SimRobot() as robot:
        try:
            img = robot.render(160, 120)
        except RobotError as e:
            pytest.skip(f"no OpenGL backend for offscreen rendering: {e}")
        assert img.shape == (120, 160, 3)
        assert img.dtype == np.uint8
        assert img.std() > 10  # not a blank frame
        side = robot.render(160, 120, camera="side")
        assert not np.array_equal(img, side)
        with pytest.raises(ConfigurationError, match="unknown camera"):
            robot.render(160, 120, camera="nope")
        p = robot.save_render(tmp_path / "cell.png", 160, 120)
        assert p.stat().st_size > 1000
