"""Learning a skill from a demonstration: preprocessing, fit, reproduction check.

One path for ``timbertwin learn`` and the twin's ``learn`` service
(:class:`~timbertwin.twin.skill_services.LearnService`):

1. **preprocess** (:class:`Preprocessing`): optionally resample onto a uniform grid
   (:func:`~timbertwin.demo.resample`), then a zero-phase low-pass
   (:func:`~timbertwin.demo.lowpass`). Both are off by default, so a clean
   demonstration learns exactly as it always did;
2. **fit** the Cartesian DMP (eqs. 3–8) to the preprocessed demonstration;
3. **check the reproduction**: the DMP's rollout against the demonstration *as
   recorded* (before preprocessing), at the recording's own sample times
   (:func:`reproduction_error`), and the recording's last pose against the goal that
   the joint (its parameters and its pose ``T_world_joint``) defines
   (:func:`goal_mismatch`).

The DMP learns accelerations from the samples, so white sensor noise is amplified by
``1 / dt^2``: 0.3 mm of noise at 250 Hz gives a skill that misses the demonstration
by tens of millimetres. :data:`REPRODUCTION_BOUND` turns that into a refusal;
:data:`GOAL_MISMATCH_BOUND` catches a joint pose that does not belong to the
demonstration (for instance the world origin).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from timbertwin.demo import Demonstration, lowpass, resample
from timbertwin.dmp import CartesianDMP
from timbertwin.errors import ConfigurationError, SkillError
from timbertwin.spatial import FloatArray, Pose, quat_angle, quat_slerp
from timbertwin.twin.skill import Skill, joint_params, tcp_goal_for_joint

if TYPE_CHECKING:
    from timbertwin.design.joint import CrossLapJoint


@dataclass(frozen=True, kw_only=True)
class Preprocessing:
    """What is done to a demonstration before the DMP is fitted.

    Attributes:
        resample_hz: resample onto a uniform grid at this rate [Hz]
            (:func:`~timbertwin.demo.resample`, linear); ``None``: keep the samples.
        lowpass_hz: zero-phase Butterworth cut-off [Hz] (:func:`~timbertwin.demo.lowpass`),
            applied after resampling; needs a uniform time step; ``None``: no filter.
        lowpass_order: Butterworth order (effective order twice that, forwards and back).
    """

    resample_hz: float | None = None
    lowpass_hz: float | None = None
    lowpass_order: int = 2

    def __post_init__(self) -> None:
        for name in ("resample_hz", "lowpass_hz"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0.0):
                raise ConfigurationError(f"Preprocessing.{name} must be > 0 or None, got {v!r}")

    @property
    def is_identity(self) -> bool:
        return self.resample_hz is None and self.lowpass_hz is None

    def apply(self, demo: Demonstration) -> Demonstration:
        """The preprocessed demonstration (the same object when nothing is to be done)."""
        out = demo if self.resample_hz is None else resample(demo, self.resample_hz)
        if self.lowpass_hz is not None:
            out = lowpass(out, self.lowpass_hz, order=self.lowpass_order)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "resample_hz": self.resample_hz,
            "lowpass_hz": self.lowpass_hz,
            "lowpass_order": self.lowpass_order,
        }


@dataclass(frozen=True)
class ReproductionBound:
    """Largest accepted difference between a skill's rollout and its demonstration.

    Attributes:
        rms_position_mm: RMS of the TCP position error [mm].
        max_position_mm: largest TCP position error [mm].
        max_angle_deg: largest TCP orientation error [deg].
    """

    rms_position_mm: float
    max_position_mm: float
    max_angle_deg: float


#: The reproduction bound. Chosen on the tuning set of ``benchmarks/learn_noise.py``
#: (which prints it): the demonstration of ``timbertwin teach --seed 0`` and a
#: minimum-jerk demonstration (8 s between 0.5 s holds), each at 250 Hz with white
#: noise of 0.3 mm per axis and 0.3 mrad per rotation axis, noise seeds 0, 1, 2. Clean,
#: they learn to 0.12 / 0.00 mm RMS (0.43 / 0.00 mm max, 0.07 / 0.00 deg); noisy and
#: not preprocessed, to 31-90 mm RMS (>= 84 mm max, >= 5.8 deg); noisy with
#: ``lowpass_hz`` 5 or 10, to at most 1.61 mm RMS, 4.8 mm max, 0.59 deg (against the
#: noisy recording, whose own noise is 0.52 mm RMS). Each limit sits about 2x above
#: the preprocessed cases and 4-10x below the refused ones.
REPRODUCTION_BOUND = ReproductionBound(rms_position_mm=3.0, max_position_mm=10.0, max_angle_deg=1.5)


@dataclass(frozen=True)
class GoalMismatchBound:
    """Largest accepted distance between the recording's last pose and the joint's goal.

    Attributes:
        position_mm: [mm]. angle_deg: [deg].
    """

    position_mm: float
    angle_deg: float


#: A hand-measured joint pose is off by millimetres; the taught demonstrations end
#: within 0.2 mm / 0.07 deg of the goal their joint defines. 10 mm / 5 deg is a pose
#: that belongs to another joint, another frame, or to nothing (the world origin).
GOAL_MISMATCH_BOUND = GoalMismatchBound(position_mm=10.0, angle_deg=5.0)


@dataclass(frozen=True)
class Reproduction:
    """How well a DMP reproduces a demonstration (see :func:`reproduction_error`)."""

    rms_position_mm: float
    max_position_mm: float
    max_angle_deg: float
    goal_error_mm: float

    def breaches(self, bound: ReproductionBound) -> list[str]:
        """Sentences naming each limit of ``bound`` that is exceeded (empty: within)."""
        out = []
        for key, unit in (
            ("rms_position_mm", "mm"),
            ("max_position_mm", "mm"),
            ("max_angle_deg", "deg"),
        ):
            got, limit = getattr(self, key), getattr(bound, key)
            if not got <= limit:
                out.append(
                    f"reproduction {key.rsplit('_', 1)[0].replace('_', ' ')} {got:.2f} {unit} "
                    f"exceeds the bound {limit:g} {unit}"
                )
        return out

    def to_dict(self) -> dict[str, float]:
        return {k: float(getattr(self, k)) for k in self.__dataclass_fields__}


def _interp_quat(t: FloatArray, q: FloatArray, t_new: FloatArray) -> FloatArray:
    idx = np.clip(np.searchsorted(t, t_new, side="right") - 1, 0, t.shape[0] - 2)
    u = np.clip((t_new - t[idx]) / (t[idx + 1] - t[idx]), 0.0, 1.0)
    return quat_slerp(q[idx], q[idx + 1], u)


def reproduction_error(dmp: CartesianDMP, demo: Demonstration) -> Reproduction:
    """Rollout of ``dmp`` against ``demo`` at ``demo``'s sample times.

    The rollout (step: the median sampling interval of ``demo``) starts at ``t = 0``,
    the demonstration at ``demo.t[0]``; the rollout is interpolated (positions
    linearly, orientations by slerp) at ``demo.t - demo.t[0]`` and held at its end.

    Returns:
        RMS and max of ``|p_rollout - p_demo|`` [mm], max orientation angle [deg],
        and the distance of the rollout's end from the demonstration's last sample [mm].
    """
    traj = dmp.rollout(dt=float(np.median(np.diff(demo.t))))
    t = demo.t - demo.t[0]
    pos = np.stack([np.interp(t, traj.t, traj.position[:, k]) for k in range(3)], axis=1)
    quat = _interp_quat(traj.t, traj.quat_wxyz, t)
    err_m = np.linalg.norm(pos - demo.position, axis=1)
    err_rad = quat_angle(quat, demo.quat_wxyz)
    return Reproduction(
        rms_position_mm=float(np.sqrt(np.mean(err_m**2)) * 1e3),
        max_position_mm=float(err_m.max() * 1e3),
        max_angle_deg=float(np.degrees(err_rad.max())),
        goal_error_mm=float(np.linalg.norm(traj.position[-1] - demo.position[-1]) * 1e3),
    )


def _joint(joint: Mapping[str, Any]) -> CrossLapJoint:
    from timbertwin.design.joint import CrossLapJoint

    try:
        return CrossLapJoint(**dict(joint))
    except TypeError as e:
        raise SkillError(f"the joint parameters are not a CrossLapJoint's: {e}") from None


def joint_goal(joint: Mapping[str, Any], T_world_joint: Pose) -> Pose:
    """``T_world_tcp`` at the joint's final pose (the skill's goal when taught)."""
    return tcp_goal_for_joint(_joint(joint), T_world_joint)


def goal_mismatch(
    demo: Demonstration, joint: Mapping[str, Any], T_world_joint: Pose
) -> tuple[float, float]:
    """``(position [mm], angle [deg])`` from the recording's last pose to :func:`joint_goal`."""
    goal = joint_goal(joint, T_world_joint)
    d_m = float(np.linalg.norm(demo.position[-1] - goal.position))
    d_rad = float(quat_angle(demo.quat_wxyz[-1], goal.quat_wxyz))
    return d_m * 1e3, math.degrees(d_rad)


