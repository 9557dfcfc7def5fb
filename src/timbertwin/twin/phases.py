"""The parts of a skill execution besides the DMP and its coupling, one object each.

:func:`~timbertwin.twin.execution.execute_skill` combines them every control period:

1. :class:`GravityCompensation` removes the load's weight change since the sensor was
   zeroed from the measured ``wrench_ext`` (:meth:`Payload.artefact`, on floats);
2. :class:`BiasDriftEstimate` (optional) removes a linear sensor drift estimated while
   the part is in free space;
3. a release phase after the skill, :class:`PressPhase` or :class:`HandoverPhase`,
   gives the wrench the coupling tracks and how stiff the tool stays;
4. :class:`DeviationShaping` adds the admittance's shaping term against the nominal,
   uncoupled DMP (:class:`~timbertwin.twin.execution_coupling.AdmittanceCoupling`);
5. :func:`settle_term` cancels the forcing past ``tau`` so the DMP settles on its goal.

Each is evaluated at 500 Hz, so they work on Python floats where numpy's per-call
overhead would dominate; ``tests/test_twin_phases.py`` checks each fast form against its
reference (:meth:`Payload.artefact`, :meth:`Payload.weight_wrench`).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from timbertwin.dmp import CartesianDMP, CartesianDMPState
from timbertwin.errors import ConfigurationError
from timbertwin.spatial import FloatArray
from timbertwin.twin.execution_coupling import GRAVITY_M_S2, AdmittanceCoupling, Payload, Press

__all__ = [
    "BiasDriftEstimate",
    "DeviationShaping",
    "GravityCompensation",
    "HandoverPhase",
    "PressPhase",
    "ReleasePhase",
    "settle_term",
    "smoothstep",
]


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
