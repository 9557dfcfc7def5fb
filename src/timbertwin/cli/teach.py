"""``timbertwin teach``: record a kinesthetic demonstration of the cross-lap joint.

Headless (default): a simulated operator guides the simulated UR10e in free drive
along the joint's insertion path with human variability (seeded), recording eq. 1 at
500 Hz; the recorded joints are then replayed in position control for the wrench of
eq. 2. Both are saved in one demonstration file (``.csv`` or ``.npz``).

``--interactive`` (needs a display): the MuJoCo viewer opens on the cell in free drive;
drag the tool (double-click it, then Ctrl + right mouse button drags with a force) to
guide the stud; keys: ``R`` start / stop recording, ``G`` gripper, ``Esc`` or closing
the window ends. The replay for eq. 2 follows as in the headless mode.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from timbertwin.cli._common import add_json_option, output_file, print_json
from timbertwin.errors import ConfigurationError, DemonstrationError
from timbertwin.spatial import Pose, quat_wxyz_from_axis_angle


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "teach",
        help="record a kinesthetic demonstration of the joint",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("demonstration.csv"), help="file (.csv/.npz)")
    p.add_argument("--seed", type=int, default=0, help="seed of the operator and the sensor")
    p.add_argument(
        "--duration-s",
        type=float,
        default=5.0,
        help="operator's nominal duration (about 8.8 s recorded with pauses and holds)",
    )
    p.add_argument(
        "--joint-xy-m",
        type=float,
        nargs=2,
        default=(-0.75, 0.2),
        metavar=("X", "Y"),
        help="joint centre on the table, world frame [m]",
    )
    p.add_argument("--joint-z-m", type=float, default=0.15, help="joint centre height [m]")
    p.add_argument("--joint-yaw-deg", type=float, default=17.0, help="joint yaw [deg]")
    p.add_argument("--interactive", action="store_true", help="guide the arm in the viewer")
    add_json_option(p)
    return p


def joint_pose(args: argparse.Namespace) -> Pose:
    x, y = args.joint_xy_m
    return Pose(
        [x, y, args.joint_z_m],
        quat_wxyz_from_axis_angle([0.0, 0.0, 1.0], math.radians(args.joint_yaw_deg)),
    )


def run(args: argparse.Namespace) -> int:
    from timbertwin.demo import save_demonstration
    from timbertwin.design.joint import CrossLapJoint
    from timbertwin.twin.sim.joint_cell import joint_cell_spec
    from timbertwin.twin.sim.teach import OperatorVariability, teach_demonstration

    output_file(args.out)  # before the work: a bad --out fails at once
    joint = CrossLapJoint()
    T = joint_pose(args)
    spec = joint_cell_spec(joint, T)
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    if args.interactive:
        demo = _interactive(spec, joint, T, rng)
    else:
        var = OperatorVariability(duration_s=args.duration_s)
        demo = teach_demonstration(spec, joint, T, rng=rng, variability=var)
    path = save_demonstration(demo, args.out)
    assert demo.wrench is not None
    summary = {
        "file": str(path),
        "samples": demo.n_samples,
        "duration_s": demo.duration_s,
        "replay_peak_force_n": float(np.max(np.linalg.norm(demo.wrench[:, :3], axis=1))),
        "replay_mean_force_n": float(np.mean(np.linalg.norm(demo.wrench[:, :3], axis=1))),
        "wall_s": time.perf_counter() - t0,
        "mode": "interactive" if args.interactive else "simulated-operator",
    }
    if args.json:
        print_json(summary)
    else:
        print(
            f"taught {demo.n_samples} samples ({demo.duration_s:.1f} s, {summary['mode']}); "
            f"replay peak {summary['replay_peak_force_n']:.1f} N -> {path}"
        )
    return 0


def _interactive(spec: Any, joint: Any, T_world_joint: Pose, rng: np.random.Generator) -> Any:
    """Free drive in the MuJoCo viewer; returns the demonstration with its replay wrench.

    Not exercised by the tests (no display in CI); the recording and the replay are the
    same functions as in the headless mode.
    """
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        raise ConfigurationError(
            "--interactive needs a display (DISPLAY or WAYLAND_DISPLAY); without one the "
            "simulated operator teaches (drop --interactive)"
        )
    import mujoco.viewer

    from timbertwin.demo import DemoMetadata, Demonstration
    from timbertwin.twin.replay import replay_wrench
    from timbertwin.twin.sim.joint_cell import open_joint_cell

    state = {"recording": False, "done": False, "gripper": True}
    rows: list[tuple[float, Any, Any, Any]] = []

    def key(keycode: int) -> None:
        if keycode == ord("R"):
            state["recording"] = not state["recording"]
            if not state["recording"] and rows:
                state["done"] = True
        elif keycode == ord("G"):
            state["gripper"] = not state["gripper"]
        elif keycode == 256:  # Esc
            state["done"] = True

    robot = open_joint_cell(spec, rng=rng)
    try:
        robot.set_free_drive(True)
        model, data = robot._model, robot._data  # the viewer needs MuJoCo's own objects
        with mujoco.viewer.launch_passive(model, data, key_callback=key) as viewer:
            t_rec = None
            while viewer.is_running() and not state["done"]:
                tick = time.perf_counter()
                robot.step_idle(robot.control_period_s)
                if state["gripper"] != (robot.grasped_stud() is not None):
                    robot.set_free_drive(False)
                    robot.set_gripper(bool(state["gripper"]))
                    robot.set_free_drive(True)
                if state["recording"]:
                    now = robot.get_time()
                    t_rec = now if t_rec is None else t_rec
                    P = robot.get_tcp_pose()
                    q = robot.get_joint_positions()
                    rows.append((now - t_rec, P.position, P.quat_wxyz, q))
                viewer.sync()
                time.sleep(max(0.0, robot.control_period_s - (time.perf_counter() - tick)))
        robot.set_free_drive(False)
    finally:
        robot.disconnect()
    if len(rows) < 3:
        raise DemonstrationError("nothing was recorded: press R to start and stop recording")
    t = np.array([r[0] for r in rows])
    demo = Demonstration(
        t,
        np.array([r[1] for r in rows]),
        np.array([r[2] for r in rows]),
        joints=np.array([r[3] for r in rows]),
        metadata=DemoMetadata(source="kinesthetic-viewer", robot="UR10e", frame="world"),
    )
    robot = open_joint_cell(spec, rng=rng)
    try:
        return demo.with_wrench(replay_wrench(robot, demo))
    finally:
        robot.disconnect()
