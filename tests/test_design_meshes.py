"""Every STL the product writes is watertight as a reader sees it (float32, merged)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from timbertwin.design.fabrication import stl_defects, write_stl
from timbertwin.errors import DesignError

pytest.importorskip("manifold3d", reason="meshes need the design extra (manifold3d)")
trimesh = pytest.importorskip("trimesh", reason="reading meshes back needs trimesh")

_CUBE_V = np.array(
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]],
    dtype=np.float64,
)
_CUBE_F = np.array(
    [
        [0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
        [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7],
    ]
)  # fmt: skip


def test_a_closed_cube_has_no_defects_and_is_written(tmp_path: Path) -> None:
    assert stl_defects(_CUBE_V, _CUBE_F) == []
    p = write_stl(tmp_path / "cube.stl", _CUBE_V, _CUBE_F, "cube")
    m = trimesh.load_mesh(p)
    assert m.is_watertight and m.volume == pytest.approx(1.0)


def test_an_open_mesh_is_refused_and_not_written(tmp_path: Path) -> None:
    with pytest.raises(DesignError, match=r"open\.stl: the mesh is not watertight as an STL"):
        write_stl(tmp_path / "open.stl", _CUBE_V, _CUBE_F[:-1])
    assert not (tmp_path / "open.stl").exists()


def test_vertices_that_only_the_index_keeps_apart_are_refused(tmp_path: Path) -> None:
    # Two cubes sharing an edge, with their own copies of its vertices: closed by index
    # (as a manifold is), but a reader merges the copies into an edge of four triangles.
    v = np.concatenate([_CUBE_V, _CUBE_V + np.array([1.0, 1.0, 0.0])])
    f = np.concatenate([_CUBE_F, _CUBE_F + 8])
    assert stl_defects(v, f) and "edges not shared" in stl_defects(v, f)[0]
    # The same, 1e-9 m apart: different in float64, equal in float32.
    v2 = np.concatenate([_CUBE_V, _CUBE_V + np.array([1.0 + 1e-9, 1.0, 0.0])])
    assert stl_defects(v2, f)
    # 1e-9 m apart in float32 too (near the origin): a reader still merges them.
    small = np.concatenate([_CUBE_V * 1e-3, _CUBE_V * 1e-3 + np.array([1e-3 + 1e-9, 1e-3, 0.0])])
    assert any("closer than" in d for d in stl_defects(small, f))
    with pytest.raises(DesignError, match="not watertight"):
        write_stl(tmp_path / "two.stl", v, f)


@pytest.mark.parametrize("args", [[], ["--layout", "spiral", "--subdivisions", "2"]])
def test_every_stl_the_design_command_writes_is_watertight(
    tmp_path: Path, args: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    from timbertwin.cli import main

    assert main(["design", *args, "--no-drawing", "--out", str(tmp_path)]) == 0
    capsys.readouterr()
    files = sorted((tmp_path / "meshes").glob("*.stl"))
    assert len(files) > 10 and (tmp_path / "meshes" / "assembly.stl") in files
    for p in files:
        m = trimesh.load_mesh(p)  # merges equal positions, as every STL reader does
        assert m.is_watertight and m.is_winding_consistent and m.is_volume, p.name
        if p.name != "assembly.stl":
            assert len(m.split()) == 1, p.name
