"""A drawing of the truss (PNG and SVG): studs coloured by axial force, joints
numbered, every stud's step number and name on it. matplotlib (Agg) is imported
only inside :func:`draw_truss`.

The drawing is a plan view in the world frame (the frame of ``plan.json``, of the
messages and of ``assembly.stl``), and its step numbers are the ones every message
uses (:func:`~timbertwin.design.plan.step_number`, from 1)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from timbertwin.design.plan import step_number
from timbertwin.design.planner import PlannedDesign
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, axis_label


@dataclass(eq=False)
class _Sheet:
    """What every layer of the drawing shares: the axes, the plan view, the colours."""

    plt: Any
    fig: Any
    ax: Any
    design: PlannedDesign
    span: FloatArray
    lim_pts: list[FloatArray]

    def world(self, xy: FloatArray) -> FloatArray:
        """Truss-frame points (N, 2) in the slab plane -> world (N, 2) (plan view)."""
        a = np.atleast_2d(np.asarray(xy, dtype=float))
        pts3 = np.column_stack([a, np.zeros(len(a))])
        out: FloatArray = self.design.plan.T_world_truss.transform_points(pts3)[:, :2]
        return out


def _robot_colours(design: PlannedDesign) -> dict[str, str]:
    palette = ["tab:green", "tab:purple", "tab:orange", "tab:cyan"]
    return {r.name: palette[k % len(palette)] for k, r in enumerate(design.plan.cell.robots)}


def _cell_layer(sh: _Sheet, reach_radius_m: float, Circle: Any) -> None:
    """Tables, robot bases and their reach circles."""
    ax, plan = sh.ax, sh.design.plan
    robot_colour = _robot_colours(sh.design)
    for x0, y0, x1, y1 in plan.cell.tables_m:
        c = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]])
        ax.plot(c[:, 0], c[:, 1], "-", color="0.6", lw=0.8, zorder=0)
        sh.lim_pts.append(c)
    ax.plot([], [], "-", color="0.6", lw=0.8, label="tables")
    for rb in plan.cell.robots:
        b = rb.T_world_base.position[:2]
        col = robot_colour[rb.name]
        ax.add_patch(Circle((float(b[0]), float(b[1])), 0.095, fc=col, ec="k", zorder=3))
        ax.add_patch(Circle((float(b[0]), float(b[1])), reach_radius_m, fill=False, ec=col, lw=0.9))
        ax.text(float(b[0]), float(b[1]) - 0.16, rb.name, ha="center", va="top", fontsize=7)
        ax.plot([], [], "o", ms=7, mfc=col, mec="k", ls="", label=f"{rb.name} base, reach")
        sh.lim_pts.append(b[None])


def _stud_labels(sh: _Sheet) -> None:
    """On each stud its step number over its name, ringed in its robot's colour."""
    plan, st = sh.design.plan, sh.design.structure
    step_of = {name: step_number(k) for k, name in enumerate(plan.order)}
    robot_colour = _robot_colours(sh.design)
    ring = {st_.stud: robot_colour.get(st_.robot or "", "red") for st_ in plan.steps}
    for s in st.studs:
        c = sh.world(s.centre_m)[0]
        sh.ax.text(
            float(c[0]),
            float(c[1]),
            f"{step_of[s.name]}\n{s.name}",
            ha="center",
            va="center",
            fontsize=5.5,
            fontweight="bold",
            linespacing=1.0,
            zorder=5,
            gid=f"step-{step_of[s.name]}-{s.name}",
            bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": ring[s.name], "lw": 0.9},
        )


def _joint_layer(sh: _Sheet) -> dict[int, str]:
    """Joint markers (filled: interlocking, hollow: layered) and numbers; the kinds."""
    ax, st = sh.ax, sh.design.structure
    kinds: dict[int, str] = {jp.crossing: jp.kind for jp in sh.design.placements}
    xy = sh.world(np.array([c.point_m for c in st.crossings]))
    inter = np.array([kinds[c.index] == "interlocking" for c in st.crossings])
    ax.scatter(xy[inter, 0], xy[inter, 1], s=9, c="k", zorder=6, linewidths=0.5)
    ax.scatter(
        xy[~inter, 0], xy[~inter, 1], s=9, c="white", edgecolors="k", zorder=6, linewidths=0.5
    )
    off = 0.006 * max(sh.span)
    for cr, p_cr in zip(st.crossings, xy, strict=True):
        ax.text(
            float(p_cr[0] + off),
            float(p_cr[1] + off),
            str(cr.index),
            fontsize=4.5,
            color="0.1",
            zorder=7,
        )
    return kinds


def _support_layer(sh: _Sheet, Circle: Any) -> None:
    """Supports, the spiral's support circle, the hubs and the tip load."""
    ax, st = sh.ax, sh.design.structure
    net = st.net
    nodes = sh.world(net.nodes_m)
    sup = nodes[net.supports]
    ax.plot(sup[:, 0], sup[:, 1], "k^", ms=7, zorder=4, label="support")
    if net.kind == "spiral":
        centre = sh.world(net.support_centre_m)[0]
        ax.add_patch(
            Circle(
                (float(centre[0]), float(centre[1])),
                net.support_radius_m,
                fill=False,
                ls="--",
                lw=0.8,
                ec="0.2",
            )
        )
    for k, r in st.hub_radius_m.items():
        ax.add_patch(
            Circle(
                (float(nodes[k, 0]), float(nodes[k, 1])), r, fill=False, ls=":", lw=0.6, ec="0.3"
            )
        )
    tip = nodes[net.load_node]
    R_xy = sh.design.plan.T_world_truss.rotation_matrix[:2, :2]
    f = R_xy @ np.asarray(st.tip_force_n, dtype=float)
    scale = 0.12 * max(sh.span) / max(float(np.hypot(*f)), 1e-9)
    ax.annotate("", xy=tip + f * scale, xytext=tip, arrowprops={"arrowstyle": "-|>", "lw": 1.5})
    label_at = tip + f * scale * 1.1
    ax.text(
        float(label_at[0]),
        float(label_at[1]),
        f"{np.hypot(*f) / 1000:.2g} kN",
        fontsize=7,
        ha="center",
        va="top",
    )


