"""Insertion paths in the truss frame: the joint's path carried to a crossing, a drop.

A path is ``T_truss_stud`` sampled along the motion, (K, 4, 4) homogeneous matrices,
from the start (approach) to the stud's target (the last sample, exact).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from timbertwin.design.collision import prepare, swept_collision
from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.placement import JointPlacement, local_joint
from timbertwin.design.reciprocal import ReciprocalStructure
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose


def skill_path(
    structure: ReciprocalStructure, loc: CrossLapJoint, jp: JointPlacement, local_path: FloatArray
) -> FloatArray:
    """``T_truss_stud`` (K, 4, 4) along the joint's path ``T_joint_inserted`` (K, 4, 4)."""
    T_truss_stud = structure.studs[jp.inserted].T_truss_stud
    T_stud_i = T_truss_stud.inverse() @ jp.T_truss_joint @ loc.T_joint_inserted_final
    M = jp.T_truss_joint.as_matrix() @ local_path @ T_stud_i.inverse().as_matrix()
    M[-1] = T_truss_stud.as_matrix()  # exact target
    return np.asarray(M)


def drop_path(T_truss_stud: Pose, height_m: float, n: int) -> FloatArray:
    """A straight drop from ``height_m`` [m] above the target onto it, ``n`` samples."""
    M = np.repeat(T_truss_stud.as_matrix()[None], n, axis=0)
    M[:, 2, 3] += (1.0 - np.linspace(0.0, 1.0, n)) * height_m
    return M


def skip_own_neck(jp: JointPlacement | None) -> Callable[[str, str], bool] | None:
    """For an interlocking joint: skip its hole stretch against its own neck (the hole
    and channel are checked against the neck in the joint frame, :func:`check_joint_path`)."""
    if jp is None or jp.kind != "interlocking":
        return None
    hole, neck = f"{jp.name}:hole", f"{jp.name}:neck"
    return lambda a, b: a == hole and b == neck


def check_joint_path(joint: CrossLapJoint, n: int = 24, tolerance_m: float = 1e-4) -> int:
    """Sweep the joint's inserted pieces along its path against its receiving pieces.

    Returns:
        The number of path samples checked.

    Raises:
        DesignError: the joint's own insertion path collides (names the phase sample).
    """
    loc = local_joint(joint)
    moving = prepare(loc.inserted_pieces(), tolerance_m=tolerance_m)
    static = prepare(loc.receiving_pieces(), tolerance_m=tolerance_m)
    path = loc.insertion_path(n)
    hit = swept_collision(moving, path.poses, static, loc.T_joint_receiving)
    if hit is not None:
        raise DesignError(
            f"the joint's insertion path collides at sample {hit.sample} of {n} "
            f"(phase {int(path.phase[hit.sample])}): {hit.tag_moving} hits {hit.tag_static}"
        )
    return n
