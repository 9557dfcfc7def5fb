"""The parts of a skill execution besides the DMP and its coupling, one object each.

:func:`~timbertwin.twin.execution.execute_skill` combines them every control period:

1. :class:`GravityCompensation` removes the load's weight change since the sensor was
   zeroed from the measured ``wrench_ext`` (:meth:`Payload.artefact`, on floats);
2. :class:`BiasDriftEstimate` (optional) removes a linear sensor drift estimated while
   the part is in free space;
3. a release phase after the skill, :class:`PressPhase` or :class:`HandoverPhase`,
   gives the wrench the coupling tracks and how stiff the tool stays;
4. :class:`DeviationShaping` adds the admittance's shaping term against the nominal,
   uncoupled DMP (:class:`~timbertwin.twin.admittance.AdmittanceCoupling`);
5. :func:`settle_term` cancels the forcing past ``tau`` so the DMP settles on its goal.

Each is evaluated at 500 Hz, so they work on Python floats where numpy's per-call
overhead would dominate; ``tests/test_twin_phases.py`` checks each fast form against its
reference (:meth:`Payload.artefact`, :meth:`Payload.weight_wrench`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from timbertwin.dmp import CartesianDMP, CartesianDMPState
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray
from timbertwin.twin.admittance import AdmittanceCoupling

__all__ = [
    "GRAVITY_M_S2",
    "BiasDriftEstimate",
    "DeviationShaping",
    "GravityCompensation",
    "HandoverPhase",
    "Payload",
    "Press",
    "PressPhase",
    "ReleasePhase",
    "settle_term",
    "smoothstep",
]


#: Standard gravity [m/s²] (MuJoCo's default, and the cell does not change it).
GRAVITY_M_S2 = 9.81


@dataclass(frozen=True)
class Payload:
    """A rigid load below the wrist sensor: mass and centre of mass in the TCP frame.

    What a UR controller is told with ``setPayload`` (the tool from its datasheet, the
    part from the design: its mass and where the gripper holds it), so that it can
    remove the load's weight from the wrench it reports.

    **Why.** The sensor is zeroed once, in free space at the skill's start; the zero
    removes the load's weight *at that orientation* only. When the tool turns (the
    interlocking rotation turns it by the lock angle, 20°; a tilted joint more), the
    zeroed reading changes by the weight seen from the turned sensor. Measured in the
    cell: 0.7 N·m at the end of the insertion (2 kg tool, 0.9 kg stud), to which the
    rotational admittance yielded 0.54°, leaving the stud short of its lock rotation and
    off-centre in its clearance. :meth:`artefact` is that change; subtract it.

    Attributes:
        mass_kg: total mass below the sensor [kg] (tool + grasped part), > 0.
        com_tcp_m: its centre of mass in the TCP frame [m], (3,).
    """

    mass_kg: float
    com_tcp_m: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        c = tuple(float(v) for v in self.com_tcp_m)
        if len(c) != 3 or not all(math.isfinite(v) for v in c):
            raise ConfigurationError(f"Payload.com_tcp_m must be 3 finite numbers, got {c}")
        if not (math.isfinite(self.mass_kg) and self.mass_kg > 0):
            raise ConfigurationError(f"Payload.mass_kg must be > 0, got {self.mass_kg}")
        object.__setattr__(self, "com_tcp_m", c)

    @staticmethod
    def combined(*parts: Payload) -> Payload:
        """One payload of several rigidly joined ones (masses add, COM mass-weighted)."""
        if not parts:
            raise ConfigurationError("Payload.combined needs at least one part")
        m = sum(p.mass_kg for p in parts)
        c = np.sum([np.asarray(p.com_tcp_m) * p.mass_kg for p in parts], axis=0) / m
        return Payload(m, (float(c[0]), float(c[1]), float(c[2])))

    def weight_in_tcp(self, R_world_tcp: FloatArray) -> FloatArray:
        """The load's weight ``R^T m g`` (3,) [N] in the TCP frame, ``g = (0, 0, -9.81)``."""
        R = np.asarray(R_world_tcp, dtype=np.float64)
        return np.asarray(-self.mass_kg * GRAVITY_M_S2 * R[2, :], dtype=np.float64)

    def artefact(self, R_world_tcp: FloatArray, weight_at_zero_tcp: FloatArray) -> FloatArray:
        """What the zeroed sensor adds to ``wrench_ext`` (6,) [N, N·m] (TCP, world frame).

        With ``f0 = R0^T m g`` the weight in the TCP frame when the sensor was zeroed,
        the zeroed reading carries ``F = m g - R f0`` and, about the TCP,
        ``M = (R c) x F`` (``c`` = :attr:`com_tcp_m`): the change of the gravity wrench
        between the two orientations (the sensor and the TCP are one rigid body, so a
        wrench constant in the sensor frame is constant in the TCP frame).

        Args:
            R_world_tcp: (3, 3) current TCP orientation (measured).
            weight_at_zero_tcp: (3,) :meth:`weight_in_tcp` at the zeroing pose.
        """
        R = np.asarray(R_world_tcp, dtype=np.float64)
        f = np.array([0.0, 0.0, -self.mass_kg * GRAVITY_M_S2]) - R @ weight_at_zero_tcp
        r = R @ np.asarray(self.com_tcp_m)
        m = np.array(
            [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]]
        )
        return np.concatenate([f, m])

    def weight_wrench(self, R_world_tcp: FloatArray) -> FloatArray:
        """``wrench_ext`` (6,) of a support that carries this load: ``[-m g, (R c) x (-m g)]``.

        The desired wrench of a hand-over (the joint takes the part's weight before the
        gripper opens), at the TCP, world frame [N, N·m].
        """
        R = np.asarray(R_world_tcp, dtype=np.float64)
        f = np.array([0.0, 0.0, self.mass_kg * GRAVITY_M_S2])
        r = R @ np.asarray(self.com_tcp_m)
        return np.array([0.0, 0.0, f[2], r[1] * f[2], -r[0] * f[2], 0.0])


