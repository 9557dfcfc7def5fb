"""Pictures of a truss build, step by step, from the as-built plan.

:func:`render_build` reads the file that ``timbertwin assemble`` writes (the plan's
JSON with each stud's ``as_built``, :mod:`timbertwin.twin.as_built`) and renders, with
MuJoCo offscreen, one picture per step and view, an animated GIF per view and the
finished structure. Frame ``k`` (from 1) shows the cell after plan step ``k``:

* the tables (``cell.tables_m`` at ``cell.table_height_m``) and, for each robot, the
  project's UR10e (:func:`timbertwin.robot.sim.mjcf.arm_xml`, the simulated cell's arm
  and tool) at ``T_world_base``; the robot of step ``k`` holds the stud at its release
  pose (``T_world_stud @ T_stud_tcp`` of the step, closed-form IK; at the design frame
  for a failed step; the ready pose if out of reach), the others wait in
  :data:`~timbertwin.robot.ur10e.READY_JOINTS_RAD`;
* every stud built by step ``k`` as a box (``length_m`` along stud x, ``width_m``,
  ``height_m``) at its true as-built frame, the stud of step ``k`` in :data:`HIGHLIGHT_RGBA`;
* the studs not built yet as grey transparent ghosts at their design frames, and a stud
  whose step failed as a red ghost from that step on.

A stud counts as built if its status is ``done`` or ``assisted``; its frame is
``T_world_stud_true``, else the measured ``T_world_stud``, else the design frame (a
stud placed by a person may have no record). The studs are plain boxes: the cross-lap
notches are not drawn, so crossing studs overlap. No shadows: transparent ghosts
would cast them, and they double the time of a software-rendered frame.

Pillow (installed with matplotlib, the ``plot`` extra) is optional: with it each frame
gets a caption (``step 3 (stud S02) | done | ur10e_b, place``) and a GIF is written per
view; without it only the PNGs are written, without captions. Rendering needs an
OpenGL backend chosen before mujoco is imported (``MUJOCO_GL=egl``), see
:mod:`timbertwin.robot.sim.render`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from timbertwin.design.frames import frame_from_dict
from timbertwin.design.plan import step_label
from timbertwin.errors import ConfigurationError, TimbertwinError, UnreachableError
from timbertwin.robot import ur10e
from timbertwin.robot.sim.cell import SimSceneSpec, ToolSpec
from timbertwin.robot.sim.mjcf import arm_xml, f
from timbertwin.robot.sim.render import make_renderer, write_png
from timbertwin.spatial import FloatArray, Pose

#: The views, as camera names in the scene: a corner overview and a top view.
VIEWS = ("overview", "top")
#: Colours (RGBA): built studs, the stud of the frame's step, not-built ghosts, failed.
WOOD_RGBA = (0.85, 0.68, 0.45, 1.0)
HIGHLIGHT_RGBA = (0.15, 0.45, 0.95, 1.0)
GHOST_RGBA = (0.55, 0.58, 0.62, 0.22)
FAILED_RGBA = (0.9, 0.15, 0.1, 0.45)
#: Statuses of a stud that is in the structure.
BUILT_STATUSES = ("done", "assisted")
#: Floor to table top [m] when the world frame is on the table top (visual only).
TABLE_LEGS_M = 0.85
#: Seconds per step frame and for the finished structure in the GIFs.
GIF_STEP_S = 0.7
GIF_FINAL_S = 2.5

_HIDDEN_GROUP = 5  # geom group switched off in the renderer: a geom not drawn in a frame
_FOVY_DEG = 40.0
_TABLE_THICKNESS_M = 0.04


@dataclass(frozen=True, eq=False)
class _Stud:
    name: str
    half_m: tuple[float, float, float]
    design: Pose
    built: Pose | None  # the as-built frame, None if not in the structure
    step: int | None  # 0-based plan step that placed it
    status: str


@dataclass(frozen=True, eq=False)
class _Robot:
    name: str
    T_world_base: Pose
    T_world_feed: Pose | None


@dataclass(frozen=True, eq=False)
class _Step:
    index: int
    stud: str
    robot: str
    mode: str
    T_stud_tcp: Pose | None


def _frame(d: Any, what: str) -> Pose:
    if not isinstance(d, Mapping):
        raise ConfigurationError(f"{what} must be a frame (origin, x_axis, y_axis), got {d!r}")
    try:
        return frame_from_dict(d)
    except TimbertwinError as e:
        raise ConfigurationError(f"{what}: {e}") from e


def _size(stud: Mapping[str, Any], key: str) -> float:
    v = stud.get(key)
    if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0):
        raise ConfigurationError(
            f"stud {stud.get('name')!r}: {key} must be a number > 0 [m], got {v!r}"
        )
    return float(v)


def _studs(as_built: Mapping[str, Any]) -> list[_Stud]:
    raw = as_built.get("studs")
    if not isinstance(raw, Sequence) or not raw:
        raise ConfigurationError("the as-built plan needs a non-empty 'studs' list")
    out = []
    for s in raw:
        if not isinstance(s, Mapping) or not isinstance(s.get("name"), str):
            raise ConfigurationError(f"every stud needs a 'name' (a string), got {s!r}")
        name = s["name"]
        half = tuple(0.5 * _size(s, k) for k in ("length_m", "width_m", "height_m"))
        design = _frame(s.get("T_world_stud"), f"stud {name!r}: T_world_stud")
        ab = s.get("as_built") or {}
        if not isinstance(ab, Mapping):
            raise ConfigurationError(f"stud {name!r}: as_built must be an object, got {ab!r}")
        status = str(ab.get("status", "pending"))
        built = None
        if status in BUILT_STATUSES:
            key = next((k for k in ("T_world_stud_true", "T_world_stud") if ab.get(k)), None)
            built = design if key is None else _frame(ab[key], f"stud {name!r}: as_built.{key}")
        step = ab.get("step")
        hx, hy, hz = half
        out.append(
            _Stud(name, (hx, hy, hz), design, built, None if step is None else int(step), status)
        )
    names = [s.name for s in out]
    if len(set(names)) != len(names):
        raise ConfigurationError(f"stud names must be unique, got {names}")
    return out


def _robots(cell: Mapping[str, Any]) -> list[_Robot]:
    raw = cell.get("robots", [])
    if not isinstance(raw, Sequence):
        raise ConfigurationError("cell.robots must be a list")
    out = []
    for r in raw:
        if not isinstance(r, Mapping) or not isinstance(r.get("name"), str) or not r["name"]:
            raise ConfigurationError(f"every robot needs a 'name', got {r!r}")
        n = r["name"]
        feed = r.get("T_world_feed")
        out.append(
            _Robot(
                n,
                _frame(r.get("T_world_base"), f"robot {n!r}: T_world_base"),
                None if feed is None else _frame(feed, f"robot {n!r}: T_world_feed"),
            )
        )
    return out


def _steps(as_built: Mapping[str, Any], studs: Sequence[_Stud]) -> list[_Step]:
    known = {s.name for s in studs}
    out: list[_Step] = []
    for st in as_built.get("steps", []) or []:
        if not isinstance(st, Mapping) or st.get("stud") not in known:
            raise ConfigurationError(f"a step must name one of the studs {sorted(known)}: {st!r}")
        tcp = st.get("T_stud_tcp")
        out.append(
            _Step(
                int(st.get("index", len(out))),
                str(st["stud"]),
                str(st.get("robot", "")),
                str(st.get("mode", "")),
                None if tcp is None else _frame(tcp, f"step {st.get('index')}: T_stud_tcp"),
            )
        )
    return sorted(out, key=lambda s: s.index)


def _tables(cell: Mapping[str, Any]) -> list[tuple[float, float, float, float]]:
    out: list[tuple[float, float, float, float]] = []
    for t in cell.get("tables_m", []) or []:
        try:
            x0, y0, x1, y1 = (float(v) for v in t)
        except (TypeError, ValueError):
            raise ConfigurationError(f"a table is [x0, y0, x1, y1] in m, got {t!r}") from None
        if not (x1 > x0 and y1 > y0):
            raise ConfigurationError(f"a table needs x1 > x0 and y1 > y0, got {t!r}")
        out.append((x0, y0, x1, y1))
    return out


def _tool_offset_m(as_built: Mapping[str, Any]) -> float:
    for where in (as_built.get("cell", {}), as_built.get("design", {})):
        v = where.get("tool_offset_m") if isinstance(where, Mapping) else None
        if isinstance(v, int | float) and v >= 0.1:
            return float(v)
    return ToolSpec().tcp_offset_m


def _stud_corners(s: _Stud, T: Pose) -> FloatArray:
    signs = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    return T.transform_points(signs * np.array(s.half_m))


def _camera(points: FloatArray, fwd: FloatArray, up_hint: FloatArray, aspect: float) -> str:
    """Attributes of a camera looking along ``fwd`` that sees all ``points`` (90 % of the
    field): the target is the centre of their bounds, the distance the smallest that
    fits them (points in front of the target need more room, those behind less)."""
    fwd = fwd / np.linalg.norm(fwd)
    right = np.cross(fwd, up_hint)
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    c = 0.5 * (points.min(axis=0) + points.max(axis=0))
    q = points - c
    tan_v = 0.9 * math.tan(math.radians(_FOVY_DEG) / 2)
    tan_h = tan_v * aspect
    depth = q @ fwd
    dist = max(
        float(np.max(np.abs(q @ right) / tan_h - depth)),
        float(np.max(np.abs(q @ up) / tan_v - depth)),
        float(np.max(-depth)) + 0.5,  # everything in front of the camera
    )
    pos = c - dist * fwd
    return f'pos="{f(pos)}" xyaxes="{f(np.concatenate([right, up]))}" fovy="{_FOVY_DEG}"'


def build_scene_xml(as_built: Mapping[str, Any], width: int = 960, height: int = 640) -> str:
    """The MJCF of the build scene, without the robots (see :func:`_compile`).

    Every stud has two bodies: ``built_<name>`` at its as-built frame (only for studs in
    the structure) and ``ghost_<name>`` at its design frame, each with one box geom of the
    same name; a frame shows or hides them through their geom group and colour.
    Cameras: ``overview`` (from the corner at -x, -y) and ``top``.
    """
    cell = as_built.get("cell", {})
    if not isinstance(cell, Mapping):
        raise ConfigurationError("the as-built plan's 'cell' must be an object")
    studs = _studs(as_built)
    robots = _robots(cell)
    tables = _tables(cell)
    z_top = float(cell.get("table_height_m", 0.0))
    z_floor = z_top - TABLE_LEGS_M if z_top < 0.5 else 0.0

    geoms = []
    for i, (x0, y0, x1, y1) in enumerate(tables):
        cx, cy, hx, hy = (x0 + x1) / 2, (y0 + y1) / 2, (x1 - x0) / 2, (y1 - y0) / 2
        rgba = "0.64 0.62 0.58 1" if i % 2 == 0 else "0.58 0.56 0.52 1"
        geoms.append(
            f'<geom name="table_{i}" type="box" size="{hx - 0.003:.6g} {hy - 0.003:.6g} '
            f'{_TABLE_THICKNESS_M / 2}" pos="{cx:.6g} {cy:.6g} {z_top - _TABLE_THICKNESS_M / 2}"'
            f' rgba="{rgba}"/>'
        )
        leg_half = (z_top - _TABLE_THICKNESS_M - z_floor) / 2
        if leg_half > 0:
            for sx in (-1, 1):
                for sy in (-1, 1):
                    geoms.append(
                        f'<geom type="box" size="0.03 0.03 {leg_half:.6g}" '
                        f'pos="{cx + sx * (hx - 0.08):.6g} {cy + sy * (hy - 0.08):.6g} '
                        f'{z_floor + leg_half:.6g}" rgba="0.3 0.3 0.32 1"/>'
                    )
    for r in robots:
        if r.T_world_feed is not None:
            p = r.T_world_feed
            geoms.append(
                f'<geom name="feed_{r.name}" type="box" size="0.3 0.06 0.001" '
                f'pos="{f(p.position[:2])} {z_top + 0.001}" quat="{f(p.quat_wxyz)}" '
                f'rgba="0.2 0.6 0.3 0.6"/>'
            )
    bodies = []
    for s in studs:
        size = f(s.half_m)
        for kind, T in (("ghost", s.design), ("built", s.built)):
            if T is None:
                continue
            bodies.append(
                f'<body name="{kind}_{s.name}" pos="{f(T.position)}" quat="{f(T.quat_wxyz)}">'
                f'<geom name="{kind}_{s.name}" type="box" size="{size}" '
                f'rgba="{f(GHOST_RGBA if kind == "ghost" else WOOD_RGBA)}" '
                f'group="{_HIDDEN_GROUP}"/></body>'
            )

    # what the cameras must see: all studs, the robots' bases and their reach upwards
    pts = [_stud_corners(s, s.design) for s in studs]
    pts += [_stud_corners(s, s.built) for s in studs if s.built is not None]
    flange_ready = ur10e.forward_kinematics(ur10e.READY_JOINTS_RAD).position
    for r in robots:
        b = r.T_world_base.position
        pts.append(b + np.array([[dx, dy, 0.0] for dx in (-0.3, 0.3) for dy in (-0.3, 0.3)]))
        pts.append(r.T_world_base.transform_points(flange_ready[None, :]))
    all_pts = np.concatenate(pts)
    aspect = width / height
    above = np.vstack(  # the arms stand up to about 1 m above their base
        [all_pts] + [r.T_world_base.position + np.array([0.0, 0.0, 1.0]) for r in robots]
    )
    over = _camera(above, np.array([1.0, 1.0, -0.9]), np.array([0.0, 0.0, 1.0]), aspect)
    top = _camera(all_pts, np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0]), aspect)
    c = 0.5 * (all_pts.min(axis=0) + all_pts.max(axis=0))
    floor_half = 0.5 * float(np.max(all_pts.max(axis=0) - all_pts.min(axis=0))) + 6.0

    return f"""<mujoco model="timbertwin_build">
