"""Draw docs/img/joint.png and docs/img/joint_phases.png (run: MUJOCO_GL=egl python ...)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mujoco
import numpy as np
from matplotlib.patches import Polygon

from timbertwin.design.joint import CrossLapJoint, JointPhase
from timbertwin.robot.sim.joint_scene import JointScene
from timbertwin.spatial import Pose

OUT = Path(__file__).resolve().parent
WOOD_R, WOOD_I = "#c49a6c", "#8fb3d9"


def render(
    scene: JointScene, T: Pose, azimuth: float, elevation: float, distance: float, z: float = 0.0
) -> np.ndarray:
    scene.reset(T)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = (0.0, 0.0, z)
    cam.distance, cam.azimuth, cam.elevation = distance, azimuth, elevation
    with mujoco.Renderer(scene.model, 720, 960) as r:
        r.update_scene(scene.data, camera=cam)
        return r.render()


def section(
    ax: plt.Axes, j: CrossLapJoint, T: Pose, title: str, path_yz: np.ndarray | None
) -> None:
    """The y-z section through the crossing (x = 0), in J [mm]."""
    for poly in j.inserted_profile():
        pts = np.c_[np.zeros(len(poly)), poly]
        yz = T.transform_points(pts)[:, 1:] * 1e3
        ax.add_patch(Polygon(yz, closed=True, fc=WOOD_I, ec="#4a6f96", lw=0.4))
    y0 = j.profile_half_length_m
    for s in (1.0, -1.0):
        lo, hi = sorted((s * y0, s * 0.5 * j.inserted_length_m))
        h = 0.5 * j.height_m
        rect = np.array([[0, lo, -h], [0, hi, -h], [0, hi, h], [0, lo, h]])
        ax.add_patch(
            Polygon(T.transform_points(rect)[:, 1:] * 1e3, fc=WOOD_I, ec="#4a6f96", lw=0.4)
        )
    ax.add_patch(Polygon(j.neck_polygon() * 1e3, fc=WOOD_R, ec="#7a5230", lw=0.8))
    if path_yz is not None:
        ax.plot(path_yz[:, 0], path_yz[:, 1], "k--", lw=0.8)
    ax.plot([-150, 150], [-30, -30], color="0.6", lw=0.6)
    ax.set_xlim(-110, 110)
    ax.set_ylim(-70, 190)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("y [mm]")


def main() -> None:
    j = CrossLapJoint()
    scene = JointScene(j)
    path = j.insertion_path(n=400)
    keys = j.key_poses()
    hole_yz = path.position[:, 1:] * 1e3

    # --- joint.png: 3-D views (assembled; stud at the start of interlocking) + section
    fig = plt.figure(figsize=(13, 4.6))
    img1 = render(scene, keys[JointPhase.APPROACH], 30, -8, 0.5, 0.07)
    img2 = render(scene, j.T_joint_inserted_final, 135, -28, 0.42)
    for k, (img, title) in enumerate(
        [(img1, "start of the approach: neck of R, channel of I"), (img2, "assembled (final pose)")]
    ):
        ax = fig.add_subplot(1, 3, k + 1)
        ax.imshow(img[60:660, 80:880])
        ax.set_axis_off()
        ax.set_title(title, fontsize=10)
    ax = fig.add_subplot(1, 3, 3)
    section(ax, j, j.T_joint_inserted_final, "section x = 0, final pose", None)
    ax.set_xlim(-45, 45)
    ax.set_ylim(-40, 40)
    ax.annotate("neck (R)", (0, 0), ha="center", fontsize=8)
    ax.annotate("channel", (-16, -30), (-42, -38), fontsize=8, arrowprops={"arrowstyle": "-"})
    ax.annotate("tooth", (14, -5), (30, 5), fontsize=8, arrowprops={"arrowstyle": "-"})
    ax.annotate("hook", (8, -26), (25, -37), fontsize=8, arrowprops={"arrowstyle": "-"})
    ax.set_ylabel("z [mm]")
    fig.tight_layout()
    fig.savefig(OUT / "joint.png", dpi=110)
    plt.close(fig)

    # --- joint_phases.png: the four phases of Fig. 8 as sections in J
    fig, axes = plt.subplots(1, 4, figsize=(15, 4.8), sharey=True)
    a, b = path.phase_range(JointPhase.INTERLOCKING)
    frames = [
        ("1 approach (start)", keys[JointPhase.APPROACH]),
        ("2 alignment (entry of the lead-in)", keys[JointPhase.ALIGNMENT]),
        ("3 interlocking (half way)", path.pose_at(0.5 * (a + b))),
        ("4 final", j.T_joint_inserted_final),
    ]
    for ax, (title, T) in zip(axes, frames, strict=True):
        section(ax, j, T, title, hole_yz)
    axes[0].set_ylabel("z [mm]")
    axes[1].annotate(
        "path of the hole centre", (0, 150), (10, 170), fontsize=8, arrowprops={"arrowstyle": "-"}
    )
    fig.suptitle(
        "Insertion path in the joint frame (section through the crossing; R's neck brown, I blue;"
        " grey line: the table plane z = -h/2)",
        fontsize=10,
    )
    fig.tight_layout(rect=(0.0, 0.03, 1.0, 0.97))
    fig.savefig(OUT / "joint_phases.png", dpi=100)
    plt.close(fig)


if __name__ == "__main__":
    os.environ.setdefault("MUJOCO_GL", "egl")
    main()