@dataclass(frozen=True, eq=False)
class LearnedSkill:
    """What :func:`learn_skill` gives: the skill and how far to trust it.

    Attributes:
        skill: the learned skill.
        reproduction: its rollout against the demonstration as recorded.
        goal_mismatch_mm, goal_mismatch_deg: the recording's last pose from the joint's goal.
        problems: one sentence per bound exceeded (empty: within every bound).
        n_samples_fitted: samples the DMP was fitted to (after preprocessing).
    """

    skill: Skill
    reproduction: Reproduction
    goal_mismatch_mm: float
    goal_mismatch_deg: float
    problems: tuple[str, ...] = field(default_factory=tuple)
    n_samples_fitted: int = 0


def learn_skill(
    demo: Demonstration,
    *,
    joint: Mapping[str, Any],
    T_world_joint: Pose,
    n_basis: int = 50,
    name: str = "insertion",
    preprocessing: Preprocessing | None = None,
    metadata: Mapping[str, Any] | None = None,
    bound: ReproductionBound = REPRODUCTION_BOUND,
    goal_bound: GoalMismatchBound = GOAL_MISMATCH_BOUND,
) -> LearnedSkill:
    """Preprocess ``demo``, fit the Cartesian DMP (eqs. 3–8), check it (module docstring).

    Args:
        demo: the demonstration as recorded (eq. 1; with the replay wrench of eq. 2
            when there is one, whose mean magnitudes give the force threshold).
        joint: the joint's parameters (:func:`~timbertwin.twin.skill.joint_params`).
        T_world_joint: the joint's pose during teaching, in the demonstration's frame.
        n_basis: basis functions per dimension (eq. 8).
        name: the skill's name.
        preprocessing: default :class:`Preprocessing` () (nothing).
        metadata: extra entries for the skill's metadata (the preprocessing and the
            reproduction are added).
        bound, goal_bound: what :attr:`LearnedSkill.problems` is checked against.

    Returns:
        The skill with its checks; the caller decides what to do with the problems.
    """
    pre = preprocessing or Preprocessing()
    fitted = pre.apply(demo)
    dmp = CartesianDMP.fit(fitted.t, fitted.position, fitted.quat_wxyz, n_basis=n_basis)
    rep = reproduction_error(dmp, demo)
    mis_mm, mis_deg = goal_mismatch(demo, joint, T_world_joint)
    problems = rep.breaches(bound)
    if not (mis_mm <= goal_bound.position_mm and mis_deg <= goal_bound.angle_deg):
        problems.append(
            f"the demonstration ends {mis_mm:.1f} mm / {mis_deg:.1f} deg from the goal that the "
            f"joint at T_world_joint = {T_world_joint.position.round(4).tolist()} defines "
            f"(bound {goal_bound.position_mm:g} mm / {goal_bound.angle_deg:g} deg): the "
            "joint pose is not the one the demonstration was taught on"
        )
    f_mean = m_mean = float("nan")
    if demo.wrench is not None:
        f_mean = float(np.mean(np.linalg.norm(demo.wrench[:, :3], axis=1)))
        m_mean = float(np.mean(np.linalg.norm(demo.wrench[:, 3:], axis=1)))
    meta = dict(metadata or {})
    meta["preprocessing"] = pre.to_dict()
    meta["reproduction"] = rep.to_dict()
    skill = Skill(
        dmp=dmp,
        joint=joint_params(_joint(joint)),  # every parameter, defaults filled in
        T_world_joint_taught=T_world_joint,
        replay_mean_force_n=f_mean,
        replay_mean_torque_nm=m_mean,
        name=name,
        metadata=meta,
    )
    return LearnedSkill(skill, rep, mis_mm, mis_deg, tuple(problems), fitted.n_samples)


def taught_joint(extra: Mapping[str, Any]) -> tuple[dict[str, Any] | None, Pose | None]:
    """The joint parameters and joint pose a demonstration's metadata records, if any.

    ``extra.joint`` (a JSON object of :class:`~timbertwin.design.joint.CrossLapJoint`
    parameters) and ``extra.T_world_joint`` (``{"position": [x, y, z], "quat_wxyz": [w,
    x, y, z]}``), as ``timbertwin teach`` writes them; each ``None`` when absent.

    Raises:
        SkillError: present but malformed (names the field).
    """
    joint = extra.get("joint")
    if joint is not None and not isinstance(joint, dict):
        raise SkillError(f"extra.joint must be a JSON object of joint parameters, got {joint!r}")
    pose = None
    if "T_world_joint" in extra:
        try:
            pose = Pose.from_dict(extra["T_world_joint"])
        except (TypeError, KeyError, ValueError) as e:
            raise SkillError(
                "extra.T_world_joint must read "
                '{"position": [x, y, z], "quat_wxyz": [w, x, y, z]}'
                f" (m; unit quaternion, scalar first); {e}"
            ) from None
    return joint, pose