<compiler angle="radian" autolimits="true"/>
<option><flag contact="disable" gravity="disable"/></option>
<visual>
  <global offwidth="{max(width, 16)}" offheight="{max(height, 16)}"/>
  <quality shadowsize="2048" offsamples="4"/>
  <headlight ambient="0.3 0.3 0.3" diffuse="0.25 0.25 0.25" specular="0.05 0.05 0.05"/>
</visual>
<asset>
  <texture name="grid" type="2d" builtin="checker" rgb1="0.84 0.85 0.87" rgb2="0.77 0.78 0.8"
   width="512" height="512"/>
  <material name="floor" texture="grid" texrepeat="12 12" reflectance="0.0"/>
  <texture name="sky" type="skybox" builtin="gradient" rgb1="0.96 0.97 0.99" rgb2="0.75 0.79 0.84"
   width="256" height="256"/>
</asset>
<worldbody>
  <light name="sun" pos="{f(c + np.array([1.0, -1.5, 6.0]))}" dir="{f([-0.3, 0.5, -1.0])}"
   directional="true" diffuse="0.35 0.35 0.35" castshadow="false"/>
  <geom name="floor" type="plane" size="{floor_half:.4g} {floor_half:.4g} 0.1"
   pos="{c[0]:.6g} {c[1]:.6g} {z_floor:.6g}" material="floor"/>
  <camera name="overview" {over}/>
  <camera name="top" {top}/>
  {"".join(geoms)}
  {"".join(bodies)}
