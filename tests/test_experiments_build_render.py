"""Pictures of a build from an as-built plan (skipped where no GL backend exists)."""

from __future__ import annotations

import math
import struct
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from timbertwin.design.frames import frame_dict  # noqa: E402
from timbertwin.errors import ConfigurationError, RobotError  # noqa: E402
from timbertwin.experiments.build_render import render_build  # noqa: E402
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle  # noqa: E402

pytestmark = pytest.mark.sim

W, H = 200, 150
_Z = np.array([0.0, 0.0, 1.0])


def _stud(name: str, xy: tuple[float, float], yaw: float, step: int, status: str) -> dict[str, Any]:
    design = Pose([xy[0], xy[1], 0.03], quat_wxyz_from_axis_angle(_Z, yaw))
    true = Pose([xy[0] + 0.002, xy[1] - 0.001, 0.03], quat_wxyz_from_axis_angle(_Z, yaw + 0.01))
    built = status == "done"
    return {
        "name": name,
        "length_m": 0.6,
        "width_m": 0.06,
        "height_m": 0.06,
        "T_world_stud": frame_dict(design),
        "as_built": {
            "step": step,
            "status": status,
            "measured": built,
            **(
                {"T_world_stud": frame_dict(true), "T_world_stud_true": frame_dict(true)}
                if built
                else {}
            ),
        },
    }


def _as_built() -> dict[str, Any]:
    studs = [
        _stud("A", (-0.35, 0.35), 0.0, 0, "done"),
        _stud("B", (0.3, -0.1), 0.0, 1, "done"),
        _stud("C", (-0.3, -0.3), 0.4, 2, "failed"),
    ]
    return {
        "schema": "timbertwin.assembly_plan",
        "cell": {
            "robots": [
                {
                    "name": "r1",
                    "T_world_base": frame_dict(Pose([0.0, 0.75, 0.0])),
                    "T_world_feed": frame_dict(Pose([0.6, 0.6, 0.03])),
                }
            ],
            "tables_m": [[-0.8, -0.8, 0.8, 1.0]],
            "table_height_m": 0.0,
        },
        "studs": studs,
        "steps": [
            {"index": i, "stud": s["name"], "robot": "r1", "mode": "place"}
            for i, s in enumerate(studs)
        ],
    }


def _read_png(path: Path) -> np.ndarray:
    """RGB pixels of a PNG written by ``write_png`` (8-bit RGB, filter 0 on every row)."""
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", data[16:24])
    i = data.index(b"IDAT")
    n = int.from_bytes(data[i - 4 : i], "big")
    rows = np.frombuffer(zlib.decompress(data[i + 4 : i + 4 + n]), np.uint8).reshape(h, 1 + 3 * w)
    assert np.all(rows[:, 0] == 0)
    rgb: np.ndarray = rows[:, 1:].reshape(h, w, 3)
    return rgb


def _project(scene: Path, camera: str, points: np.ndarray) -> np.ndarray:
    """Pixel (column, row) of world points in a camera of the written scene."""
    model = mujoco.MjModel.from_xml_path(str(scene))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    cam = model.camera(camera).id
    R = data.cam_xmat[cam].reshape(3, 3)  # columns: camera x (right), y (up), z (backwards)
    q = (points - data.cam_xpos[cam]) @ R
    focal = 0.5 * H / math.tan(math.radians(model.cam_fovy[cam]) / 2)
    u = 0.5 * W + focal * q[:, 0] / -q[:, 2]
    v = 0.5 * H - focal * q[:, 1] / -q[:, 2]
    return np.stack([u, v], axis=1).round().astype(int)


def _render(tmp_path: Path, **kwargs: Any) -> dict[str, Path]:
    try:
        return render_build(_as_built(), tmp_path, width=W, height=H, **kwargs)
    except RobotError as e:
        pytest.skip(f"no OpenGL backend for offscreen rendering: {e}")


def test_a_picture_per_step_and_view_in_which_the_new_stud_appears(tmp_path: Path) -> None:
    paths = _render(tmp_path)
    for stem in ("step_01", "step_02", "step_03", "final"):
        for view in ("overview", "top"):
            p = paths[f"{stem}_{view}"]
            assert p == tmp_path / f"{stem}_{view}.png" and p.exists()
            assert struct.unpack(">II", p.read_bytes()[16:24]) == (W, H)
    assert paths["build_scene"].exists()
    try:
        import PIL  # noqa: F401
    except ImportError:
        pass
    else:
        assert paths["build_top"].suffix == ".gif" and paths["build_top"].exists()

    top = {k: _read_png(paths[f"{k}_top"]).astype(int) for k in ("step_01", "step_02", "step_03")}
    assert top["step_01"].std() > 10  # not a blank frame
    # points on stud B's top face beyond the tool's beam (0.28 m long, along the stud)
    T_b = Pose([0.302, -0.101, 0.03], quat_wxyz_from_axis_angle(_Z, 0.01))
    along = np.array([[x, 0.0, 0.03] for x in (-0.26, -0.22, -0.18, 0.18, 0.22, 0.26)])
    uv = _project(paths["build_scene"], "top", T_b.transform_points(along))
    assert np.all((uv >= 0) & (uv < [W, H]))

    def px(img: np.ndarray) -> np.ndarray:
        return np.asarray(img[uv[:, 1], uv[:, 0]])

    changed = np.abs(px(top["step_02"]) - px(top["step_01"])).sum(axis=1) > 40
    assert changed.sum() >= 4, (px(top["step_01"]), px(top["step_02"]))
    blue = px(top["step_02"])  # the stud of the step is highlighted ...
    assert (blue[:, 2] > blue[:, 0] + 40).sum() >= 4, blue
    wood = px(top["step_03"])  # ... and wood-coloured once the next step is shown
    assert (wood[:, 0] > wood[:, 2] + 40).sum() >= 4, wood
    # the overview changes too between the steps
    o1, o2 = (_read_png(paths[f"step_0{k}_overview"]).astype(int) for k in (1, 2))
    assert (np.abs(o2 - o1).sum(axis=2) > 40).sum() > 50


def test_only_the_finished_structure_without_every_step(tmp_path: Path) -> None:
    paths = _render(tmp_path, every_step=False)
    assert set(paths) == {"final_overview", "final_top", "build_scene"}
    assert not list(tmp_path.glob("step_*"))


def test_a_plan_without_studs_or_a_bad_size_is_refused(tmp_path: Path) -> None:
    plan = _as_built()
    with pytest.raises(ConfigurationError, match="width must be an integer"):
        render_build(plan, tmp_path, width=8)
    with pytest.raises(ConfigurationError, match="non-empty 'studs'"):
        render_build({**plan, "studs": []}, tmp_path)
    plan["studs"][0]["length_m"] = -1.0
    with pytest.raises(ConfigurationError, match="stud 'A': length_m must be a number > 0"):
        render_build(plan, tmp_path)
