"""Per-tick costs of the simulated cell: physics, servo IK, sensor, the full servo tick.

Prints a table of medians over repeats (the machine is shared: numbers are noisy) and,
with ``--json``, one JSON object with the units in the keys. Peers in the same run:
the closed-form servo IK vs one damped-least-squares step on MuJoCo's ``mj_jacSite``
(the SIM_NOTES baseline, 120-175 µs per tick).
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable

import mujoco
import numpy as np

from timbertwin.robot import SimRobot
from timbertwin.robot.sim import top_grasp_in_stud
from timbertwin.spatial import Pose


def median_us(f: Callable[[], object], n: int, repeats: int) -> float:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(n):
            f()
        out.append((time.perf_counter() - t) / n * 1e6)
    return float(np.median(out))


def mj_dls_tick(robot: SimRobot, target: np.ndarray) -> Callable[[], None]:
    """One DLS step on ``mj_jacSite`` at the flange (the baseline of SIM_NOTES)."""
    m, d = robot._model, robot._data
    site = m.site("flange").id
    jp = np.zeros((3, m.nv))
    jr = np.zeros((3, m.nv))

    def step() -> None:
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_jacSite(m, d, jp, jr, site)
        J = np.vstack([jp[:, :6], jr[:, :6]])
        e = np.zeros(6)
        e[:3] = target - d.site_xpos[site]
        _ = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), e)

    return step


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("-n", type=int, default=1000, help="ticks per repeat")
    ap.add_argument("--repeats", type=int, default=5)
    a = ap.parse_args()
    res: dict[str, float] = {}
    with SimRobot() as robot:
        P = robot.get_tcp_pose()
        T = robot._T_base_world @ P.as_matrix() @ robot._T_tcp_flange
        m, d = robot._model, robot._data
        res["mj_step_us"] = median_us(lambda: mujoco.mj_step(m, d), a.n, a.repeats)
        res["servo_ik_closed_form_us"] = median_us(
            lambda: robot._servo.solve(T, robot._q_cmd), a.n, a.repeats
        )
        res["dls_mj_jacsite_us"] = median_us(
            mj_dls_tick(robot, d.site_xpos[robot._ids.flange_site].copy()), a.n, a.repeats
        )
        res["servo_tick_free_us"] = median_us(lambda: robot.servo_cartesian(P), a.n, a.repeats)
        res["get_tcp_pose_us"] = median_us(robot.get_tcp_pose, a.n, a.repeats)
        res["get_wrench_ext_us"] = median_us(robot.get_wrench_ext, a.n, a.repeats)
        # holding a stud, resting it on the table (contacts in every step)
        G = robot.stud_pose("inserted") @ top_grasp_in_stud(robot.cell.stud("inserted"))
        robot.move_linear(Pose(G.position + np.r_[0, 0, 0.05], G.quat_wxyz), speed_m_s=0.5)
        robot.move_linear(G, speed_m_s=0.1)
        robot.set_gripper(True)
        res["contacts_in_grasp"] = float(d.ncon)
        res["servo_tick_grasp_contact_us"] = median_us(
            lambda: robot.servo_cartesian(G), a.n, a.repeats
        )
        res["twin_tick_estimate_us"] = (
            res["servo_tick_grasp_contact_us"] + res["get_tcp_pose_us"] + res["get_wrench_ext_us"]
        )
    res["real_time_factor_servo_only"] = 2000.0 / res["servo_tick_grasp_contact_us"]
    if a.json:
        print(json.dumps(res))
        return
    print(f"{'quantity':34s} {'median':>10s}")
    for k, v in res.items():
        print(f"{k:34s} {v:10.1f}")


if __name__ == "__main__":
    main()