</worldbody>
</mujoco>
"""


def _compile(as_built: Mapping[str, Any], width: int, height: int) -> tuple[Any, Any]:
    """``(MjSpec, MjModel)``: the scene of :func:`build_scene_xml` with each robot's UR10e
    (the simulated cell's arm and tool) attached with the prefix ``<robot name>/``."""
    import mujoco

    spec = mujoco.MjSpec.from_string(build_scene_xml(as_built, width, height))
    tool = ToolSpec(tcp_offset_m=_tool_offset_m(as_built))
    for r in _robots(as_built.get("cell", {})):
        arm = arm_xml(SimSceneSpec(base_pose=r.T_world_base, studs=(), tool=tool))
        child = mujoco.MjSpec.from_string(
            f'<mujoco><compiler angle="radian" autolimits="true"/><worldbody>{arm}'
            f"</worldbody></mujoco>"
        )
        spec.worldbody.add_frame().attach_body(child.body("ur_base"), f"{r.name}/", "")
    return spec, spec.compile()


def _holding_joints(robot: _Robot, T_world_tcp: Pose, tcp_offset_m: float) -> FloatArray:
    """Joints of ``robot`` with its TCP at ``T_world_tcp`` (nearest the ready pose), or
    the ready pose if that is out of reach."""
    T_base_flange = robot.T_world_base.inverse() @ T_world_tcp @ Pose([0.0, 0.0, -tcp_offset_m])
    try:
        return ur10e.inverse_kinematics(T_base_flange, q_near=ur10e.READY_JOINTS_RAD)
    except UnreachableError:
        return ur10e.READY_JOINTS_RAD


class _Scene:
    """The compiled build scene and what one frame shows (:meth:`show`)."""

    def __init__(
        self,
        model: Any,
        studs: Sequence[_Stud],
        robots: Mapping[str, _Robot],
        steps: Sequence[_Step],
        tcp_offset_m: float,
    ) -> None:
        import mujoco

        self.model, self.data = model, mujoco.MjData(model)
        self.studs, self.robots, self.tcp_offset_m = list(studs), dict(robots), tcp_offset_m
        self.qadr = {
            name: [int(model.joint(f"{name}/joint{i + 1}").qposadr[0]) for i in range(6)]
            for name in robots
        }
        self.geom = {
            (kind, s.name): int(model.geom(f"{kind}_{s.name}").id)
            for s in studs
            for kind in ("ghost", "built")
            if kind == "ghost" or s.built is not None
        }
        of_plan = {st.stud: st.index for st in steps}
        self.step = {s.name: s.step if s.step is not None else of_plan.get(s.name) for s in studs}

    def show(self, upto: int | None, active: _Step | None) -> None:
        """The studs after plan step index ``upto`` (None: the finished structure), the
        robot of ``active`` holding its stud, the other robots in the ready pose."""
        import mujoco

        m = self.model
        for s in self.studs:
            k = self.step[s.name]
            tried = upto is None or (k is not None and k <= upto)
            built = s.built is not None and tried
            g = self.geom[("ghost", s.name)]
            m.geom_group[g] = _HIDDEN_GROUP if built else 0
            m.geom_rgba[g] = FAILED_RGBA if tried and s.status == "failed" else GHOST_RGBA
            if s.built is not None:
                b = self.geom[("built", s.name)]
                m.geom_group[b] = 0 if built else _HIDDEN_GROUP
                hot = active is not None and active.stud == s.name
                m.geom_rgba[b] = HIGHLIGHT_RGBA if hot else WOOD_RGBA
        for adr in self.qadr.values():
            self.data.qpos[adr] = ur10e.READY_JOINTS_RAD
        if active is not None and active.robot in self.robots:
            s = next(x for x in self.studs if x.name == active.stud)
            T_stud = s.built if s.built is not None else s.design
            T_stud_tcp = active.T_stud_tcp or Pose([0.0, 0.0, s.half_m[2]], [0.0, 1.0, 0.0, 0.0])
            q = _holding_joints(self.robots[active.robot], T_stud @ T_stud_tcp, self.tcp_offset_m)
            self.data.qpos[self.qadr[active.robot]] = q
        mujoco.mj_forward(m, self.data)


def _caption(image: np.ndarray, text: str, pil: Any) -> np.ndarray:
    from PIL import ImageDraw, ImageFont

    im = pil.fromarray(image)
    h = im.height
    size = max(10, h // 30)
    try:
        font: Any = ImageFont.load_default(size=size)
    except (TypeError, OSError):  # Pillow < 10.1 or without FreeType
        font = ImageFont.load_default()
    draw = ImageDraw.Draw(im, "RGBA")
    pad = max(3, size // 3)
    _, _, x1, y1 = draw.textbbox((pad, pad), text, font=font)
    draw.rectangle((0, 0, x1 + pad, y1 + pad), fill=(20, 22, 26, 170))
    draw.text((pad, pad), text, fill=(255, 255, 255, 255), font=font)
    return np.asarray(im.convert("RGB"))


def _pillow() -> Any:
    try:
        from PIL import Image
    except ImportError:
        return None
    return Image


def render_build(
    as_built: Mapping[str, Any],
    out_dir: Path,
    *,
    width: int = 960,
    height: int = 640,
    every_step: bool = True,
) -> dict[str, Path]:
    """Render the build of an as-built plan, step by step, into ``out_dir``.

    Args:
        as_built: the as-built plan's JSON data (``as_built-*.json`` of ``timbertwin
            assemble``); a plain plan renders too (no stud built, all ghosts).
        out_dir: directory for the files (created).
        width, height: image size [pixels], 16..4096 each.
        every_step: True: a picture per plan step and view plus a GIF per view; False:
            only the finished structure.

    Returns:
        Paths by file stem: ``step_01_overview``, ``step_01_top``, ... (step numbers
        from 1, zero-padded to the width of the last), ``final_overview``,
        ``final_top`` (PNG), ``build_overview``, ``build_top`` (GIF, only with Pillow and
        ``every_step``), and ``build_scene`` (the MJCF of the scene, ``build_scene.xml``,
        with the robots attached; joint angles zero).

    Raises:
        ConfigurationError: a malformed plan (naming the field) or a bad image size.
        RobotError: no OpenGL backend for offscreen rendering.
    """
    import mujoco

    for n, v in (("width", width), ("height", height)):
        if isinstance(v, bool) or not isinstance(v, int) or not 16 <= v <= 4096:
            raise ConfigurationError(f"{n} must be an integer in 16..4096 pixels, got {v!r}")
    if not isinstance(as_built, Mapping):
        raise ConfigurationError(f"as_built must be the plan's JSON object, got {type(as_built)}")
    studs = _studs(as_built)
    robots = {r.name: r for r in _robots(as_built.get("cell", {}))}
    steps = _steps(as_built, studs) if every_step else []
    tcp_offset_m = _tool_offset_m(as_built)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    spec, model = _compile(as_built, width, height)
    scene = _Scene(model, studs, robots, steps, tcp_offset_m)
    pil = _pillow()
    option = mujoco.MjvOption()
    option.geomgroup[:] = 1
    option.geomgroup[_HIDDEN_GROUP] = 0
    option.sitegroup[:] = 0
    paths: dict[str, Path] = {}
    frames: dict[str, list[np.ndarray]] = {v: [] for v in VIEWS}
    digits = max(2, len(str(max((st.index + 1 for st in steps), default=1))))
    renderer = make_renderer(model, width, height)
    try:

        def shoot(stem: str, caption: str) -> None:
            for view in VIEWS:
                renderer.update_scene(scene.data, camera=view, scene_option=option)
                img = np.ascontiguousarray(renderer.render())
                if pil is not None:
                    img = _caption(img, caption, pil)
                paths[f"{stem}_{view}"] = write_png(out / f"{stem}_{view}.png", img)
                frames[view].append(img)

        for st in steps:
            s = next(x for x in studs if x.name == st.stud)
            who = ", ".join(v for v in (st.robot, st.mode) if v)
            scene.show(st.index, st)
            shoot(
                f"step_{st.index + 1:0{digits}d}",
                f"{step_label(st.index, st.stud)} | {s.status}" + (f" | {who}" if who else ""),
            )
        scene.show(None, None)
        missing = [s.name for s in studs if s.built is None]
        n_built = len(studs) - len(missing)
        shoot(
            "final",
            f"as built: {n_built} of {len(studs)} studs"
            + (f" | not built: {', '.join(missing)}" if missing else ""),
        )
    finally:
        renderer.close()
    if pil is not None and steps:
        for view in VIEWS:
            imgs = [  # fast octree palettes, no dithering: a third of the time and size
                pil.fromarray(a).quantize(
                    colors=256, method=pil.Quantize.FASTOCTREE, dither=pil.Dither.NONE
                )
                for a in frames[view]
            ]
            p = out / f"build_{view}.gif"
            ms = [round(GIF_STEP_S * 1000)] * (len(imgs) - 1) + [round(GIF_FINAL_S * 1000)]
            imgs[0].save(p, save_all=True, append_images=imgs[1:], duration=ms, loop=0)
            paths[f"build_{view}"] = p
    xml = out / "build_scene.xml"
    xml.write_text(spec.to_xml(), encoding="utf-8")
    paths["build_scene"] = xml
    return paths
