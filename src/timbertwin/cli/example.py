"""``timbertwin example``: learn a skill from a generated demonstration, re-pose it, plot.

Needs no simulator: a minimum-jerk demonstration with a 120° rotation is generated,
a Cartesian DMP is fitted to it (eqs. 3–8), rolled out, and re-posed rigidly to
three new goal frames (docs/method.md, ``method="rigid"``) and with the paper's
eqs. 9–15 (``method="paper"``). Writes ``example.png`` and prints the errors.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from timbertwin.cli._common import output_dir, print_json
from timbertwin.demo.synthetic import minimum_jerk_demo
from timbertwin.dmp import CartesianDMP
from timbertwin.spatial import Pose, quat_angle, quat_wxyz_from_axis_angle


def add_parser(sub: Any) -> argparse.ArgumentParser:
    p: argparse.ArgumentParser = sub.add_parser(
        "example",
        help="learn, re-pose and plot a skill (no simulator)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", type=Path, default=Path("timbertwin_out/example"), help="output folder")
    p.add_argument("--n-basis", type=int, default=50, help="basis functions per dimension")
    p.add_argument("--seed", type=int, default=0, help="seed of the generated goals")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    return p


def run_example(out: Path, n_basis: int = 50, seed: int = 0) -> dict[str, Any]:
    """The example's computation; returns its summary (errors in mm and degrees)."""
    output_dir(out)
    rng = np.random.default_rng(seed)
    demo = minimum_jerk_demo(duration_s=2.0, n_samples=1000)
    skill = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz, n_basis=n_basis)
    traj = skill.rollout(dt=0.002)
    ref_p = np.stack([np.interp(traj.t, demo.t, demo.position[:, k]) for k in range(3)], axis=1)
    repro_mm = float(np.sqrt(np.mean(np.sum((traj.position - ref_p) ** 2, axis=1))) * 1e3)
    goals = []
    for _ in range(3):
        yaw = rng.uniform(-np.pi, np.pi)
        shift = rng.uniform([-0.3, -0.3, -0.1], [0.3, 0.3, 0.1])
        T = Pose(shift, quat_wxyz_from_axis_angle([0, 0, 1], yaw))
        goals.append(T @ demo.goal_pose)
    moved = [skill.modulated(goal=g, method="rigid").rollout(dt=0.002) for g in goals]
    paper = [skill.modulated(goal=g, method="paper").rollout(dt=0.002) for g in goals]
    goal_err = [
        {
            "method": m,
            "goal": i,
            "position_error_mm": float(np.linalg.norm(tr.position[-1] - g.position) * 1e3),
            "angle_error_deg": float(np.rad2deg(quat_angle(tr.quat_wxyz[-1], g.quat_wxyz))),
        }
        for m, trs in (("rigid", moved), ("paper", paper))
        for i, (tr, g) in enumerate(zip(trs, goals, strict=True))
    ]
    png = out / "example.png"
    _plot(png, demo.position, traj.position, moved, paper, goals)
    (out / "skill.json").write_text(skill.to_json(), encoding="utf-8")
    return {
        "reproduction_rmse_mm": repro_mm,
        "goals": goal_err,
        "figure": str(png),
        "skill": str(out / "skill.json"),
    }


def _plot(png: Path, demo_p: Any, repro_p: Any, moved: Any, paper: Any, goals: Any) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    ax.plot(*demo_p.T, "k-", lw=3, alpha=0.4, label="demonstration")
    ax.plot(*repro_p.T, "k--", lw=1, label="DMP reproduction")
    for i, (m, pp, g) in enumerate(zip(moved, paper, goals, strict=True)):
        ax.plot(*m.position.T, "-", color=f"C{i}", label=f"goal {i}: rigid re-posing")
        ax.plot(*pp.position.T, ":", color=f"C{i}", label=f"goal {i}: paper eqs. 9-15")
        ax.scatter(*g.position, color=f"C{i}", s=40, marker="*")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("One demonstration, learned once, re-posed to three goal frames")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    summary = run_example(args.out, n_basis=args.n_basis, seed=args.seed)
    if args.json:
        print_json(summary)
        return 0
    print(f"reproduction RMSE: {summary['reproduction_rmse_mm']:.4f} mm")
    for g in summary["goals"]:
        print(
            f"goal {g['goal']} ({g['method']:5s}): final error {g['position_error_mm']:.4f} mm, "
            f"{g['angle_error_deg']:.4f}°"
        )
    print(f"figure: {summary['figure']}\nskill:  {summary['skill']}")
    return 0
