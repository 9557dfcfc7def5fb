"""Helpers of the server's tests: a design and a skill on disk, a failing first insertion,
a live server on loopback (uvicorn in a thread)."""

from __future__ import annotations

import socket
import threading
import time
from pathlib import Path
from typing import Any


def design_and_skill(folder: Path) -> tuple[Path, Path]:
    """``timbertwin design`` (no meshes) and a synthetic skill that fits its joint.

    The skill is not a usable insertion (tests replace the insertion service); the
    plan's first three steps are ``place`` steps, its fourth an ``insert_skill``.
    """
    from timbertwin.cli import main
    from timbertwin.demo.synthetic import minimum_jerk_demo
    from timbertwin.design.joint import CrossLapJoint
    from timbertwin.dmp import CartesianDMP
    from timbertwin.spatial import Pose
    from timbertwin.twin.skill import Skill, joint_params, save_skill

    out = folder / "design"
    assert main(["design", "--out", str(out), "--no-meshes", "--no-drawing", "--json"]) == 0
    demo = minimum_jerk_demo(n_samples=200)
    dmp = CartesianDMP.fit(demo.t, demo.position, demo.quat_wxyz, n_basis=10)
    skill = Skill(dmp, joint_params(CrossLapJoint()), Pose([-0.7, 0, 0.15]), 4.0, 0.3)
    save_skill(skill, folder / "skill.json")
    return out / "plan.json", folder / "skill.json"


def fail_first_insertions(monkeypatch: Any, n_failures: int = 1, delay_s: float = 0.0) -> list[Any]:
    """Replace ``insert_skill``: the first ``n_failures`` calls fail, the rest succeed.

    Each call lasts ``delay_s`` (driving the live stream through the cell's robot). The
    replacement exists in this process only, so the server runs its assemblies in a
    thread (``TIMBERTWIN_SERVE_WORKER=thread``) while the test runs.
    """
    from timbertwin.twin.services import ServiceResponse
    from timbertwin.twin.skill_services import InsertSkillService

    calls: list[Any] = []
    monkeypatch.setenv("TIMBERTWIN_SERVE_WORKER", "thread")

    def fake_insert(self: Any, ctx: Any, request: Any) -> ServiceResponse:
        calls.append(request)
        t_end = time.perf_counter() + delay_s
        while time.perf_counter() < t_end:
            ctx.robot.step_idle(0.02)
        if len(calls) <= n_failures:
            return ServiceResponse(ok=False, message="pose error: depth 4.0 mm (test)")
        return ServiceResponse(ok=True)

    fake_insert.__annotations__ = dict(InsertSkillService.__call__.__annotations__)
    monkeypatch.setattr(InsertSkillService, "__call__", fake_insert)
    # the faked insertion leaves the stud at the skill's start: the localization after
    # the release would (rightly) reject it; it is not what these tests are about
    from timbertwin.twin.sim.assembly import SimAssemblyCell

    monkeypatch.setattr(
        SimAssemblyCell, "_localize_released", lambda self, ctx, truth: ServiceResponse(ok=True)
    )
    return calls


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class LiveServer:
    """``create_app(config)`` served by uvicorn in a daemon thread on loopback."""

    def __init__(self, config: Any) -> None:
        import uvicorn

        from timbertwin.server import create_app

        self.app = create_app(config)
        self.url = f"http://127.0.0.1:{config.port}"
        self._server = uvicorn.Server(
            uvicorn.Config(self.app, host="127.0.0.1", port=config.port, log_level="warning")
        )
        self._thread = threading.Thread(target=self._server.run, daemon=True)

    def __enter__(self) -> LiveServer:
        self._thread.start()
        t_end = time.time() + 20
        while not self._server.started:
            if time.time() > t_end:
                raise RuntimeError("the server did not start")
            time.sleep(0.05)
        return self

    def __exit__(self, *exc: object) -> None:
        self._server.should_exit = True
        self._thread.join(15)