def _frame_and_legend(
    sh: _Sheet,
    fig_w: float,
    show_cell: bool,
    norm: Any,
    cmap: Any,
    kinds: dict[int, str],
    title: str | None,
) -> None:
    """Legend entries, limits, figure size, axis labels, colour bar and title."""
    ax, fig, plan, st = sh.ax, sh.fig, sh.design.plan, sh.design.structure
    ax.plot([], [], "o", ms=4, mfc="k", mec="k", ls="", label="interlocking joint (number)")
    ax.plot([], [], "o", ms=4, mfc="white", mec="k", ls="", label="layered joint, screwed")
    ax.plot([], [], "s", ms=7, mfc="white", mec="0.2", ls="", label="step number, stud name")
    ax.set_aspect("equal")
    pad = 0.06 * max(sh.span)
    allp = np.concatenate(sh.lim_pts)
    ax.set_xlim(allp[:, 0].min() - pad, allp[:, 0].max() + pad)
    lo_y = allp[:, 1].min() - pad - (0.2 if show_cell else 0.0)
    ax.set_ylim(lo_y, allp[:, 1].max() + pad)
    view = allp.max(axis=0) - np.array([allp[:, 0].min(), lo_y]) + 2 * pad
    fig.set_size_inches(fig_w, max(4.0, fig_w * view[1] / max(view[0], 1e-9) * 0.92 + 1.2))
    ax.set_xlabel(axis_label("x", "world"))
    ax.set_ylabel(axis_label("y", "world"))
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
    sm = sh.plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    cb = fig.colorbar(sm, ax=ax, shrink=0.8, pad=0.01)
    cb.set_label("axial force [kN] (tension +)")
    n_int = sum(1 for k in kinds.values() if k == "interlocking")
    ax.set_title(
        title
        or f"{st.net.kind} Michell truss: {len(st.studs)} studs, {len(st.crossings)} joints "
        f"({n_int} interlocking); on studs: step and name (ring: robot, red: "
        f"unreachable); {1000 * plan.cell.support_height_m:.0f} mm supports",
        fontsize=9,
    )


def draw_truss(
    design: PlannedDesign,
    paths: Sequence[str | Path],
    *,
    title: str | None = None,
    dpi: int = 200,
    show_cell: bool = True,
    reach_radius_m: float = 1.25,
) -> list[Path]:
    """Write the drawing to each path (format from the suffix: ``.png``, ``.svg``).

    A plan view in the world frame (x, y; the truss placed by ``T_world_truss``).
    Studs are drawn to scale, coloured by axial force (red tension, blue
    compression, white zero); a white label on each stud carries its step number
    (from 1, as in every message) over its name; joints are labelled with their
    number (``J`` omitted), interlocking ones with a filled marker, layered ones with
    a hollow one; supports are black. With ``show_cell`` the tables (grey outline),
    the robot bases and a circle of ``reach_radius_m`` about each (a UR10e with its
    TCP pointing down reaches about 1.25 m; the plan itself checks the inverse
    kinematics) are drawn; the label's ring has the colour of its robot, red if
    unreachable.
    """
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.collections import PolyCollection
        from matplotlib.colors import TwoSlopeNorm
        from matplotlib.patches import Circle
    except ImportError as e:  # pragma: no cover - optional dependency
        raise DesignError("the drawing needs matplotlib: pip install 'timbertwin[plot]'") from e
    st = design.structure
    forces = np.array([s.force_n for s in st.studs]) / 1000.0
    fmax = max(float(np.max(np.abs(forces))), 1e-9)
    norm = TwoSlopeNorm(vmin=-fmax, vcenter=0.0, vmax=fmax)
    cmap = plt.get_cmap("coolwarm")
    sh = _Sheet(plt, None, None, design, np.zeros(2), [])
    polys = [sh.world(s.corners_m()) for s in st.studs]
    pts = np.concatenate(polys)
    sh.span = pts.max(axis=0) - pts.min(axis=0)
    fig_w = 12.0
    fig_h = max(4.0, fig_w * sh.span[1] / max(sh.span[0], 1e-9) * 0.92 + 1.2)
    sh.fig, sh.ax = plt.subplots(figsize=(fig_w, fig_h))
    sh.fig.subplots_adjust(left=0.06, right=0.98, bottom=0.07, top=0.95)
    pc = PolyCollection(polys, facecolors=cmap(norm(forces)), edgecolors="0.25", linewidths=0.4)
    sh.ax.add_collection(pc)
    sh.lim_pts.append(pts)
    if show_cell:
        _cell_layer(sh, reach_radius_m, Circle)
    _stud_labels(sh)
    kinds = _joint_layer(sh)
    _support_layer(sh, Circle)
    _frame_and_legend(sh, fig_w, show_cell, norm, cmap, kinds, title)
    out = []
    for p in paths:
        path = Path(p)
        sh.fig.savefig(path, dpi=dpi)
        out.append(path)
    plt.close(sh.fig)
    return out
