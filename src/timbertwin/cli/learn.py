"""``timbertwin learn``: fit a Cartesian DMP skill (eqs. 3–8) to a demonstration file.

Reads a demonstration (``timbertwin teach`` or any file in the demonstration format),
fits the position and quaternion DMPs on one phase, checks the reproduction, and writes
a skill file (the DMP, the joint it was taught on, the replay's mean wrench for the
evaluation's force threshold).
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from timbertwin.cli._common import add_json_option, print_json
from timbertwin.errors import DemonstrationError


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "learn",
        help="fit a Cartesian DMP skill to a demonstration",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("demonstration", type=Path, help="demonstration file (.csv or .npz)")
    p.add_argument("--out", type=Path, default=Path("skill.json"), help="skill file to write")
    p.add_argument("--n-basis", type=int, default=50, help="basis functions per dimension")
    p.add_argument("--name", default="insertion", help="name of the skill")
    add_json_option(p)
    return p


def run(args: argparse.Namespace) -> int:
    from timbertwin.demo import load_demonstration
    from timbertwin.dmp import CartesianDMP
    from timbertwin.spatial import Pose, quat_angle
    from timbertwin.twin.skill import Skill, save_skill

    demo = load_demonstration(args.demonstration)
    dmp = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz, n_basis=args.n_basis)
    traj = dmp.rollout(dt=float(np.median(np.diff(demo.t))))
    n = min(len(traj.t), demo.n_samples)
    err_m = np.linalg.norm(traj.position[:n] - demo.position[:n], axis=1)
    err_rad = quat_angle(traj.quat_wxyz[:n], demo.quat_wxyz[:n])
    extra = dict(demo.metadata.extra)
    joint = extra.get("joint")
    if not isinstance(joint, dict):
        raise DemonstrationError(
            f"{args.demonstration}: the metadata has no 'extra.joint' (the joint's parameters, "
            "written by `timbertwin teach`); cannot tell which joint the skill is for"
        )
    T_taught = Pose.from_dict(extra["T_world_joint"]) if "T_world_joint" in extra else Pose()
    f_mean = m_mean = float("nan")
    if demo.wrench is not None:
        f_mean = float(np.mean(np.linalg.norm(demo.wrench[:, :3], axis=1)))
        m_mean = float(np.mean(np.linalg.norm(demo.wrench[:, 3:], axis=1)))
    skill = Skill(
        dmp=dmp,
        joint=joint,
        T_world_joint_taught=T_taught,
        replay_mean_force_n=f_mean,
        replay_mean_torque_nm=m_mean,
        name=args.name,
        metadata={"demonstration": str(args.demonstration), "source": demo.metadata.source},
    )
    path = save_skill(skill, args.out)
    summary = {
        "file": str(path),
        "tau_s": dmp.tau,
        "n_basis": args.n_basis,
        "max_position_error_mm": float(err_m.max() * 1e3),
        "rms_position_error_mm": float(np.sqrt(np.mean(err_m**2)) * 1e3),
        "max_angle_error_deg": float(np.degrees(err_rad.max())),
        "goal_error_mm": float(np.linalg.norm(traj.position[n - 1] - demo.position[-1]) * 1e3),
        "replay_mean_force_n": f_mean,
    }
    if args.json:
        print_json(summary)
    else:
        print(
            f"skill tau = {dmp.tau:.2f} s, reproduction rms {summary['rms_position_error_mm']:.2f}"
            f" mm (max {summary['max_position_error_mm']:.2f} mm, "
            f"{summary['max_angle_error_deg']:.2f}°) -> {path}"
        )
    return 0
