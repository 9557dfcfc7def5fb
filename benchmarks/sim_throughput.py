"""Simulated cell throughput: one complete adaptive insertion of the cross-lap joint.

One execution = the skill (a Cartesian DMP of about 10 s, learned from a machine-like
operator's timing of the joint's ideal path) run by ``execute_skill`` on ``SimRobot``:
1 ms physics, 500 Hz control with IK, DMP, force coupling and the F/T sensor model,
against a 1 mm misplaced receiving stud (so contact and adaptation are in the loop).
Prints control steps per second and the real-time factor (median over ``--runs``), and
with ``--success-batch N`` a seeded batch of N paired executions (position control vs
adaptation) with the ``paper`` disturbance profile, from a taught demonstration.

    python benchmarks/sim_throughput.py [--runs 5] [--success-batch 20] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from timbertwin.design.joint import CrossLapJoint
from timbertwin.dmp import CartesianDMP
from timbertwin.errors import UnreachableError
from timbertwin.robot.sim import SensorSpec
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle
from timbertwin.twin.execution import AdaptationConfig, execute_skill
from timbertwin.twin.sim.joint_cell import (
    joint_cell_spec,
    joint_state,
    open_joint_cell,
)
from timbertwin.twin.sim.profiles import PAPER
from timbertwin.twin.sim.teach import OperatorVariability, operator_for_joint, teach_demonstration
from timbertwin.twin.skill import tcp_goal_for_joint

JOINT = CrossLapJoint()
T_WORLD_JOINT = Pose([-0.75, 0.2, 0.15], quat_wxyz_from_axis_angle([0, 0, 1], 0.3))
SENSOR = SensorSpec(noise_force_n=1.5, noise_torque_nm=0.05)


def nominal_skill(duration_s: float = 8.0) -> CartesianDMP:
    """A DMP of the ideal path, timed by a machine-like operator (no simulation)."""
    op = operator_for_joint(
        JOINT,
        T_WORLD_JOINT,
        rng=np.random.default_rng(0),
        variability=OperatorVariability.none(duration_s),
    )
    p, q = [], []
    while not op.done:
        x = op.step(0.002, np.zeros(6))
        p.append(x.position)
        q.append(x.quat_wxyz)
    t = 0.002 * np.arange(len(p))
    return CartesianDMP.fit(t, np.array(p), np.array(q))


def throughput(runs: int) -> dict[str, Any]:
    cdmp = nominal_skill()
    spec = joint_cell_spec(JOINT, T_WORLD_JOINT, placement_error=Pose([1.0e-3, 0.0, 0.0]))
    rates, rtfs, seated = [], [], []
    for i in range(runs):
        with open_joint_cell(spec, rng=np.random.default_rng(i), sensor=SENSOR) as robot:
            coupling = AdaptationConfig().make_coupling(cdmp)
            t0 = time.perf_counter()
            res = execute_skill(robot, cdmp, coupling)
            wall = time.perf_counter() - t0
            seated.append(all(joint_state(robot, spec.joint)))
        rates.append(res.n_samples / wall)
        rtfs.append(float(res.t[-1]) / wall)
    return {
        "motion_s": float(res.t[-1]),
        "control_steps": int(res.n_samples),
        "physics_steps": int(res.n_samples * 2),
        "control_steps_per_s": float(np.median(rates)),
        "real_time_factor": float(np.median(rtfs)),
        "seated_runs": int(sum(seated)),
        "runs": runs,
    }


def success_batch(n: int) -> dict[str, Any]:
    """N paired runs (same draw: position control, then adaptation) at random poses."""
    spec = joint_cell_spec(JOINT, T_WORLD_JOINT)
    demo = teach_demonstration(
        spec, JOINT, T_WORLD_JOINT, rng=np.random.default_rng(1), robot_kwargs={"sensor": SENSOR}
    )
    cdmp = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz)
    out: dict[str, list[dict[str, Any]]] = {"position_control": [], "adaptive": []}
    for i in range(n):
        rng = np.random.default_rng(1000 + i)
        T = Pose(
            [rng.uniform(-0.9, -0.55), rng.uniform(-0.35, 0.35), 0.15],
            quat_wxyz_from_axis_angle([0, 0, 1], rng.uniform(-0.8, 0.8)),
        )
        d = PAPER.draw(rng)
        sensor = SensorSpec(noise_force_n=d.noise_force_n, noise_torque_nm=d.noise_torque_nm)
        moved = cdmp.modulated(goal=tcp_goal_for_joint(JOINT, T), method="rigid")
        try:
            cell = joint_cell_spec(
                JOINT,
                T,
                placement_error=d.placement_error,
                grasp_offset=d.grasp_offset,
                clearance_m=d.clearance_m,
                friction=d.friction,
            )
        except UnreachableError:
            continue
        for name in out:
            coupling = AdaptationConfig().make_coupling(moved) if name == "adaptive" else None
            with open_joint_cell(cell, rng=np.random.default_rng(i), sensor=sensor) as robot:
                res = execute_skill(robot, moved, coupling)
                seated, locked = joint_state(robot, cell.joint)
            out[name].append(
                {
                    "ok": bool(seated and locked and not res.stopped),
                    "stopped": res.stopped,
                    "peak_force_n": res.peak_force_n,
                    "peak_torque_nm": res.peak_torque_nm,
                }
            )
    summary: dict[str, Any] = {"runs": len(out["adaptive"])}
    for name, rows in out.items():
        summary[f"{name}_success"] = int(sum(r["ok"] for r in rows))
        summary[f"{name}_stops"] = int(sum(r["stopped"] for r in rows))
        summary[f"{name}_median_peak_force_n"] = float(np.median([r["peak_force_n"] for r in rows]))
        summary[f"{name}_max_peak_force_n"] = float(np.max([r["peak_force_n"] for r in rows]))
    summary["peak_force_ratio_median"] = float(
        np.median(
            [
                a["peak_force_n"] / max(p["peak_force_n"], 1e-9)
                for a, p in zip(out["adaptive"], out["position_control"], strict=True)
            ]
        )
    )
    return summary


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=5, help="timed executions (median)")
    ap.add_argument("--success-batch", type=int, default=0, metavar="N", help="paired batch")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()
    result: dict[str, Any] = {"throughput": throughput(args.runs)}
    if args.success_batch > 0:
        result["success_batch"] = success_batch(args.success_batch)
    if args.json:
        print(json.dumps(result))
        return 0
    th = result["throughput"]
    print("| quantity | value |\n| --- | --- |")
    print(f"| motion [s] | {th['motion_s']:.2f} |")
    print(f"| control steps (500 Hz) | {th['control_steps']} |")
    print(f"| physics steps (1 ms) | {th['physics_steps']} |")
    print(
        f"| control steps per second (median of {th['runs']}) | {th['control_steps_per_s']:.0f} |"
    )
    print(f"| real-time factor | {th['real_time_factor']:.1f}x |")
    print(f"| seated and locked | {th['seated_runs']}/{th['runs']} |")
    if "success_batch" in result:
        sb = result["success_batch"]
        print(
            f"\n| paired batch (paper profile, {sb['runs']} runs) | position control | adaptive |"
        )
        print("| --- | --- | --- |")
        for key, label in (
            ("success", "seated, locked, no stop"),
            ("stops", "protective stops"),
            ("median_peak_force_n", "median peak force [N]"),
            ("max_peak_force_n", "max peak force [N]"),
        ):
            a, b = sb[f"position_control_{key}"], sb[f"adaptive_{key}"]
            fmt = "{:.1f}" if isinstance(a, float) else "{}"
            print(f"| {label} | {fmt.format(a)} | {fmt.format(b)} |")
        ratio = sb["peak_force_ratio_median"]
        print(f"| median peak-force ratio adaptive / position | | {ratio:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
