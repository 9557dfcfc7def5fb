"""Per-tick costs of the simulated cell: physics, servo IK, sensor, the full servo tick.

Prints a table of medians over repeats (the machine is shared: numbers are noisy) and,
with ``--json``, one JSON object with the units in the keys. Peers in the same run:
the closed-form servo IK vs one damped-least-squares step on MuJoCo's ``mj_jacSite``
(the SIM_NOTES baseline, 120-175 µs per tick).

With ``--skill PATH`` (a skill JSON saved by ``timbertwin.twin.skill.save_skill``) it also
times one complete simulated insertion per arm (the first execution of a one-pair
campaign: build the joint cell, execute about 14 s of motion at 500 Hz, release, judge),
wall and process CPU time, and the real-time factor of the execution itself.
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


def time_executions(skill_path: str, repeats: int) -> dict[str, float]:
    """Median wall / CPU time of one campaign execution per arm, and its real-time factor."""
    import timbertwin.twin.execution as execution
    from timbertwin.experiments.campaign import CampaignConfig, Workspace, plan_campaign
    from timbertwin.experiments.sim_executor import SimExecutionSettings, run_sim_execution
    from timbertwin.twin.skill import load_skill

    skill = load_skill(skill_path)
    ws = Workspace(angle_min_rad=np.deg2rad(120), angle_max_rad=np.deg2rad(240), z_m=0.15)
    specs = plan_campaign(CampaignConfig(name="bench", n=1, seed=1, workspace=ws))
    settings = SimExecutionSettings(skill=skill.to_dict())
    inner = execution.execute_skill
    spent: list[float] = []

    def timed(*args: object, **kw: object) -> object:
        t0 = time.process_time()
        try:
            return inner(*args, **kw)  # type: ignore[arg-type]
        finally:
            spent.append(time.process_time() - t0)

    out: dict[str, float] = {}
    execution.execute_skill = timed  # type: ignore[assignment]
    try:
        for spec in specs:
            wall, cpu, spent[:] = [], [], []
            for _ in range(repeats):
                t0, c0 = time.perf_counter(), time.process_time()
                outcome = run_sim_execution(settings, spec)
                wall.append(time.perf_counter() - t0)
                cpu.append(time.process_time() - c0)
            motion = float(outcome.metrics["duration_s"])
            exe = float(np.median(spent))
            out[f"{spec.arm}_motion_s"] = motion
            out[f"{spec.arm}_execution_wall_s"] = float(np.median(wall))
            out[f"{spec.arm}_execution_cpu_s"] = float(np.median(cpu))
            out[f"{spec.arm}_execute_skill_cpu_s"] = exe
            out[f"{spec.arm}_tick_cpu_us"] = exe / (motion / 0.002) * 1e6
            out[f"{spec.arm}_real_time_factor_cpu"] = motion / exe
    finally:
        execution.execute_skill = inner
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("-n", type=int, default=1000, help="ticks per repeat")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--skill", type=str, default=None, help="skill JSON: time full executions")
    ap.add_argument("--executions", type=int, default=3, help="executions per arm (--skill)")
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
        res["get_tcp_matrix_us"] = median_us(robot.get_tcp_matrix, a.n, a.repeats)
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
    if a.skill is not None:
        res.update(time_executions(a.skill, a.executions))
    if a.json:
        print(json.dumps(res))
        return
    print(f"{'quantity':34s} {'median':>10s}")
    for k, v in res.items():
        print(f"{k:34s} {v:10.1f}")


if __name__ == "__main__":
    main()
