"""Dynamic movement primitives: position, quaternion and Cartesian DMPs (eqs. 3-17).

After Kramberger et al. (2022) and Ude et al. (2014); see ``docs/method.md`` for the
equations and the decisions taken where the article is ambiguous.
"""

from timbertwin.dmp.canonical import CanonicalSystem, RadialBasis
from timbertwin.dmp.cartesian import CartesianDMP
from timbertwin.dmp.coupling import DesiredWrench, ForceCoupling
from timbertwin.dmp.modulation import rotation_between
from timbertwin.dmp.position import PositionDMP
from timbertwin.dmp.quaternion import QuaternionDMP
from timbertwin.dmp.state import CartesianDMPState
from timbertwin.dmp.trajectory import (
    CartesianTrajectory,
    CartesianTrajectoryBatch,
    PositionTrajectory,
    QuaternionTrajectory,
)

__all__ = [
    "CanonicalSystem",
    "CartesianDMP",
    "CartesianDMPState",
    "CartesianTrajectory",
    "CartesianTrajectoryBatch",
    "DesiredWrench",
    "ForceCoupling",
    "PositionDMP",
    "PositionTrajectory",
    "QuaternionDMP",
    "QuaternionTrajectory",
    "RadialBasis",
    "rotation_between",
]