@dataclass(frozen=True)
class Press:
    """Seat the part before releasing it: a force-controlled press along the joint normal.

    Only what a real cell knows: the *nominal* joint frame from the design (its normal
    and the receiving stud's neck axis) and the part's weight.

    **Why.** After the insertion the held stud rests against one side of its clearance
    ``c`` (the admittance's stiffness towards the nominal pose when the receiving stud
    is misplaced, and the F/T bias drift). Released, it drops onto the neck and rolls
    on the arc, turning about the neck axis by about ``Δθ c / R`` (``Δθ`` the contact's
    angle from the bottom of the hole, ``R`` the hole radius: up to 2.4° for
    ``c`` = 0.5 mm), which the verdict cannot see while the stud is held. During the
    press the execution loop

    * tracks the desired ``wrench_ext = force_n * normal_world`` (the seat pushes back
      along the joint normal: the tool pushes the stud into it with ``force_n``, a few
      times its weight and well above the sideways force of the bias drift), ramped in
      over ``ramp_share`` of ``duration_s``;
    * lets the translational stiffness go to zero, so the stud slides down the arc to
      the bottom of its clearance (as far as friction allows: to within ``atan μ``);
    * ignores the measured torque about ``axis_world`` (the neck axis), so the
      admittance does not yield about it and the DMP holds the nominal final orientation:
      the stud slides and cannot roll while pressed;
    * adds a *dither*: a force across the neck axis and the normal (the joint's y),
      ``dither_force_n`` at ``dither_hz``, ramped in with the press and decaying linearly
      to zero at its end. Without it the stud stops within the friction angle of the
      bottom (``atan μ``: 17–31° for μ 0.3–0.6), always on the side the insertion came
      from, and rolls by up to that angle × ``c / R`` when released. A sideways force
      above ``μ × force_n`` makes it slide (the defaults, 45 N against 30 N, swing the
      press direction by up to 56°, beyond the friction cone of μ ≤ 1.5); as the
      amplitude decays the stud stops ever closer to the bottom (like a backlash
      driven by a decaying oscillation).

    What the press and its dither do to the campaign (placed, false accepts, the turn
    after release, with and without the dither): BENCHMARKS.md, "Campaign" and "The
    press and the false accepts" (``python benchmarks/press_variants.py``).

    The hand-over (:func:`~timbertwin.twin.execution.execute_skill`, ``handover``) then
    ramps the press down to ``release_force_n`` (the stud's weight plus a little) with
    the neck axis still held, and the gripper opens while the tool still presses lightly.

    Attributes:
        normal_world: (3,) unit joint normal (z of the nominal joint frame), world frame.
        axis_world: (3,) unit neck axis (x of the nominal joint frame), world frame.
        force_n: press force [N], > 0.
        duration_s: press duration before the hand-over [s], > 0.
        ramp_share: share of ``duration_s`` over which the press ramps in, in (0, 1].
        release_force_n: press force at the end of the hand-over [N], >= 0.
        dither_force_n: peak of the decaying sideways dither [N], >= 0 (0: none).
        dither_hz: frequency of the dither [Hz], > 0.
    """

    normal_world: tuple[float, float, float]
    axis_world: tuple[float, float, float]
    force_n: float = 30.0
    duration_s: float = 1.5
    ramp_share: float = 0.5
    release_force_n: float = 10.0
    dither_force_n: float = 45.0
    dither_hz: float = 2.0

    def __post_init__(self) -> None:
        for name in ("normal_world", "axis_world"):
            v = np.asarray(getattr(self, name), dtype=np.float64).reshape(-1)
            n = float(np.linalg.norm(v)) if v.shape == (3,) else 0.0
            if not (np.all(np.isfinite(v)) and n > 1e-9):
                raise ConfigurationError(f"Press.{name} must be a non-zero 3-vector, got {v}")
            u = v / n
            object.__setattr__(self, name, (float(u[0]), float(u[1]), float(u[2])))
        checks = (
            ("force_n", self.force_n > 0, "> 0"),
            ("duration_s", self.duration_s > 0, "> 0"),
            ("ramp_share", 0 < self.ramp_share <= 1, "in (0, 1]"),
            ("release_force_n", self.release_force_n >= 0, ">= 0"),
            ("dither_force_n", self.dither_force_n >= 0, ">= 0"),
            ("dither_hz", self.dither_hz > 0, "> 0"),
        )
        for name, ok, allowed in checks:
            x = float(getattr(self, name))
            if not (math.isfinite(x) and ok):
                raise ConfigurationError(f"Press.{name} must be {allowed}, got {x}")

    @staticmethod
    def for_joint_frame(R_world_joint: FloatArray, **kwargs: float) -> Press:
        """The press of a joint whose nominal frame has rotation ``R_world_joint`` (3, 3)."""
        R = np.asarray(R_world_joint, dtype=np.float64)
        n, a = R[:, 2], R[:, 0]
        return Press(
            (float(n[0]), float(n[1]), float(n[2])),
            (float(a[0]), float(a[1]), float(a[2])),
            **kwargs,
        )


