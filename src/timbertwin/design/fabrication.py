"""Fabrication: watertight stud solids (manifold3d), STL files and the cutting table.

Each stud's solid is the union of its convex pieces
(:mod:`timbertwin.design.stud_geometry`), pieces that only touch being welded by
``weld_m``; hole pieces of a joint slightly off 90° are first intersected with the
stud's section. manifold3d guarantees a closed, oriented, 2-manifold result.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from timbertwin.design.geometry import Box, ConvexPiece
from timbertwin.errors import DesignError
from timbertwin.spatial import FloatArray, Pose

if TYPE_CHECKING:
    from timbertwin.design.planner import PlannedDesign
    from timbertwin.design.stud_geometry import StudGeometry


def _m3d() -> Any:
    try:
        import manifold3d
    except ImportError as e:  # pragma: no cover - optional dependency
        raise DesignError("stud solids need manifold3d: pip install 'timbertwin[design]'") from e
    return manifold3d


def _piece(piece: ConvexPiece, weld_m: float) -> Any:
    m3d = _m3d()
    if isinstance(piece, Box):
        cube = m3d.Manifold.cube(tuple(2.0 * piece.half_extents_m + 2.0 * weld_m), True)
        return cube.transform(piece.pose.as_matrix()[:3, :])
    v = piece.vertices()
    c = v.mean(axis=0)
    r = v - c
    v = v + weld_m * r / np.maximum(np.linalg.norm(r, axis=1, keepdims=True), 1e-12)
    return m3d.Manifold.hull_points(v)


def stud_solid(geometry: StudGeometry, weld_m: float = 1e-6) -> Any:
    """The notched stud as a watertight ``manifold3d.Manifold`` in the stud frame."""
    m3d = _m3d()
    parts = []
    for p, clip in zip(geometry.pieces, geometry.clip_boxes, strict=True):
        m = _piece(p, weld_m)
        if clip is not None:
            m = m ^ _piece(clip, 2 * weld_m)
        parts.append(m)
    solid = m3d.Manifold.batch_boolean(parts, m3d.OpType.Add)
    if solid.status() != m3d.Error.NoError or solid.is_empty():
        raise DesignError(f"stud {geometry.stud}: its solid is not a valid manifold")
    return solid


def mesh_arrays(solid: Any, T: Pose | None = None) -> tuple[FloatArray, np.ndarray]:
    """``(vertices (V, 3) [m], triangles (F, 3))`` of a manifold, moved by ``T``."""
    mesh = solid.to_mesh()
    v = np.asarray(mesh.vert_properties, dtype=np.float64)[:, :3]
    f = np.asarray(mesh.tri_verts, dtype=np.int64)
    if T is not None:
        v = T.transform_points(v)
    return v, f


def is_watertight(faces: np.ndarray) -> bool:
    """Every undirected edge is shared by exactly two triangles, with opposite directions."""
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    directed = {tuple(x) for x in e.tolist()}
    if len(directed) != len(e):
        return False
    return all((b, a) in directed for a, b in directed)


def write_stl(path: str | Path, vertices: FloatArray, faces: np.ndarray, name: str = "") -> Path:
    """Binary STL of a triangle mesh [m]; returns the path."""
    p = Path(path)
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
    crossing angles [deg] between the stud and its partner.
    """
    rows: list[dict[str, Any]] = []
    plan = design.plan
    for g, st in zip(design.geometries, design.structure.studs, strict=True):
        rec = next(s for s in plan.studs if s.name == st.name)
        base = {
            "stud": st.name,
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

    Returns:
        ``{"files": [...], "watertight": bool, "volume_m3": float}`` (net timber volume).
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    files: list[str] = []
    all_v: list[FloatArray] = []
    all_f: list[np.ndarray] = []
    offset = 0
    volume = 0.0
    tight = True
    for g, st, rec in zip(
        design.geometries, design.structure.studs, design.plan.studs, strict=True
    ):
        solid = stud_solid(g)
        volume += float(solid.volume())
        v, f = mesh_arrays(solid)
        tight = tight and is_watertight(f)
        files.append(str(write_stl(out / f"{st.name}.stl", v, f, st.name)))
        vw = rec.T_world_stud.transform_points(v)
        all_v.append(vw)
        all_f.append(f + offset)
        offset += len(v)
    files.append(
        str(write_stl(out / "assembly.stl", np.concatenate(all_v), np.concatenate(all_f), "truss"))
    )
    return {"files": files, "watertight": tight, "volume_m3": volume}
