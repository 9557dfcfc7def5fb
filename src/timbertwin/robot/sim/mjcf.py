"""The MJCF of the cell, generated from a :class:`~.cell.SimSceneSpec` (nothing is downloaded).

The arm is built from the UR10e DH table (:mod:`timbertwin.robot.ur10e`): one body per
link whose frame is DH frame ``i-1`` turned by ``q_i`` about its z axis; the fixed part
``Tz(d_i) Tx(a_i) Rx(alpha_i)`` places the next body, so MuJoCo's ``qpos`` are the DH
angles and the ``flange`` site is DH frame 6. Inertials come from the UR table (masses,
centres of mass) with cylinder estimates of the inertias. Collision geoms are capsules /
cylinders / boxes; collision filtering:

==========  =========  ============  ===========================================
geoms       contype    conaffinity   collides with
==========  =========  ============  ===========================================
arm, tool   2          1             table and studs (never each other)
table, studs 1         3             arm, tool, studs
visual      0          0             nothing (fingers, floor, legs, markers)
==========  =========  ============  ===========================================

Contact as in docs/joint.md ("Scene"): margin 0, ``solref 0.004 1``, ``solimp 0.95 0.99 0.0005
0.5 2``, elliptic cones, ``impratio 10``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull as _QHull

from timbertwin.design.geometry import Box, ConvexPiece
from timbertwin.robot import ur10e
from timbertwin.robot.sim.cell import Fixture, SceneStud, SimSceneSpec, TableSpec
from timbertwin.robot.sim.geoms import piece_xml
from timbertwin.spatial import FloatArray, Pose, quat_wxyz_from_axis_angle

#: Position-actuator stiffness [N·m/rad] and damping [N·m·s/rad] per joint.
JOINT_KP = (20000.0, 20000.0, 10000.0, 2000.0, 2000.0, 2000.0)
JOINT_KV = (600.0, 600.0, 300.0, 30.0, 30.0, 30.0)
#: Reflected rotor inertia [kg m^2] (estimates; they also keep the stiff servo stable).
JOINT_ARMATURE = (2.0, 2.0, 1.0, 0.15, 0.15, 0.15)
#: Passive joint damping [N·m·s/rad] (always on, also in free drive).
JOINT_DAMPING = (2.0, 2.0, 1.0, 0.2, 0.2, 0.2)

_ARM = 'contype="2" conaffinity="1"'
_ENV = 'contype="1" conaffinity="3"'
_VIS = 'contype="0" conaffinity="0"'
_ARM_RGBA = "0.75 0.78 0.8 1"
_JOINT_RGBA = "0.2 0.45 0.7 1"


def f(values: object) -> str:
    """Space-separated numbers for an XML attribute."""
    return " ".join(f"{float(v):.10g}" for v in np.ravel(np.asarray(values, dtype=float)))


def _rx(alpha: float) -> FloatArray:
    return quat_wxyz_from_axis_angle(np.array([1.0, 0.0, 0.0]), alpha)


def _cyl(p0: tuple[float, ...], p1: tuple[float, ...], r: float, rgba: str, name: str = "") -> str:
    n = f'name="{name}" ' if name else ""
    return (
        f'<geom {n}type="cylinder" fromto="{f(p0)} {f(p1)}" size="{r}" rgba="{rgba}" '
        f'{_ARM} group="1"/>'
    )


# Collision / visual geometry of each link, in DH frame i [m] (UR10e-like sizes).
_LINK_GEOMS: tuple[tuple[str, ...], ...] = (
    (  # link 1: shoulder housing around the joint-2 axis (z1)
        _cyl((0, 0, -0.075), (0, 0, 0.23), 0.075, _JOINT_RGBA),
    ),
    (  # link 2: upper arm tube (offset 0.176 along z), elbow housing
        _cyl((0.575, 0, 0.176), (0.04, 0, 0.176), 0.054, _ARM_RGBA),
        _cyl((0, 0, 0.0), (0, 0, 0.23), 0.062, _JOINT_RGBA),
    ),
    (  # link 3: forearm tube (offset 0.039), wrist-1 housing
        _cyl((0.52, 0, 0.039), (0.03, 0, 0.039), 0.045, _ARM_RGBA),
        _cyl((0, 0, 0.0), (0, 0, 0.13), 0.047, _JOINT_RGBA),
    ),
    (  # link 4: wrist-2 housing (z4) and its cap towards wrist 1 (-y4)
        _cyl((0, 0, -0.055), (0, 0, 0.055), 0.046, _JOINT_RGBA),
        _cyl((0, -0.06, 0), (0, 0, 0), 0.046, _JOINT_RGBA),
    ),
    (  # link 5: wrist-3 housing (z5) and its cap towards wrist 2 (+y5)
        _cyl((0, 0, -0.055), (0, 0, 0.045), 0.046, _JOINT_RGBA),
        _cyl((0, 0.06, 0), (0, 0, 0), 0.046, _JOINT_RGBA),
    ),
    (  # link 6: the flange
        _cyl((0, 0, -0.02), (0, 0, 0.0), 0.045, "0.3 0.3 0.3 1"),
    ),
)
# link 1 also carries the vertical base-joint housing, in its body frame (z = joint 1 axis)
_LINK1_BODY_GEOM = _cyl((0, 0, 0.03), (0, 0, 0.13), 0.075, _JOINT_RGBA)


def _inertial(i: int) -> str:
    """``<inertial>`` of link i (0-based) in its body frame (DH frame i-1 turned by q_i)."""
    a, d, al = ur10e.DH_A_M[i], ur10e.DH_D_M[i], ur10e.DH_ALPHA_RAD[i]
    fixed = Pose([a, 0.0, d], _rx(al))
    com = fixed.transform_points(ur10e.LINK_COM_M[i])
    return (
        f'<inertial pos="{f(com)}" quat="{f(fixed.quat_wxyz)}" mass="{ur10e.LINK_MASS_KG[i]}" '
        f'diaginertia="{f(ur10e.LINK_INERTIA_DIAG[i])}"/>'
    )


def arm_xml(spec: SimSceneSpec) -> str:
    """The UR10e body tree with the tool, as MJCF (inside ``<worldbody>``)."""
    lim = ur10e.JOINT_LIMITS_RAD
    inner = tool_xml(spec)
    for i in reversed(range(6)):
        a, d, al = ur10e.DH_A_M[i], ur10e.DH_D_M[i], ur10e.DH_ALPHA_RAD[i]
        body = [
            f'<body name="link{i + 1}" gravcomp="1">',
            _inertial(i),
            f'<joint name="joint{i + 1}" type="hinge" axis="0 0 1" range="{f(lim[i])}" '
            f'armature="{JOINT_ARMATURE[i]}" damping="{JOINT_DAMPING[i]}" '
            f'actuatorgravcomp="true"/>',
        ]
        if i == 0:
            body.append(_LINK1_BODY_GEOM)
        body.append(f'<frame pos="{f([a, 0, d])}" quat="{f(_rx(al))}">')
        body.extend(_LINK_GEOMS[i])
        if i == 5:
            body.append('<site name="flange" size="0.005" rgba="1 0 0 1" group="3"/>')
        body.append(inner)
        body.append("</frame>")
        body.append("</body>")
        inner = "\n".join(body)
    return "\n".join(
        [
            f'<body name="ur_base" pos="{f(spec.base_pose.position)}" '
            f'quat="{f(spec.base_pose.quat_wxyz)}">',
            _cyl((0, 0, 0.0), (0, 0, 0.09), 0.095, _ARM_RGBA, "base_housing"),
            inner,
            "</body>",
        ]
    )


def tool_xml(spec: SimSceneSpec) -> str:
    """The tool body at the flange (DH frame 6): adapter, beam, two grippers, F/T site."""
    t = spec.tool
    z = t.tcp_offset_m
    sx = 0.5 * t.gripper_spacing_m
    beam_half_x = sx + 0.04
    top = 0.13  # adapter top / beam bottom [m]
    body = [
        '<body name="tool" gravcomp="1">',
        f'<inertial pos="{f(t.com_m)}" mass="{t.mass_kg}" '
        f'diaginertia="{f(_box_inertia(t.mass_kg, (beam_half_x, 0.05, z / 2)))}"/>',
        '<site name="ft_sensor" size="0.01" rgba="0 1 0 1" group="3"/>',
        f'<site name="tcp" pos="0 0 {z}" size="0.006" rgba="1 0 0 1" group="3"/>',
        f'<geom name="tool_adapter" type="box" size="0.03 0.03 {top / 2 - 0.005}" '
        f'pos="0 0 {top / 2 + 0.005}" rgba="0.25 0.25 0.28 1" {_ARM} group="1"/>',
        f'<geom name="tool_beam" type="box" size="{beam_half_x} 0.025 0.015" '
        f'pos="0 0 {top + 0.015}" rgba="0.55 0.57 0.6 1" {_ARM} group="1"/>',
    ]
    housing_bottom = z - 0.004  # 4 mm above the TCP: a grasped stud never touches it
    h_half = 0.5 * (housing_bottom - top - 0.03)
    for k, x in (("a", -sx), ("b", sx)):
        body.append(
            f'<geom name="gripper_{k}" type="box" size="0.025 0.05 {h_half}" '
            f'pos="{x} 0 {top + 0.03 + h_half}" rgba="0.15 0.15 0.17 1" {_ARM} group="1"/>'
        )
        for side, sgn in (("l", 1.0), ("r", -1.0)):
            y = sgn * (t.finger_open_half_gap_m + 0.005)
            body.append(
                f'<geom name="finger_{k}{side}" type="box" size="0.015 0.005 0.03" '
                f'pos="{x} {y} {z}" rgba="0.8 0.3 0.1 1" {_VIS} group="2"/>'
            )
    body.append("</body>")
    return "\n".join(body)


def _box_inertia(m: float, h: tuple[float, float, float]) -> tuple[float, float, float]:
    x, y, z = (2 * v for v in h)
    return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)


def _piece_volume(p: ConvexPiece) -> float:
    if isinstance(p, Box):
        return float(8.0 * np.prod(p.half_extents_m))
    return float(_QHull(p.vertices_m).volume)


def stud_xml(stud: SceneStud) -> tuple[str, list[str]]:
    """``(body element, mesh assets)`` of a stud: a free body, or a mocap body if fixed."""
    vols = [_piece_volume(p) for p in stud.pieces]
    total = sum(vols)
    p = stud.pose
    head = f'<body name="stud_{stud.name}" pos="{f(p.position)}" quat="{f(p.quat_wxyz)}"'
    lines = [head + (' mocap="true">' if stud.fixed else ">")]
    if not stud.fixed:
        lines.append(f'<freejoint name="stud_{stud.name}_free"/>')
    assets: list[str] = []
    for k, (piece, v) in enumerate(zip(stud.pieces, vols, strict=True)):
        attrs = (
            f'{_ENV} friction="{stud.friction} 0.005 0.0001" solref="{f(stud.solref)}" '
            f'solimp="{f(stud.solimp)}" margin="0" rgba="{f(stud.rgba)}" group="0"'
        )
        if not stud.fixed:
            attrs += f' mass="{stud.mass_kg * v / total:.10g}"'
        g, a = piece_xml(piece, f"stud_{stud.name}_{k}", attrs)
        lines.append(g)
        if a:
            assets.append(a)
    lines.append("</body>")
    return "\n".join(lines), assets


def _lookat_xyaxes(pos: FloatArray, target: FloatArray) -> str:
    fwd = target - pos
    fwd = fwd / np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right = right / np.linalg.norm(right)
    up = np.cross(right, fwd)
    return f(np.concatenate([right, up]))


def fixture_xml(fx: Fixture) -> str:
    """A static body ``fixture_<name>`` with the fixture's boxes and cylinders."""
    attrs = (
        f'{_ENV} friction="{fx.friction} 0.005 0.0001" solref="0.004 1" '
        f'solimp="0.95 0.99 0.0005 0.5 2" margin="0" rgba="{f(fx.rgba)}" group="0"'
    )
    lines = [f'<body name="fixture_{fx.name}">']
    for b in fx.boxes:
        lines.append(
            f'<geom type="box" size="{f(b.half_extents_m)}" pos="{f(b.pose.position)}" '
            f'quat="{f(b.pose.quat_wxyz)}" {attrs}/>'
        )
    for p0, p1, r in fx.cylinders:
        lines.append(f'<geom type="cylinder" fromto="{f(p0)} {f(p1)}" size="{r}" {attrs}/>')
    lines.append("</body>")
    return "\n".join(lines)