def smoothstep(u: float) -> float:
    """``3u² - 2u³`` for ``u`` in [0, 1]: a ramp with zero slope at both ends."""
    return u * u * (3.0 - 2.0 * u)


class GravityCompensation:
    """``w - Payload.artefact(R, f0)`` on floats: the payload's weight change removed.

    Args:
        payload: the load below the sensor (tool + grasped part).
        R_world_tcp_at_zero: (3, 3) TCP orientation when the sensor was zeroed.
    """

    def __init__(self, payload: Payload, R_world_tcp_at_zero: FloatArray) -> None:
        self._weight_n = payload.mass_kg * GRAVITY_M_S2
        self._f0 = payload.weight_in_tcp(R_world_tcp_at_zero).tolist()
        self._com = payload.com_tcp_m

    def remove(self, wrench_ext: FloatArray, R_world_tcp: FloatArray) -> FloatArray:
        """The compensated ``wrench_ext`` (6,) at the measured orientation ``R_world_tcp``."""
        f0x, f0y, f0z = self._f0
        cx, cy, cz = self._com
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R_world_tcp.tolist()
        ax = -(r00 * f0x + r01 * f0y + r02 * f0z)
        ay = -(r10 * f0x + r11 * f0y + r12 * f0z)
        az = -self._weight_n - (r20 * f0x + r21 * f0y + r22 * f0z)
        rx = r00 * cx + r01 * cy + r02 * cz
        ry = r10 * cx + r11 * cy + r12 * cz
        rz = r20 * cx + r21 * cy + r22 * cz
        artefact = np.array([ax, ay, az, ry * az - rz * ay, rz * ax - rx * az, rx * ay - ry * ax])
        out: FloatArray = wrench_ext - artefact
        return out


