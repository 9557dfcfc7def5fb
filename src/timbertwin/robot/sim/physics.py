"""Small MuJoCo helpers of the cell: ids, wrenches on bodies, snapshots, health checks.

Everything that touches ``mjData`` fields by index lives here or in
:mod:`timbertwin.robot.sim.robot`; nothing above :class:`SimRobot` uses MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from timbertwin.spatial import FloatArray

_BAD_WARNINGS = (
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
)


@dataclass
class CellIds:
    """Indices into the compiled model of the cell."""

    tool_body: int
    tcp_site: int
    ft_site: int
    flange_site: int
    base_body: int
    stud_body: dict[str, int] = field(default_factory=dict)
    stud_qpos: dict[str, int] = field(default_factory=dict)  # free studs: qpos address
    stud_dof: dict[str, int] = field(default_factory=dict)
    stud_mocap: dict[str, int] = field(default_factory=dict)  # fixed studs
    weld: dict[str, int] = field(default_factory=dict)
    fix: dict[str, int] = field(default_factory=dict)  # free studs: their screw weld
    fingers: list[tuple[int, float]] = field(default_factory=list)  # (geom id, side sign)

    @classmethod
    def from_model(cls, m: Any, stud_names: list[str]) -> CellIds:
        ids = cls(
            tool_body=m.body("tool").id,
            tcp_site=m.site("tcp").id,
            ft_site=m.site("ft_sensor").id,
            flange_site=m.site("flange").id,
            base_body=m.body("ur_base").id,
        )
        for n in stud_names:
            b = m.body(f"stud_{n}").id
            ids.stud_body[n] = b
            if m.body_mocapid[b] >= 0:
                ids.stud_mocap[n] = int(m.body_mocapid[b])
            else:
                j = m.joint(f"stud_{n}_free").id
                ids.stud_qpos[n] = int(m.jnt_qposadr[j])
                ids.stud_dof[n] = int(m.jnt_dofadr[j])
                ids.weld[n] = m.equality(f"grasp_{n}").id
                ids.fix[n] = m.equality(f"fix_{n}").id
        for k in ("a", "b"):
            for side, sgn in (("l", 1.0), ("r", -1.0)):
                ids.fingers.append((m.geom(f"finger_{k}{side}").id, sgn))
        return ids


class Snapshot:
    """The state needed to undo a diverged step (MuJoCo resets ``mjData`` on bad qacc)."""

    def __init__(self, m: Any, d: Any) -> None:
        self.qpos = d.qpos.copy()
        self.qvel = d.qvel.copy()
        self.ctrl = d.ctrl.copy()
        self.mocap_pos = d.mocap_pos.copy()
        self.mocap_quat = d.mocap_quat.copy()
        self.eq_active = d.eq_active.copy()
        self.time = float(d.time)

    def save(self, d: Any) -> None:
        """Save the fast-changing state (every tick)."""
        np.copyto(self.qpos, d.qpos)
        np.copyto(self.qvel, d.qvel)
        self.time = float(d.time)

    def save_discrete(self, d: Any) -> None:
        """Save what only changes on events: targets, mocap poses, active welds."""
        np.copyto(self.ctrl, d.ctrl)
        np.copyto(self.mocap_pos, d.mocap_pos)
        np.copyto(self.mocap_quat, d.mocap_quat)
        np.copyto(self.eq_active, d.eq_active)

    def restore(self, m: Any, d: Any) -> None:
        """Put the saved state back with zero velocities and recompute derived fields."""
        d.qpos[:] = self.qpos
        d.qvel[:] = 0.0
        d.mocap_pos[:] = self.mocap_pos
        d.mocap_quat[:] = self.mocap_quat
        d.eq_active[:] = self.eq_active
        d.qacc_warmstart[:] = 0.0
        d.time = self.time
        d.ctrl[:] = self.ctrl
        mujoco.mj_forward(m, d)


def warning_count(d: Any) -> int:
    """Total count of the divergence warnings (bad qacc / qvel / qpos)."""
    return sum(int(d.warning[w].number) for w in _BAD_WARNINGS)


def cross3(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cross product of two 3-vectors (much faster than ``np.cross`` for one pair)."""
    a0, a1, a2 = float(a[0]), float(a[1]), float(a[2])
    b0, b1, b2 = float(b[0]), float(b[1]), float(b[2])
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def external_wrench_at(m: Any, d: Any, bodies: list[int], point_world: FloatArray) -> FloatArray:
    """Sum of MuJoCo's ``cfrc_ext`` over ``bodies`` as ``[F, M]`` (6,) about ``point_world``.

    ``cfrc_ext`` (contacts, equality constraints, ``xfrc_applied``; not gravity) is a
    ``[torque, force]`` about the subtree centre of mass of each body's root, world
    frame; forces between two listed bodies cancel. Needs ``mj_rnePostConstraint``
    (run by ``mj_step`` because the model has force/torque sensors).
    """
    roots = [int(m.body_rootid[b]) for b in bodies]
    return np.array(external_wrench_list(d, bodies, roots, point_world.tolist()))


def external_wrench_list(
    d: Any, bodies: list[int], roots: list[int], point_world: list[float]
) -> list[float]:
    """:func:`external_wrench_at` on floats; ``roots[i]`` is ``body_rootid[bodies[i]]``."""
    cfrc = d.cfrc_ext
    com = d.subtree_com
    px, py, pz = point_world
    fx = fy = fz = mx = my = mz = 0.0
    for b, root in zip(bodies, roots, strict=True):
        tx, ty, tz, f0, f1, f2 = cfrc[b].tolist()
        cx, cy, cz = com[root].tolist()
        a0, a1, a2 = cx - px, cy - py, cz - pz
        fx += f0
        fy += f1
        fz += f2
        mx += tx + (a1 * f2 - a2 * f1)
        my += ty + (a2 * f0 - a0 * f2)
        mz += tz + (a0 * f1 - a1 * f0)
    return [fx, fy, fz, mx, my, mz]


def set_wrench_at(d: Any, body: int, wrench_world: FloatArray, point_world: FloatArray) -> None:
    """``xfrc_applied`` of ``body`` so that it equals ``wrench_world`` [F, M] at a point."""
    f = wrench_world[:3]
    d.xfrc_applied[body, :3] = f
    d.xfrc_applied[body, 3:] = wrench_world[3:] + cross3(point_world - d.xipos[body], f)


def body_pose(d: Any, body: int) -> tuple[FloatArray, FloatArray]:
    """``(position (3,), quat_wxyz (4,))`` of a body from the last forward pass."""
    return d.xpos[body].copy(), d.xquat[body].copy()


def relative_pose(d: Any, body1: int, body2: int) -> tuple[FloatArray, FloatArray]:
    """Pose of body2 in the frame of body1: ``(position (3,), quat_wxyz (4,))``."""
    R1 = d.xmat[body1].reshape(3, 3)
    p = R1.T @ (d.xpos[body2] - d.xpos[body1])
    q1c = np.zeros(4)
    mujoco.mju_negQuat(q1c, d.xquat[body1])
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, q1c, d.xquat[body2])
    return p, q
