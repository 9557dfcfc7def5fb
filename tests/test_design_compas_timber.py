"""The compas_timber export: one beam per stud where the plan puts it, one cross-lap
joint per crossing, our joint kinds kept as attributes, a JSON round trip."""

from __future__ import annotations

import numpy as np
import pytest

compas = pytest.importorskip("compas")
pytest.importorskip("compas_timber")

from timbertwin.design.compas_timber_export import timber_model, write_timber_model  # noqa: E402
from timbertwin.design.michell import hencky_net  # noqa: E402
from timbertwin.design.planner import plan_design  # noqa: E402
from timbertwin.design.reciprocal import reciprocal_structure  # noqa: E402


@pytest.fixture(scope="module")
def plan():  # type: ignore[no-untyped-def]
    return plan_design(reciprocal_structure(hencky_net(1.8, np.radians(35.0), 2))).plan


def test_every_stud_is_a_beam_at_its_pose_and_every_crossing_a_lap(plan, tmp_path):  # type: ignore[no-untyped-def]
    path = write_timber_model(tmp_path / "timber_model.json", plan)
    model = compas.json_load(str(path))
    beams = {b.name: b for b in model.beams}
    assert sorted(beams) == sorted(s.name for s in plan.studs)
    assert len(list(model.joints)) == len(plan.joints)
    for s in plan.studs:
        b = beams[s.name]
        assert (b.length, b.width, b.height) == pytest.approx((s.length_m, s.width_m, s.height_m))
        mid = np.array(b.centerline.midpoint)
        assert np.allclose(mid, s.T_world_stud.position, atol=1e-9)
        x = np.array(b.centerline.direction)
        assert np.allclose(x, s.T_world_stud.rotation_matrix[:, 0], atol=1e-9)
    kinds = {
        j["name"]: j["kind"] for b in model.beams for j in b.attributes["timbertwin"]["joints"]
    }
    assert kinds == {j.name: j.kind for j in plan.joints}
    assert "interlocking" in kinds.values() and "layered" in kinds.values()


def test_each_joint_is_on_both_its_beams_with_their_roles(plan) -> None:  # type: ignore[no-untyped-def]
    model = timber_model(plan)
    for j in plan.joints:
        roles = {
            b.name: x["role"]
            for b in model.beams
            for x in b.attributes["timbertwin"]["joints"]
            if x["name"] == j.name
        }
        assert roles == {j.receiving: "receiving", j.inserted: "inserted"}