class BiasDriftEstimate:
    """A linear sensor drift ``rate * t`` estimated in ``[0, window_s]`` and removed after.

    The rate is the least-squares slope through the origin (the drift starts at the
    zeroing) of the wrench samples inside the window, where the part is known to be in
    free space (the design's approach phase).
    """

    def __init__(self, window_s: float) -> None:
        if not (math.isfinite(window_s) and window_s > 0):
            raise ConfigurationError(f"bias window must be > 0 s, got {window_s}")
        self.window_s = float(window_s)
        self._sum_tw = np.zeros(6)
        self._sum_tt = 0.0
        self._rate: FloatArray | None = None

    def correct(self, wrench_ext: FloatArray, t_s: float) -> FloatArray:
        """Accumulate inside the window, remove ``rate * t`` after it."""
        if t_s <= self.window_s:
            self._sum_tw += t_s * wrench_ext
            self._sum_tt += t_s * t_s
            return wrench_ext
        if self._rate is None:
            self._rate = self._sum_tw / self._sum_tt
        return wrench_ext - self._rate * t_s


class ReleasePhase(Protocol):
    """What happens after the skill, before the gripper opens."""

    def apply(
        self, wrench_ext: FloatArray, t_s: float, R_world_tcp: FloatArray
    ) -> tuple[FloatArray, float, float] | None:
        """``(wrench for the coupling, translational stiffness factor, dead-band factor)``.

        None while the phase has not begun (the measured wrench is used as it is).
        """


