"""Studs, grasping and applied wrenches of the simulated cell (part of ``SimRobot``).

Grasping: ``set_gripper(True)`` closes the fingers for ``ToolSpec.close_time_s`` and,
if the TCP is on the top face of a free stud (within ``grasp_tolerance_m`` of the face
and inside its outline), activates a stiff weld equality between the tool body and the
stud body at their current relative pose, so nothing jumps. MuJoCo 4.0.1 passes the
weld force into the flange force/torque sensor (``mj_rnePostConstraint`` includes
equality forces in ``cfrc_ext``; tested), so the sensor sees the stud's weight and the
contacts on the stud. ``set_gripper(False)`` deactivates the weld: the stud stays.
The fingers are visual only (no collision); the grippers' housings collide.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from timbertwin.errors import ConfigurationError, RobotError
from timbertwin.robot.sim.cell import check_stud_above_table
from timbertwin.spatial import FloatArray, Pose

if TYPE_CHECKING:
    from timbertwin.robot.sim.cell import SimSceneSpec
    from timbertwin.robot.sim.physics import CellIds


def _wrench(w: ArrayLike, name: str) -> FloatArray:
    a = np.array(w, dtype=np.float64)
    if a.shape != (6,) or not np.all(np.isfinite(a)):
        raise ConfigurationError(f"{name} must be 6 finite numbers [fx fy fz mx my mz], got {a}")
    return a


class SceneMixin:
    """Stud and gripper methods of :class:`~timbertwin.robot.sim.robot.SimRobot`."""

    cell: SimSceneSpec
    _model: Any
    _data: Any
    _ids: CellIds
    _grasped: str | None
    _operator: FloatArray
    _stud_wrench: dict[str, FloatArray]
    _free_drive: bool
    _discrete_dirty: bool

    def _need(self) -> Any:  # provided by SimRobot
        raise NotImplementedError

    def step_idle(self, duration_s: float, until_still: bool = False) -> None:
        raise NotImplementedError

    def _init_scene(self) -> None:
        self._finger_half_gap = self.cell.tool.finger_open_half_gap_m
        #: the stud the fingers are closing on or opening from while they move: their
        #: contact with it is the grasp, not a collision
        self._gripping: str | None = None
        self._operator_on = False

    # --- applied wrenches -------------------------------------------------------------
    def apply_operator_wrench(self, wrench_world_at_tcp: ArrayLike) -> None:
        """The simulated human's hand on the tool: ``[F, M]`` (6,) at the TCP, world frame.

        Stays applied (every tick) until changed; use zeros to let go. Meant for free
        drive; in position control the arm resists it like a real servo.
        """
        self._need()
        self._operator = _wrench(wrench_world_at_tcp, "wrench_world_at_tcp")
        self._operator_on = bool(np.any(self._operator))
        if not self._operator_on:
            self._data.xfrc_applied[self._ids.tool_body] = 0.0

    def apply_stud_wrench(self, name: str, wrench_world: ArrayLike) -> None:
        """A wrench ``[F, M]`` (6,) on a free stud at its origin, world frame (pull tests)."""
        self._need()
        self._stud_id(name, free=True)
        w = _wrench(wrench_world, "wrench_world")
        if np.any(w):
            self._stud_wrench[name] = w
        else:
            self._stud_wrench.pop(name, None)
            self._data.xfrc_applied[self._ids.stud_body[name]] = 0.0

    def _apply_external_wrenches(self) -> None:
        from timbertwin.robot.sim.physics import set_wrench_at

        d, ids = self._data, self._ids
        if self._operator_on:
            set_wrench_at(d, ids.tool_body, self._operator, d.site_xpos[ids.tcp_site])
        for name, w in self._stud_wrench.items():
            b = ids.stud_body[name]
            set_wrench_at(d, b, w, d.xpos[b])

    # --- studs ------------------------------------------------------------------------
    def stud_names(self) -> list[str]:
        """Names of the studs in the cell."""
        return [s.name for s in self.cell.studs]

    def _stud_id(self, name: str, free: bool = False) -> int:
        ids = self._ids
        if name not in ids.stud_body:
            raise ConfigurationError(f"no stud {name!r} in the cell; studs: {self.stud_names()}")
        if free and name not in ids.stud_qpos:
            raise ConfigurationError(f"stud {name!r} is fixed; this needs a free stud")
        return ids.stud_body[name]

    def stud_pose(self, name: str) -> Pose:
        """Ground-truth ``T_world_stud`` from the physics state."""
        d = self._need()
        self._stud_id(name)
        ids = self._ids
        if name in ids.stud_mocap:
            k = ids.stud_mocap[name]
            return Pose(d.mocap_pos[k], d.mocap_quat[k])
        a = ids.stud_qpos[name]
        return Pose(d.qpos[a : a + 3], d.qpos[a + 3 : a + 7])

    def stud_center_of_mass(self, name: str) -> FloatArray:
        """Ground-truth centre of mass (3,) [m] of a stud, world frame, from the physics.

        Not the stud's origin: a notch off the stud's centre (a crossing away from its
        middle) moves it along the stud, the channel cut from the bottom moves it up.
        """
        d = self._need()
        return np.asarray(d.xipos[self._stud_id(name)], dtype=np.float64).copy()

    def stud_contact_force(self, name: str) -> FloatArray:
        """The total contact force (3,) [N] on a stud from everything it touches, world
        frame, after the last physics step (a fixed stud too: what it pushes against)."""
        import mujoco

        d = self._need()
        m = self._model
        b = self._stud_id(name)
        total = np.zeros(3)
        f6 = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            b1, b2 = int(m.geom_bodyid[c.geom1]), int(m.geom_bodyid[c.geom2])
            if (b1 == b) == (b2 == b):
                continue
            mujoco.mj_contactForce(m, d, i, f6)
            f = c.frame.reshape(3, 3).T @ f6[:3]  # on geom2, along the normal from 1 to 2
            total += f if b2 == b else -f
        return total

    def set_stud_pose(self, name: str, T_world_stud: Pose) -> None:
        """Teleport a stud (a human realigning it); refused while it is grasped.

        Raises:
            RobotError: the stud is grasped. ConfigurationError: unknown stud, or the
                pose puts it into the table.
        """
        import mujoco

        d = self._need()
        self._stud_id(name)
        if not isinstance(T_world_stud, Pose):
            raise ConfigurationError("T_world_stud must be a Pose")
        if self._grasped == name:
            raise RobotError(f"stud {name!r} is grasped: open the gripper before moving it")
        if self.cell.table is not None:
            check_stud_above_table(self.cell.stud(name), self.cell.table, T_world_stud)
        ids = self._ids
        if name in ids.stud_mocap:
            k = ids.stud_mocap[name]
            d.mocap_pos[k] = T_world_stud.position
            d.mocap_quat[k] = T_world_stud.quat_wxyz
        else:
            a, v = ids.stud_qpos[name], ids.stud_dof[name]
            d.qpos[a : a + 3] = T_world_stud.position
            d.qpos[a + 3 : a + 7] = T_world_stud.quat_wxyz
            d.qvel[v : v + 6] = 0.0
        mujoco.mj_forward(self._model, d)
        self._discrete_dirty = True

    def _weld(self, e: int, p: FloatArray, q: FloatArray) -> None:
        """Activate weld equality ``e`` at the relative pose ``(p, q)`` (body2 in body1)."""
        m, d = self._model, self._data
        m.eq_data[e, 0:3] = 0.0
        m.eq_data[e, 3:6] = p
        m.eq_data[e, 6:10] = q
        m.eq_data[e, 10] = 1.0
        d.eq_active[e] = 1
        self._discrete_dirty = True

    def fix_stud(self, name: str) -> None:
        """Fix a free stud where it is now (a screw driven: a stiff weld to the world at
        its current pose, so nothing jumps). It stays fixed, also once the gripper opens."""
        from timbertwin.robot.sim.physics import relative_pose

        d = self._need()
        self._stud_id(name, free=True)
        self._weld(self._ids.fix[name], *relative_pose(d, 0, self._ids.stud_body[name]))

    def stud_is_fixed(self, name: str) -> bool:
        """True once :meth:`fix_stud` fixed this free stud."""
        d = self._need()
        self._stud_id(name, free=True)
        return bool(d.eq_active[self._ids.fix[name]])

    # --- gripper ----------------------------------------------------------------------
    def grasped_stud(self) -> str | None:
        """The name of the stud held by the gripper, or None."""
        self._need()
        return self._grasped

    def _stud_under_tcp(self) -> tuple[str, float] | None:
        """(name, half width along tool y) of a free stud whose top face holds the TCP."""
        d, ids = self._data, self._ids
        p_tcp = d.site_xpos[ids.tcp_site]
        y_tool = d.site_xmat[ids.tcp_site].reshape(3, 3)[:, 1]
        tol = self.cell.tool.grasp_tolerance_m
        for s in self.cell.studs:
            if s.fixed:
                continue
            T = self.stud_pose(s.name)
            p = T.inverse().transform_points(p_tcp)
            lo, hi = s.bounds_in_stud()
            inside = np.all(p[:2] >= lo[:2] - tol) and np.all(p[:2] <= hi[:2] + tol)
            if inside and abs(p[2] - hi[2]) <= tol:
                y_in_stud = np.abs(T.inverse().rotate_vectors(y_tool))
                half = float(0.5 * (hi - lo) @ y_in_stud)
                return s.name, half
        return None

    def _set_fingers(self, half_gap: float) -> None:
        for g, sgn in self._ids.fingers:
            self._model.geom_pos[g, 1] = sgn * (half_gap + 0.005)
        self._finger_half_gap = half_gap

    def _move_fingers(self, target: float) -> None:
        t_close = self.cell.tool.close_time_s
        start = self._finger_half_gap
        n = max(1, round(t_close / 0.002))
        for k in range(1, n + 1):
            self._set_fingers(start + (target - start) * k / n)
            self.step_idle(0.002)

    def release_stud_to(self, T_world_stud: Pose) -> None:
        """Open the gripper with the held stud set at ``T_world_stud`` first, in the same
        instant: a step that begins with its stud lying in the stock feed, not in the
        gripper (the cell hands it over at the start; this undoes the hand-over before
        the physics runs on). Nothing held: the gripper just opens.

        Raises:
            ConfigurationError: the pose puts the stud into the table.
        """
        d = self._need()
        name = self._grasped
        if name is not None:
            d.eq_active[self._ids.weld[name]] = 0
            self._grasped = None
            self._discrete_dirty = True
            self.set_stud_pose(name, T_world_stud)
        self.set_gripper(False)

    def set_gripper(self, closed: bool) -> None:
        """Close (and grasp the stud under the TCP, if any) or open (release), blocking."""
        from timbertwin.robot.sim.physics import relative_pose

        d = self._need()
        ids = self._ids
        if closed:
            if self._grasped is not None:
                return
            found = self._stud_under_tcp()
            self._gripping = found[0] if found else None
            try:
                self._move_fingers(found[1] if found else 0.005)
            finally:
                self._gripping = None
            if found is None:
                return
            name = found[0]
            self._weld(ids.weld[name], *relative_pose(d, ids.tool_body, ids.stud_body[name]))
            self._grasped = name
        else:
            released = self._grasped
            if released is not None:
                d.eq_active[ids.weld[released]] = 0
                self._grasped = None
                self._discrete_dirty = True
            self._gripping = released
            try:
                self._move_fingers(self.cell.tool.finger_open_half_gap_m)
            finally:
                self._gripping = None
