"""The page of `timbertwin serve` in Debian's headless Chromium (Playwright drives it).

Skips without /usr/bin/chromium (`apt-get install chromium`) or Playwright.
"""

from __future__ import annotations

import os
import shutil
import time
from pathlib import Path

import pytest

pytest.importorskip("fastapi", reason="needs the server extra: pip install -e '.[server]'")
pytest.importorskip("uvicorn", reason="needs the server extra: pip install -e '.[server]'")
pytest.importorskip("sqlalchemy", reason="needs the store extra")
pytest.importorskip("mujoco", reason="needs the sim extra")
sync_api = pytest.importorskip("playwright.sync_api", reason="needs playwright (the test extra)")

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
if not Path(CHROMIUM).exists():
    pytest.skip("needs Debian's chromium: apt-get install -y chromium", allow_module_level=True)

import httpx  # noqa: E402

from support.server import LiveServer, design_and_skill, fail_first_insertions, free_port  # noqa: E402
from timbertwin.server import ServerConfig  # noqa: E402

pytestmark = [pytest.mark.browser, pytest.mark.sim]

ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    # WebGL without a GPU: Chromium's software renderer (SwiftShader through ANGLE)
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    return design_and_skill(tmp_path_factory.mktemp("browser"))


@pytest.fixture
def page(tmp_path):
    with sync_api.sync_playwright() as pw:
        ctx = pw.chromium.launch_persistent_context(
            str(tmp_path / "profile"),
            executable_path=CHROMIUM,
            args=ARGS,
            headless=True,
            viewport={"width": 1400, "height": 900},
        )
        try:
            yield ctx.new_page()
        finally:
            ctx.close()


def _start(url, files, steps):
    plan, skill = files
    with httpx.Client(base_url=url) as c:
        did = c.post("/api/plans", content=plan.read_bytes()).json()["design_id"]
        sid = c.post("/api/skills", content=skill.read_bytes()).json()["skill_id"]
        r = c.post(
            "/api/assembly",
            json={"design_id": did, "skill_id": sid, "steps": steps, "max_retries": 0},
        )
        assert r.status_code == 202, r.text


def test_the_page_shows_the_cell_live_and_the_operator_answers_by_a_click(
    page, files, tmp_path, monkeypatch
):
    fail_first_insertions(monkeypatch, n_failures=1, delay_s=1.0)
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: errors.append(str(e)))
    cfg = ServerConfig(db=f"sqlite:///{tmp_path / 'b.db'}", port=free_port())
    with LiveServer(cfg) as server:
        page.goto(server.url + "/")
        page.wait_for_function("Number(document.body.dataset.frames) > 5", timeout=20_000)
        _start(server.url, files, steps=4)
        # a step advances live: the table shows step 1 done
        page.wait_for_selector("#steps-table tr.done", timeout=60_000)
        # the 3D canvas is not blank: many distinct pixel colours
        shot = tmp_path / "canvas.png"
        page.locator("#scene").screenshot(path=str(shot))
        assert _distinct_colours(shot) > 50
        # collaboration mode: the prompt appears, a click confirms, the assembly resumes
        page.wait_for_selector("#prompt:not([hidden])", timeout=60_000)
        assert "step 4" in page.inner_text("#prompt-label")
        assert "pose error" in page.inner_text("#prompt-reason")
        page.click("#confirm")
        page.wait_for_function(
            "document.getElementById('status').textContent === 'finished'", timeout=60_000
        )
        assert "assisted" in page.inner_text("#steps-table")
        if os.environ.get("TIMBERTWIN_SCREENSHOT"):  # README's picture, by hand
            page.screenshot(path=os.environ["TIMBERTWIN_SCREENSHOT"])
        time.sleep(0.2)
    assert errors == []


def _distinct_colours(png: Path) -> int:
    from PIL import Image  # with matplotlib (the plot extra)

    with Image.open(png) as im:
        return len(set(im.convert("RGB").get_flattened_data()))