class PressPhase:
    """:class:`Press` from ``t_start_s``, then its ramp down over the hand-over.

    Args:
        press: the press (nominal joint normal and neck axis, force, dither).
        t_start_s: when it begins (``tau + settle_s``) [s].
        handover_s: the hand-over after it, over which the press ramps down to
            ``press.release_force_n`` [s] (0: at once).
    """

    def __init__(self, press: Press, t_start_s: float, handover_s: float) -> None:
        self.press = press
        self.t_start_s = t_start_s
        self.t_handover_s = t_start_s + press.duration_s
        self.handover_s = handover_s
        n, a = press.normal_world, press.axis_world
        self._n, self._a = n, a
        # the dither's direction: across the neck axis and the normal (joint y)
        self._d = (a[1] * n[2] - a[2] * n[1], a[2] * n[0] - a[0] * n[2], a[0] * n[1] - a[1] * n[0])

    def apply(
        self, wrench_ext: FloatArray, t_s: float, R_world_tcp: FloatArray
    ) -> tuple[FloatArray, float, float] | None:
        if t_s <= self.t_start_s:
            return None
        press = self.press
        f_d = 0.0
        if t_s <= self.t_handover_s:
            s_d = t_s - self.t_start_s
            u = smoothstep(min(1.0, s_d / (press.ramp_share * press.duration_s)))
            f_press, hold_neck, scale = u * press.force_n, u, 1.0 - u
            if press.dither_force_n > 0.0:
                amp = press.dither_force_n * u * (1.0 - s_d / press.duration_s)
                f_d = amp * math.sin(2.0 * math.pi * press.dither_hz * s_d)
        else:
            h = self.handover_s
            v = smoothstep(min(1.0, (t_s - self.t_handover_s) / (0.6 * h)) if h > 0 else 1.0)
            f_press = press.force_n + v * (press.release_force_n - press.force_n)
            hold_neck, scale = 1.0, 0.0
        (n_x, n_y, n_z), (a_x, a_y, a_z), (d_x, d_y, d_z) = self._n, self._a, self._d
        w = wrench_ext
        m_neck = hold_neck * float(w[3] * a_x + w[4] * a_y + w[5] * a_z)
        fx = f_press * n_x + f_d * d_x
        fy = f_press * n_y + f_d * d_y
        fz = f_press * n_z + f_d * d_z
        used = w - np.array([fx, fy, fz, m_neck * a_x, m_neck * a_y, m_neck * a_z])
        return used, scale, 0.4 + 0.6 * scale


class HandoverPhase:
    """From ``t_start_s`` the desired wrench ramps to the part's weight, the stiffness to 0.

    Args:
        part: the part whose weight the joint takes over.
        t_start_s: when the hand-over begins [s].
        duration_s: its duration [s] (> 0); the ramp takes 60 % of it.
    """

    def __init__(self, part: Payload, t_start_s: float, duration_s: float) -> None:
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise ConfigurationError(f"hand-over duration must be > 0 s, got {duration_s}")
        self.part = part
        self.t_start_s = t_start_s
        self.duration_s = duration_s

    def apply(
        self, wrench_ext: FloatArray, t_s: float, R_world_tcp: FloatArray
    ) -> tuple[FloatArray, float, float] | None:
        if t_s <= self.t_start_s:
            return None
        u = smoothstep(min(1.0, (t_s - self.t_start_s) / (0.6 * self.duration_s)))
        used = wrench_ext - u * self.part.weight_wrench(R_world_tcp)
        return used, 1.0 - u, 1.0 - 0.6 * u


class DeviationShaping:
    """The admittance's shaping term against the nominal DMP, run alongside, uncoupled."""

    def __init__(self, cdmp: CartesianDMP, coupling: AdmittanceCoupling) -> None:
        self.cdmp = cdmp
        self.coupling = coupling
        self.nominal = cdmp.initial_state()
        coupling.translation_scale = 1.0

    def add(self, term: FloatArray, state: CartesianDMPState, dt: float) -> FloatArray:
        """``term`` plus the shaping of ``state`` against the nominal; advances the nominal."""
        nom = self.nominal
        shaped = term + self.coupling.shaping(
            state.position,
            state.z,
            state.quat_wxyz,
            state.eta,
            nom.position,
            nom.z,
            nom.quat_wxyz,
            nom.eta,
        )
        self.cdmp.step(nom, dt, coupling=settle_term(nom))
        return shaped


def settle_term(state: CartesianDMPState) -> FloatArray | None:
    """Past ``tau``: the term that cancels the forcing, so the DMP settles on its goal.

    Beyond the demonstration's duration the learned forcing term (eq. 6) is an
    extrapolation (with the last basis function dominating, ``f = s w_K`` stays large
    and drags the DMP off its goal), so while settling only the attractor and the
    coupling run. None before ``tau``; a no-op where the forcing is zero past ``tau``.
    """
    if state.t < state.tau:
        return None
    return -np.asarray(state.forcing, dtype=np.float64)
