"""Benchmark: how sensor noise in a demonstration degrades the learned skill, and the bound.

The tuning set of ``timbertwin.twin.learning.REPRODUCTION_BOUND``: the demonstration
of ``timbertwin teach --seed 0`` (a file given with ``--demo``, else taught here, about
30 s) and a minimum-jerk demonstration (8 s between 0.5 s holds,
``minimum_jerk_demo(8.0, 2001, rng=default_rng(99), still_start_s=0.5,
still_end_s=0.5)``), each resampled at 250 Hz with white noise of 0.3 mm per axis and
0.3 mrad per rotation axis added, noise seeds 0, 1, 2 (``--seeds``); each learned as
recorded and with ``lowpass_hz`` 5 and 10. The tests use other seeds (10 and up).
Errors are the rollout against the recording (its own noise included).

    python benchmarks/learn_noise.py [--demo demo.csv] [--seeds 0,1,2] [--json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

NOISE_POSITION_M = 3e-4
NOISE_ANGLE_RAD = 3e-4
RATE_HZ = 250.0


def noisy(demo, rng):  # type: ignore[no-untyped-def]
    from timbertwin.spatial import quat_exp, quat_mul

    p = demo.position + rng.normal(scale=NOISE_POSITION_M, size=demo.position.shape)
    r = rng.normal(scale=NOISE_ANGLE_RAD, size=(demo.n_samples, 3))
    return replace(demo, position=p, quat_wxyz=quat_mul(quat_exp(0.5 * r), demo.quat_wxyz))


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--demo", type=Path, default=None, help="a taught demonstration file")
    ap.add_argument("--seeds", default="0,1,2", help="noise seeds")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()

    from timbertwin.demo import load_demonstration, minimum_jerk_demo, resample
    from timbertwin.twin.learning import (
        REPRODUCTION_BOUND,
        Preprocessing,
        joint_goal,
        learn_skill,
        taught_joint,
    )
    from timbertwin.twin.skill import joint_params

    path = args.demo
    if path is None:
        path = Path(tempfile.mkdtemp(prefix="tt-bench-learn-")) / "demo.csv"
        cmd = [sys.executable, "-m", "timbertwin", "teach", "--out", str(path)]
        subprocess.run(cmd, check=True, capture_output=True)
    taught = load_demonstration(path)
    joint, T_joint = taught_joint(taught.metadata.extra)
    assert joint is not None and T_joint is not None
    mj = minimum_jerk_demo(
        8.0, 2001, rng=np.random.default_rng(99), still_start_s=0.5, still_end_s=0.5
    )
    from timbertwin.design.joint import CrossLapJoint

    j0 = CrossLapJoint()
    # the joint pose that puts the default joint's goal at the minimum-jerk demo's end
    T_mj = mj.goal_pose @ (j0.T_joint_inserted_final @ j0.T_inserted_tcp).inverse()
    assert np.allclose(joint_goal(joint_params(j0), T_mj).position, mj.goal_pose.position)
    bases = {
        "taught": (taught, joint, T_joint),
        "minimum-jerk": (mj, joint_params(j0), T_mj),
    }
    rows = []
    for name, (base, jp, T) in bases.items():
        cases = [("clean", base, None)]
        for seed in (int(s) for s in args.seeds.split(",")):
            d = noisy(resample(base, RATE_HZ), np.random.default_rng(seed))
            cases += [(f"noisy seed {seed}", d, hz) for hz in (None, 5.0, 10.0)]
        for label, demo, hz in cases:
            out = learn_skill(
                demo, joint=jp, T_world_joint=T, preprocessing=Preprocessing(lowpass_hz=hz)
            )
            r = out.reproduction
            rows.append(
                {
                    "demo": name,
                    "case": label,
                    "lowpass_hz": hz,
                    "rms_position_mm": r.rms_position_mm,
                    "max_position_mm": r.max_position_mm,
                    "max_angle_deg": r.max_angle_deg,
                    "accepted": not r.breaches(REPRODUCTION_BOUND),
                }
            )
    if args.json:
        print(json.dumps({"bound": vars(REPRODUCTION_BOUND), "rows": rows}, allow_nan=False))
        return
    b = REPRODUCTION_BOUND
    print(
        f"bound: rms {b.rms_position_mm:g} mm, max {b.max_position_mm:g} mm, "
        f"{b.max_angle_deg:g} deg"
    )
    print(
        f"{'demo':13s} {'case':14s} {'lowpass':>7s} {'rms mm':>8s} {'max mm':>8s} "
        f"{'max deg':>8s}  accepted"
    )
    for r in rows:
        hz = "-" if r["lowpass_hz"] is None else f"{r['lowpass_hz']:g}"
        print(
            f"{r['demo']:13s} {r['case']:14s} {hz:>7s} {r['rms_position_mm']:8.2f} "
            f"{r['max_position_mm']:8.2f} {r['max_angle_deg']:8.3f}  {r['accepted']}"
        )


if __name__ == "__main__":
    main()
