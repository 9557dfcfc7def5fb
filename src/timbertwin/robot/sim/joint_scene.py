"""A minimal MuJoCo scene for one cross-lap joint, without the robot.

The receiving stud R is fixed with the joint frame J at the world origin. The inserted
stud I is a free body, driven by a stiff but compliant 6-D spring-damper from its own
origin towards a moving target pose (a stand-in for a force-compliant robot holding
it), with its weight compensated (as a robot would). Contact forces between the studs
are read out every step. Contact parameters as in docs/joint.md ("Scene").
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.joint_path import InsertionPath
from timbertwin.errors import ConfigurationError
from timbertwin.robot.sim.geoms import DEFAULT_SOLIMP, DEFAULT_SOLREF, geoms_xml
from timbertwin.spatial import FloatArray, Pose, quat_conj, quat_mul, rotvec_from_quat_wxyz


@dataclass(frozen=True)
class JointSceneConfig:
    """Physics and drive parameters of :class:`JointScene`.

    Attributes:
        friction: sliding friction coefficient wood on wood.
        solref, solimp: contact softness (docs/joint.md).
        timestep_s: physics step [s].
        kp_n_m: translational spring stiffness [N/m].
        kd_n_s_m: translational damping [N s/m].
        kr_nm_rad: rotational spring stiffness [N m/rad].
        dr_nm_s_rad: rotational damping [N m s/rad].
        gravity_compensation: cancel I's weight while it is driven (not when released).
    """

    friction: float = 0.4
    solref: tuple[float, float] = DEFAULT_SOLREF
    solimp: tuple[float, float, float, float, float] = DEFAULT_SOLIMP
    timestep_s: float = 0.001
    kp_n_m: float = 5000.0
    kd_n_s_m: float = 130.0
    kr_nm_rad: float = 20.0
    dr_nm_s_rad: float = 0.2
    gravity_compensation: bool = True

    def __post_init__(self) -> None:
        for name in ("friction", "timestep_s", "kp_n_m", "kd_n_s_m", "kr_nm_rad", "dr_nm_s_rad"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0.0):
                raise ConfigurationError(f"JointSceneConfig.{name} must be >= 0, got {v}")
        if not 0.0 < self.timestep_s <= 0.005:
            raise ConfigurationError("JointSceneConfig.timestep_s must be in (0, 0.005] s")


@dataclass(frozen=True, eq=False)
class SceneTrace:
    """What a run recorded, one row per physics step.

    Attributes:
        t: time (T,) [s].
        position, quat_wxyz: I's pose in J, (T, 3) [m] and (T, 4).
        target_position: the drive's target position (T, 3) [m] (NaN when released).
        contact_force: total force (T, 3) [N] that R exerts on I, in J.
        drive_force: the spring-damper force (T, 3) [N] on I (without gravity compensation).
        n_contacts: number of R-I contacts (T,).
    """

    t: FloatArray
    position: FloatArray
    quat_wxyz: FloatArray
    target_position: FloatArray
    contact_force: FloatArray
    drive_force: FloatArray
    n_contacts: np.ndarray

    @property
    def peak_contact_force_n(self) -> float:
        """Largest magnitude of the total contact force [N]."""
        return float(np.max(np.linalg.norm(self.contact_force, axis=1)))

    @property
    def peak_drive_force_n(self) -> float:
        """Largest magnitude of the drive force [N]."""
        return float(np.max(np.linalg.norm(self.drive_force, axis=1)))

    def final_pose(self) -> Pose:
        """I's last pose in J."""
        return Pose(self.position[-1], self.quat_wxyz[-1])


def joint_scene_xml(joint: CrossLapJoint, config: JointSceneConfig) -> str:
    """MJCF of the scene: R fixed at ``T_joint_receiving``, I a free body named ``inserted``."""
    fr = (config.friction, 0.005, 0.0001)
    a_r, g_r = geoms_xml(
        joint.receiving_pieces(),
        prefix="R_",
        rgba=(0.76, 0.6, 0.42, 1.0),
        friction=fr,
        solref=config.solref,
        solimp=config.solimp,
    )
    a_i, g_i = geoms_xml(
        joint.inserted_pieces(),
        prefix="I_",
        rgba=(0.55, 0.7, 0.85, 1.0),
        friction=fr,
        solref=config.solref,
        solimp=config.solimp,
    )
    T = joint.T_joint_receiving
    pos = " ".join(f"{v:.9g}" for v in T.position)
    return f"""<mujoco model="cross_lap_joint">
  <option timestep="{config.timestep_s}" cone="elliptic" impratio="10" integrator="implicitfast"/>
  <visual><global offwidth="1280" offheight="960"/></visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="1 1 1" rgb2="0.82 0.86 0.9"
      width="32" height="32"/>
{a_r}
{a_i}
  </asset>
  <worldbody>
    <light pos="0.3 -0.4 0.8" dir="-0.3 0.4 -0.8" diffuse="0.8 0.8 0.8"/>
    <light pos="-0.4 0.3 0.6" dir="0.4 -0.3 -0.6" diffuse="0.4 0.4 0.4"/>
    <body name="receiving" pos="{pos}">
{g_r}
    </body>
    <body name="inserted">
      <freejoint name="inserted_free"/>
{g_i}
    </body>
  </worldbody>
</mujoco>"""


