"""Draw docs/img/place_step.png: step 13 of the default design (S12, layered over three
studs) laid in physics in the execution cell as built, every earlier stud at its design
pose (run: MUJOCO_GL=egl python docs/img/place_step_figure.py)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from PIL import Image

from timbertwin.cli import main
from timbertwin.design.joint import CrossLapJoint
from timbertwin.design.plan import AssemblyPlan
from timbertwin.dmp import CartesianDMP
from timbertwin.spatial import Pose
from timbertwin.twin.sim.assembly import BuiltStud, SimAssemblyCell
from timbertwin.twin.sim.profiles import NONE
from timbertwin.twin.skill import Skill, joint_params

OUT = Path(__file__).resolve().parent

with tempfile.TemporaryDirectory() as tmp:
    main(["design", "--out", tmp, "--no-meshes", "--no-drawing", "--json"])
    plan = AssemblyPlan.from_json((Path(tmp) / "plan.json").read_text())
t = np.linspace(0.0, 1.0, 50)  # a skill that is never run: a place step does not use it
dmp = CartesianDMP.fit(
    t, np.column_stack([t, 0 * t, 0 * t]), np.tile([1.0, 0, 0, 0], (50, 1)), n_basis=5
)
skill = Skill(dmp, joint_params(CrossLapJoint()), Pose(), 1, 1)
cell = SimAssemblyCell(plan, skill, profile=NONE, rng=np.random.default_rng(0), place_physics=True)
step = next(s for s in plan.steps if s.stud == "S12")
for s in plan.steps[: step.index]:
    cell.built[s.stud] = BuiltStud(
        s.stud, s.index, "drawn", s.T_world_stud_target, s.T_world_stud_target
    )
ctx = cell.begin_step(step)
for name in ("pick", "approach", "place"):
    print(name, cell.registry.call(name, ctx, cell.request(name, step, 0)))
Image.fromarray(ctx.robot.render(800, 600, camera="overview")).save(OUT / "place_step.png")
cell.end_step(step)
