"""Fabrication: watertight stud solids (manifold3d), STL files and the cutting table.

Each stud's solid is the union of its convex pieces
(:mod:`timbertwin.design.stud_geometry`), pieces that only touch being welded by
``weld_m``; hole pieces of a joint slightly off 90° are first intersected with the
stud's section. manifold3d guarantees a closed, oriented, 2-manifold result by vertex
index; :func:`~timbertwin.design.joint_solid.export_ready` makes it one by position too,
and :func:`write_stl` refuses any mesh that is not watertight as the file stores it.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from timbertwin.design.joint_solid import export_ready, manifold3d_module, piece_to_manifold
from timbertwin.design.joint_solid import mesh_arrays as mesh_arrays
from timbertwin.design.planner import PlannedDesign
from timbertwin.design.records import step_number
from timbertwin.design.stud_geometry import StudGeometry
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray


def stud_solid(geometry: StudGeometry, weld_m: float = 1e-6) -> Any:
    """The notched stud as a watertight ``manifold3d.Manifold`` in the stud frame."""
    m3d = manifold3d_module()
    parts = []
    for p, clip in zip(geometry.pieces, geometry.clip_boxes, strict=True):
        m = piece_to_manifold(p, weld_m)
        if clip is not None:
            m = m ^ piece_to_manifold(clip, 2 * weld_m)
        parts.append(m)
    solid = m3d.Manifold.batch_boolean(parts, m3d.OpType.Add)
    if solid.status() != m3d.Error.NoError or solid.is_empty():
        raise DesignError(f"stud {geometry.stud}: its solid is not a valid manifold")
    return solid


def is_watertight(faces: np.ndarray) -> bool:
    """Every undirected edge is shared by exactly two triangles, with opposite directions."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    directed = {tuple(x) for x in e.tolist()}
    if len(directed) != len(e):
        return False
    return all((b, a) in directed for a, b in directed)


READER_MERGE_M = 1e-8
"""Mesh readers merge vertices closer than this [m] (trimesh's merge tolerance)."""


def stl_defects(vertices: FloatArray, faces: np.ndarray) -> list[str]:
    """Why a triangle mesh is not watertight as an STL file stores it ([] if it is).

    The file keeps float32 positions only; a reader merges equal positions (and, like
    trimesh, positions closer than ``READER_MERGE_M``). The merged mesh must have no
    degenerate triangle and every edge in exactly two triangles, in opposite directions.
    """
    v32 = np.asarray(vertices, dtype=np.float32)
    uniq, inverse = np.unique(v32, axis=0, return_inverse=True)
    f = inverse.reshape(-1)[np.asarray(faces, dtype=np.int64)]
    defects: list[str] = []
    n_close = len(cKDTree(uniq.astype(np.float64)).query_pairs(READER_MERGE_M))
    if n_close:
        defects.append(f"{n_close} pairs of vertices closer than {READER_MERGE_M} m")
    n_degenerate = int(np.sum((f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])))
    if n_degenerate:
        defects.append(f"{n_degenerate} triangles with a repeated vertex")
    elif not is_watertight(f):
        defects.append("edges not shared by exactly two triangles in opposite directions")
    return defects


def write_stl(path: str | Path, vertices: FloatArray, faces: np.ndarray, name: str = "") -> Path:
    """Binary STL of a triangle mesh [m]; returns the path.

    Raises:
        DesignError: if the mesh would not be watertight in the file (:func:`stl_defects`);
            nothing is written then.
    """
    p = Path(path)
    defects = stl_defects(vertices, faces)
    if defects:
        raise DesignError(f"{p.name}: the mesh is not watertight as an STL: {'; '.join(defects)}")
    tri = vertices[faces]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    rec = np.zeros(len(faces), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["n"] = n
    rec["v"] = tri
    header = (f"timbertwin {name}".encode()[:80]).ljust(80, b" ")
    with p.open("wb") as fh:
        fh.write(header)
        fh.write(np.uint32(len(faces)).tobytes())
        fh.write(rec.tobytes())
    return p


def fabrication_table(design: PlannedDesign) -> list[dict[str, Any]]:
    """One row per notch (and one per plain stud): stud, length, notch position and angle.

    Positions are measured along the stud from its start end [m]; angles are the
    crossing angles [deg] between the stud and its partner; ``step`` is the stud's
    assembly step as the drawing and the messages number it (from 1).
    """
    rows: list[dict[str, Any]] = []
    plan = design.plan
    for g, st in zip(design.geometries, design.structure.studs, strict=True):
        rec = next(s for s in plan.studs if s.name == st.name)
        base = {
            "stud": st.name,
            "step": step_number(plan.step_of(st.name).index),
            "family": st.family,
            "length_mm": round(st.length_m * 1000.0, 2),
            "section_mm": f"{st.width_m * 1000:.0f}x{st.height_m * 1000:.0f}",
            "force_kN": round(st.force_n / 1000.0, 4),
            "stress_ratio": round(rec.stress_ratio, 4),
        }
        if not g.features:
            rows.append({**base, "joint": "", "notch": "", "position_mm": "", "angle_deg": ""})
        for f in g.features:
            rows.append(
                {
                    **base,
                    "joint": f.joint,
                    "notch": f.kind,
                    "position_mm": round((f.centre_x_m + 0.5 * g.length_m) * 1000.0, 2),
                    "from_mm": round((f.x0_m + 0.5 * g.length_m) * 1000.0, 2),
                    "to_mm": round((f.x1_m + 0.5 * g.length_m) * 1000.0, 2),
                    "angle_deg": round(math.degrees(f.angle_rad), 3),
                }
            )
    return rows


def write_fabrication_table(path: str | Path, design: PlannedDesign) -> Path:
    """The fabrication table as CSV."""
    rows = fabrication_table(design)
    keys = [
        "stud",
        "step",
        "family",
        "length_mm",
        "section_mm",
        "force_kN",
        "stress_ratio",
        "joint",
        "notch",
        "position_mm",
        "from_mm",
        "to_mm",
        "angle_deg",
    ]
    p = Path(path)
    with p.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") for k in keys})
    return p


def write_meshes(folder: str | Path, design: PlannedDesign) -> dict[str, Any]:
    """STL per stud (stud frame) and one of the whole assembly (world frame).

    The assembly is the union of the studs (studs that touch are one body in it), so that
    it too is a closed solid. Every file is checked by :func:`write_stl`.

    Returns:
        ``{"files": [...], "watertight": True, "volume_m3": float}`` (net timber volume).

    Raises:
        DesignError: if a mesh would not be watertight as an STL.
    """
    m3d = manifold3d_module()
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    files: list[str] = []
    in_world = []
    volume = 0.0
    for g, st, rec in zip(
        design.geometries, design.structure.studs, design.plan.studs, strict=True
    ):
        solid = export_ready(stud_solid(g))
        volume += float(solid.volume())
        v, f = mesh_arrays(solid)
        files.append(str(write_stl(out / f"{st.name}.stl", v, f, st.name)))
        in_world.append(solid.transform(rec.T_world_stud.as_matrix()[:3, :]))
    assembly = export_ready(m3d.Manifold.batch_boolean(in_world, m3d.OpType.Add))
    v, f = mesh_arrays(assembly)
    files.append(str(write_stl(out / "assembly.stl", v, f, "truss")))
    return {"files": files, "watertight": True, "volume_m3": volume}