class JointScene:
    """R fixed, I free and driven by a 6-D spring-damper; contact forces read out.

    Args:
        joint: the joint.
        config: physics and drive parameters.
    """

    def __init__(self, joint: CrossLapJoint, config: JointSceneConfig | None = None) -> None:
        self.joint = joint
        self.config = config or JointSceneConfig()
        self.model = mujoco.MjModel.from_xml_string(joint_scene_xml(joint, self.config))
        self.data = mujoco.MjData(self.model)
        self._body = self.model.body("inserted").id
        self._qadr = self.model.jnt_qposadr[self.model.joint("inserted_free").id]
        self._dadr = self.model.jnt_dofadr[self.model.joint("inserted_free").id]
        self._mass = float(self.model.body_subtreemass[self._body])
        r_body = self.model.body("receiving").id
        gb = self.model.geom_bodyid
        self._i_geoms = {g for g in range(self.model.ngeom) if gb[g] == self._body}
        self._r_geoms = {g for g in range(self.model.ngeom) if gb[g] == r_body}
        self._f6 = np.zeros(6)

    @property
    def mass_kg(self) -> float:
        """I's mass [kg]."""
        return self._mass

    def reset(self, T_joint_inserted: Pose) -> None:
        """Place I at rest at ``T_joint_inserted``."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[self._qadr : self._qadr + 3] = T_joint_inserted.position
        self.data.qpos[self._qadr + 3 : self._qadr + 7] = T_joint_inserted.quat_wxyz
        mujoco.mj_forward(self.model, self.data)

    def pose(self) -> Pose:
        """I's current pose in J."""
        q = self.data.qpos
        return Pose(q[self._qadr : self._qadr + 3], q[self._qadr + 3 : self._qadr + 7])

    def contact_force(self) -> tuple[FloatArray, int]:
        """Total force (3,) [N] that R exerts on I (in J), and the number of contacts."""
        total = np.zeros(3)
        n = 0
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            in2 = c.geom2 in self._i_geoms
            if not (
                (in2 and c.geom1 in self._r_geoms)
                or (c.geom1 in self._i_geoms and c.geom2 in self._r_geoms)
            ):
                continue
            mujoco.mj_contactForce(self.model, self.data, i, self._f6)
            f = c.frame.reshape(3, 3).T @ self._f6[:3]  # on geom2, along normal 1 -> 2
            total += f if in2 else -f
            n += 1
        return total, n

    def step(
        self, target: Pose | None, force_ext: FloatArray | None = None
    ) -> tuple[FloatArray, FloatArray, int]:
        """One physics step.

        Args:
            target: the drive's target ``T_joint_inserted``; ``None`` releases I
                (gravity and contact only).
            force_ext: extra force (3,) [N] applied at I's origin, in J.

        Returns:
            ``(drive_force (3,) [N], contact_force (3,) [N], n_contacts)`` after the step.
        """
        m, d, cfg = self.model, self.data, self.config
        d.qfrc_applied[:] = 0.0
        p = d.xpos[self._body].copy()
        drive = np.zeros(3)
        if target is not None:
            vel = np.zeros(6)
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, self._body, vel, 0)
            w, v = vel[:3], vel[3:]
            drive = cfg.kp_n_m * (target.position - p) - cfg.kd_n_s_m * v
            q_err = quat_mul(target.quat_wxyz, quat_conj(d.xquat[self._body]))
            torque = cfg.kr_nm_rad * rotvec_from_quat_wxyz(q_err) - cfg.dr_nm_s_rad * w
            mujoco.mj_applyFT(m, d, drive, torque, p, self._body, d.qfrc_applied)
            if cfg.gravity_compensation:
                g = -self._mass * m.opt.gravity
                mujoco.mj_applyFT(
                    m, d, g, np.zeros(3), d.xipos[self._body], self._body, d.qfrc_applied
                )
        if force_ext is not None:
            mujoco.mj_applyFT(
                m, d, np.asarray(force_ext, float), np.zeros(3), p, self._body, d.qfrc_applied
            )
        mujoco.mj_step(m, d)
        fc, n = self.contact_force()
        return drive, fc, n

    def run(
        self,
        target_at: Callable[[float], Pose | None],
        duration_s: float,
        force_at: Callable[[float], FloatArray | None] | None = None,
    ) -> SceneTrace:
        """Step for ``duration_s`` with the target (and external force) given per time."""
        n = round(duration_s / self.config.timestep_s)
        t0 = float(self.data.time)
        rec = {k: np.zeros((n, 3)) for k in ("pos", "tgt", "fc", "fd")}
        quat = np.zeros((n, 4))
        ncon = np.zeros(n, dtype=np.int64)
        for k in range(n):
            t = float(self.data.time) - t0
            target = target_at(t)
            fd, fc, nc = self.step(target, None if force_at is None else force_at(t))
            rec["pos"][k] = self.data.qpos[self._qadr : self._qadr + 3]
            quat[k] = self.data.qpos[self._qadr + 3 : self._qadr + 7]
            rec["tgt"][k] = np.nan if target is None else target.position
            rec["fc"][k], rec["fd"][k], ncon[k] = fc, fd, nc
        times = np.asarray(t0 + self.config.timestep_s * np.arange(1, n + 1), dtype=np.float64)
        return SceneTrace(times, rec["pos"], quat, rec["tgt"], rec["fc"], rec["fd"], ncon)

    def follow(self, path: InsertionPath, duration_s: float, settle_s: float = 0.3) -> SceneTrace:
        """Drive I along ``path`` (u linear in time) over ``duration_s``, then hold the end."""
        if duration_s <= 0.0 or settle_s < 0.0:
            raise ConfigurationError("follow: duration_s must be > 0 and settle_s >= 0")

        def target_at(t: float) -> Pose:
            return path.pose_at(min(1.0, t / duration_s))

        return self.run(target_at, duration_s + settle_s)
