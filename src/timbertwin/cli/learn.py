"""``timbertwin learn``: fit a Cartesian DMP skill (eqs. 3–8) to a demonstration file.

Reads a demonstration (``timbertwin teach``, any file in the demonstration format of
docs/demonstration_format.md, or a robot's CSV log with ``--columns``), optionally
resamples and low-pass filters it, fits the position and quaternion DMPs on one phase,
checks the reproduction against the recording, and writes a skill file (the DMP, the
joint it was taught on, the replay's mean wrench for the evaluation's force threshold).

The skill needs the joint (its parameters) and the joint's pose during teaching, from
the file's metadata (``extra.joint``, ``extra.T_world_joint``) or from ``--joint`` and
``--joint-pose``; the flags win. A skill whose rollout misses the recording by more than
the bound (RMS 3 mm, max 10 mm, 1.5 deg; ``timbertwin.twin.learning.REPRODUCTION_BOUND``),
or whose recording does not end at the goal the joint pose defines (10 mm, 5 deg), is
refused (exit 1) unless ``--force``; sensor noise is the usual cause: try
``--lowpass-hz 5``.

Example, an RTDE log of a UR (axis-angle pose, other column names)::

    timbertwin learn log.csv --columns \\
      't=timestamp,pose=actual_TCP_pose_{i},joints=actual_q_{i},wrench=actual_TCP_force_{i}' \\
      --joint default --joint-pose=-0.75,0.2,0.15,1,0,0,0 --lowpass-hz 5
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from timbertwin.cli._common import add_json_option, output_file, print_json
from timbertwin.errors import ConfigurationError, SkillError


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
    p.add_argument(
        "--joint",
        default=None,
        metavar="SPEC",
        help="the joint taught on, instead of the file's extra.joint: 'default' (the "
        "default CrossLapJoint), a JSON file of its parameters, or key=value,... "
        "overriding the defaults (e.g. width_m=0.08,height_m=0.08)",
    )
    p.add_argument(
        "--joint-pose",
        default=None,
        metavar="POSE",
        help="the joint's pose during teaching, in the demonstration's frame, instead of "
        "the file's extra.T_world_joint: x,y,z,qw,qx,qy,qz (m, unit quaternion) or "
        "x,y,z,rx,ry,rz (m, rotation vector in rad, as UR's pose); "
        "a negative x needs the = form: --joint-pose=-0.7,...",
    )
    p.add_argument(
        "--columns",
        default=None,
        metavar="MAP",
        help="read a CSV log with other column names: key=column,... with keys t, x, y, z, "
        "qw..qz or rx, ry, rz (rotation vector), j1..j6, fx..mz, or groups with {i} "
        "from 0: position, quat, rotvec, pose (x, y, z, rx, ry, rz), joints, wrench "
        "(see docs/demonstration_format.md)",
    )
    p.add_argument(
        "--quat-order",
        choices=("wxyz", "xyzw"),
        default="wxyz",
        help="order of the four columns of a quat={i} group in --columns",
    )
    p.add_argument(
        "--resample-hz",
        type=float,
        default=None,
        help="resample onto a uniform grid at this rate [Hz] first (default: keep the samples)",
    )
    p.add_argument(
        "--lowpass-hz",
        type=float,
        default=None,
        help="zero-phase low-pass cut-off [Hz] (default: none; 5 removes sensor noise from "
        "a hand-guided motion)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="write the skill even when its reproduction or goal check fails",
    )
    add_json_option(p)
    return p


def parse_joint(spec: str) -> dict[str, Any]:
    """``--joint``: 'default', a JSON file of parameters, or key=value overrides."""
    from timbertwin.design.joint import CrossLapJoint
    from timbertwin.errors import DesignError
    from timbertwin.twin.skill import joint_params

    params = joint_params(CrossLapJoint())
    if spec.strip() == "default":
        return params
    if "=" not in spec:
        path = Path(spec)
        try:
            given = json.loads(path.read_text(encoding="utf-8"))
        except OSError as e:
            raise ConfigurationError(
                f"--joint {spec!r}: cannot read the file ({e.strerror}); give 'default', "
                "a JSON file of joint parameters, or key=value,..."
            ) from None
        except json.JSONDecodeError as e:
            raise ConfigurationError(f"--joint {spec}: not valid JSON ({e.msg})") from None
        if not isinstance(given, dict):
            raise ConfigurationError(f"--joint {spec}: the JSON must be an object of parameters")
    else:
        given = {}
        for item in (s.strip() for s in spec.split(",") if s.strip()):
            key, _, value = (s.strip() for s in item.partition("="))
            try:
                given[key] = json.loads(value)
            except json.JSONDecodeError:
                given[key] = value
    unknown = sorted(set(given) - set(params))
    if unknown:
        raise ConfigurationError(
            f"--joint: unknown parameter(s) {', '.join(unknown)}; allowed: {', '.join(params)}"
        )
    params.update(given)
    try:
        CrossLapJoint(**params)
    except (DesignError, TypeError) as e:
        raise ConfigurationError(f"--joint: {e}") from None
    return params


def parse_joint_pose(text: str) -> Any:
    """``--joint-pose``: x,y,z,qw,qx,qy,qz or x,y,z,rx,ry,rz -> Pose."""
    from timbertwin.spatial import Pose, quat_wxyz_from_rotvec

    try:
        v = [float(s) for s in text.replace(" ", "").split(",") if s]
    except ValueError:
        v = []
    if len(v) not in (6, 7) or not all(math.isfinite(x) for x in v):
        raise ConfigurationError(
            f"--joint-pose {text!r}: expected 7 numbers x,y,z,qw,qx,qy,qz (m, unit "
            "quaternion) or 6 numbers x,y,z,rx,ry,rz (m, rotation vector in rad)"
        )
    try:
        q = v[3:] if len(v) == 7 else quat_wxyz_from_rotvec(v[3:])
        return Pose(v[:3], q)
    except ConfigurationError as e:
        raise ConfigurationError(f"--joint-pose {text!r}: {e}") from None


def run(args: argparse.Namespace) -> int:
    from timbertwin.demo import load_demonstration
    from timbertwin.demo.columns import ColumnMap
    from timbertwin.twin.learning import (
        REPRODUCTION_BOUND,
        Preprocessing,
        learn_skill,
        taught_joint,
    )
    from timbertwin.twin.skill import save_skill

    output_file(args.out)  # before the work: a bad --out fails at once
    columns = None
    if args.columns is not None:
        columns = ColumnMap.parse(args.columns, quat_order=args.quat_order)
    elif args.quat_order != "wxyz":
        raise ConfigurationError("--quat-order applies to a quat={i} group of --columns")
    pre = Preprocessing(resample_hz=args.resample_hz, lowpass_hz=args.lowpass_hz)
    demo = load_demonstration(args.demonstration, columns=columns)
    joint, T_taught = taught_joint(demo.metadata.extra)
    if args.joint is not None:
        joint = parse_joint(args.joint)
    if args.joint_pose is not None:
        T_taught = parse_joint_pose(args.joint_pose)
    missing = []
    if joint is None:
        missing.append(
            "the joint: set --joint (default, a JSON file of parameters, or key=value,...) "
            "or the field extra.joint"
        )
    if T_taught is None:
        missing.append(
            "the joint's pose during teaching: set --joint-pose x,y,z,qw,qx,qy,qz or the "
            'field extra.T_world_joint ({"position": [...], "quat_wxyz": [...]})'
        )
    if missing:
        raise SkillError(
            f"{args.demonstration}: cannot tell which joint the skill is for; missing "
            + "; and ".join(missing)
            + " (see docs/demonstration_format.md)"
        )
    assert joint is not None and T_taught is not None
    learned = learn_skill(
        demo,
        joint=joint,
        T_world_joint=T_taught,
        n_basis=args.n_basis,
        name=args.name,
        preprocessing=pre,
        metadata={"demonstration": str(args.demonstration), "source": demo.metadata.source},
    )
    if learned.problems and not args.force:
        raise SkillError(
            f"{args.demonstration}: not learned: "
            + "; ".join(learned.problems)
            + ". Noise in the recording is the usual cause of a poor reproduction: try "
            "--lowpass-hz 5 (and --resample-hz for an irregular time step); a wrong "
            "joint pose: check --joint-pose / extra.T_world_joint. --force writes the "
            "skill anyway."
        )
    skill, rep = learned.skill, learned.reproduction
    path = save_skill(skill, args.out)
    summary = {
        "file": str(path),
        "tau_s": skill.dmp.tau,
        "n_basis": args.n_basis,
        "samples": demo.n_samples,
        "samples_fitted": learned.n_samples_fitted,
        "resample_hz": pre.resample_hz,
        "lowpass_hz": pre.lowpass_hz,
        "rms_position_error_mm": rep.rms_position_mm,
        "max_position_error_mm": rep.max_position_mm,
        "max_angle_error_deg": rep.max_angle_deg,
        "goal_error_mm": rep.goal_error_mm,
        "bound_rms_position_mm": REPRODUCTION_BOUND.rms_position_mm,
        "bound_max_position_mm": REPRODUCTION_BOUND.max_position_mm,
        "bound_max_angle_deg": REPRODUCTION_BOUND.max_angle_deg,
        "goal_mismatch_mm": learned.goal_mismatch_mm,
        "goal_mismatch_deg": learned.goal_mismatch_deg,
        "forced": bool(learned.problems),
        "problems": list(learned.problems),
        "replay_mean_force_n": skill.replay_mean_force_n,
    }
    if args.json:
        print_json(summary)
    else:
        pre_text = "" if pre.is_identity else f" (after {_describe(pre)})"
        print(
            f"skill tau = {skill.dmp.tau:.2f} s{pre_text}, reproduction rms "
            f"{rep.rms_position_mm:.2f} mm (max {rep.max_position_mm:.2f} mm, "
            f"{rep.max_angle_deg:.2f}°) -> {path}"
        )
        for problem in learned.problems:
            print(f"WARNING (--force): {problem}")
    return 0


def _describe(pre: Any) -> str:
    parts = []
    if pre.resample_hz is not None:
        parts.append(f"resampling at {pre.resample_hz:g} Hz")
    if pre.lowpass_hz is not None:
        parts.append(f"low-pass {pre.lowpass_hz:g} Hz")
    return ", ".join(parts)