def _table_xml(tb: TableSpec | None) -> str:
    if tb is None:
        return ""
    cx, cy = tb.center_xy_m
    hx, hy = 0.5 * tb.size_xy_m[0], 0.5 * tb.size_xy_m[1]
    legs = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            legs.append(
                f'<geom type="box" size="0.03 0.03 {(tb.height_m - tb.thickness_m) / 2}" '
                f'pos="{cx + sx * (hx - 0.06)} {cy + sy * (hy - 0.06)} '
                f'{-(tb.height_m + tb.thickness_m) / 2}" rgba="0.3 0.3 0.32 1" {_VIS}/>'
            )
    return f"""<geom name="table_top" type="box" size="{hx} {hy} {tb.thickness_m / 2}"
   pos="{cx} {cy} {-tb.thickness_m / 2}" rgba="0.62 0.6 0.56 1" {_ENV} margin="0"
   friction="{tb.friction} 0.005 0.0001" solref="0.004 1" solimp="0.95 0.99 0.0005 0.5 2"/>
  {"".join(legs)}"""


def cell_xml(spec: SimSceneSpec) -> str:
    """The complete MJCF of the cell."""
    tb = spec.table
    if tb is not None:
        cx, cy = tb.center_xy_m
        floor_z = -tb.height_m
    else:  # the cameras look at the robot's work space in front of its base
        cx, cy = (spec.base_pose @ Pose((0.0, 0.6, 0.0))).position[:2]
        floor_z = -0.85
    studs = [stud_xml(s) for s in spec.studs]
    assets = [a for _, al in studs for a in al]
    st = spec.stock_pose
    target = np.array([cx, cy, 0.2])
    cam_over = np.array([cx + 1.9, cy - 1.7, 1.4])
    cam_side = np.array([cx - 0.2, cy - 2.4, 0.9])
    welds = "\n".join(
        f'<weld name="grasp_{s.name}" body1="tool" body2="stud_{s.name}" active="false" '
        f'solref="0.002 1" solimp="0.99 0.999 0.0001 0.5 2"/>\n'
        f'<weld name="fix_{s.name}" body1="world" body2="stud_{s.name}" active="false" '
        f'solref="0.002 1" solimp="0.99 0.999 0.0001 0.5 2"/>'
        for s in spec.studs
        if not s.fixed
    )
    acts = "\n".join(
        f'<position name="act{i + 1}" joint="joint{i + 1}" kp="{JOINT_KP[i]}" '
        f'kv="{JOINT_KV[i]}" ctrlrange="{f(ur10e.JOINT_LIMITS_RAD[i])}" '
        f'forcerange="{-ur10e.MAX_JOINT_TORQUE_NM[i]} {ur10e.MAX_JOINT_TORQUE_NM[i]}"/>'
        for i in range(6)
    )
    stock_yaw = 2 * math.atan2(st.quat_wxyz[3], st.quat_wxyz[0])
    return f"""<mujoco model="timbertwin_cell">
<compiler angle="radian" autolimits="true"/>
<option timestep="{spec.timestep_s}" integrator="implicitfast" cone="elliptic" impratio="10"/>
<visual>
  <global offwidth="1920" offheight="1440"/>
  <quality shadowsize="4096"/>
  <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
</visual>
<asset>
  <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.83 0.85" rgb2="0.74 0.75 0.77"
   width="512" height="512"/>
  <material name="floor" texture="grid" texrepeat="8 8" reflectance="0.05"/>
  <texture name="sky" type="skybox" builtin="gradient" rgb1="0.95 0.96 0.98" rgb2="0.7 0.75 0.8"
   width="256" height="256"/>
  {"".join(assets)}
</asset>
<worldbody>
  <light name="sun" pos="{cx} {cy} 3" dir="0 0.3 -1" diffuse="0.6 0.6 0.6" castshadow="true"/>
  <geom name="floor" type="plane" size="4 4 0.1" pos="{cx} {cy} {floor_z}" material="floor"
   {_VIS}/>
  {_table_xml(tb)}
  {"".join(fixture_xml(fx) for fx in spec.fixtures)}
  <geom name="stock_marker" type="box" size="0.3 0.06 0.0005" pos="{f(st.position[:2])} 0.0005"
   euler="0 0 {stock_yaw}" rgba="0.2 0.6 0.3 0.5" {_VIS} group="2"/>
  <camera name="overview" pos="{f(cam_over)}" xyaxes="{_lookat_xyaxes(cam_over, target)}"
   fovy="45"/>
  <camera name="side" pos="{f(cam_side)}" xyaxes="{_lookat_xyaxes(cam_side, target)}" fovy="45"/>
  {arm_xml(spec)}
  {"".join(s for s, _ in studs)}
</worldbody>
<equality>
{welds}
</equality>
<actuator>
{acts}
</actuator>
<sensor>
  <force name="ft_force" site="ft_sensor"/>
  <torque name="ft_torque" site="ft_sensor"/>
</sensor>
</mujoco>
"""
