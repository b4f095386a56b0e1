"""The console in a real browser: headless Debian Chromium driven by Playwright.

Load the dashboard, sign in with an operator's token (the scene shows its controls only
then), pick a goal by clicking the embedded scene's canvas, press Go, and see the robot move
and the error plot grow; the screenshot is kept in ``tests/artifacts/``.
Skipped when Chromium or Playwright is missing, unless ``CARGA_REQUIRE_BROWSER=1`` (CI) makes
that a failure. One short test: Chromium takes a core.
"""

from __future__ import annotations

import math
import os
import shutil
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import uvicorn

from server.app import create_app
from tests.web.conftest import TOKEN_SPEC, TOKENS, console_settings

CHROMIUM = "/usr/bin/chromium"
ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"


def _need_browser() -> Any:
    missing = None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing = "playwright is not installed (pip install -e '.[dev]')"
    if missing is None and shutil.which(CHROMIUM) is None:
        missing = f"{CHROMIUM} is missing (apt-get install -y chromium)"
    if missing is not None:
        if os.environ.get("CARGA_REQUIRE_BROWSER") == "1":
            pytest.fail(missing)
        pytest.skip(missing)
    return sync_playwright


@pytest.fixture
def served(tmp_path: Path) -> Iterator[tuple[str, Any]]:
    """The console on a free port (real sockets, since a browser connects)."""
    app = create_app(console_settings(tmp_path, sim_speed=4.0, auth="tokens", tokens=TOKEN_SPEC))
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        if time.monotonic() > deadline or not thread.is_alive():
            raise AssertionError("the console did not start")
        time.sleep(0.05)
    port = server.servers[0].sockets[0].getsockname()[1]
    yield f"http://127.0.0.1:{port}/", app
    server.should_exit = True
    thread.join(30)


def test_pick_a_goal_on_the_canvas_and_watch_the_robot_go(served: tuple[str, Any]) -> None:
    sync_playwright = _need_browser()
    url, app = served
    ARTIFACTS.mkdir(exist_ok=True)
    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM, args=["--headless", "--no-sandbox", "--disable-gpu"]
        )
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 800})
            page.set_default_timeout(30_000)
            page.goto(url)
            scene = page.frame_locator("#scene")
            scene.get_by_role("button", name="Sign in").wait_for()  # the scene's own prompt
            page.fill("#token", TOKENS["operator"])
            page.click("#login-form button[type=submit]")  # the dashboard re-embeds the scene
            pick = scene.get_by_role("button", name="Pick goal on map")
            pick.wait_for()
            canvas = scene.locator("canvas").first
            box = canvas.bounding_box()
            assert box is not None and box["width"] > 300
            start = _pose(page)

            _until(lambda: len(app.state.scene.panels) == 1, "one panel: the operator's")
            (panel,) = app.state.scene.panels.values()
            client_scene = panel.client.scene  # its click handlers tell when a pick is on

            pick.click()
            scene.get_by_text("Pick the goal").wait_for()  # the scene now takes clicks
            cx, cy = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
            page.mouse.click(cx, cy)  # the goal: the middle of the map
            _until(lambda: panel.goal_x.value != 0.0, "the goal's position")
            page.mouse.click(cx + 80, cy)  # facing east (right on screen)
            _until(lambda: not client_scene._scene_pointer_cb, "the pick to end")
            goal = (panel.goal_x.value, panel.goal_y.value)
            assert math.dist(goal, (4.1, 3.0)) < 1.0  # the camera looks at the map's middle
            assert abs(panel.goal_deg.value) < 20.0

            scene.get_by_role("button", name="Go", exact=True).click()
            page.wait_for_function(
                "([x, y]) => { const p = document.getElementById('r-pose').dataset;"
                " return Math.hypot(p.x - x, p.y - y) > 0.3; }",
                arg=list(start),
            )
            page.wait_for_function(
                "() => Number(document.getElementById('chart-error').dataset.points) >= 5"
            )
            status = page.locator("#m-status").inner_text()
            assert status.startswith(("moving", "arrived"))
            nav_goal = app.state.runtime.state().goal
            assert math.dist((nav_goal.x, nav_goal.y), goal) < 1e-6
            page.screenshot(path=str(ARTIFACTS / "console.png"))
        finally:
            browser.close()


def _pose(page: Any) -> tuple[float, float]:
    page.wait_for_function("() => document.getElementById('r-pose').dataset.x !== undefined")
    data = page.eval_on_selector("#r-pose", "e => [Number(e.dataset.x), Number(e.dataset.y)]")
    return float(data[0]), float(data[1])


def _until(check: Any, what: str, timeout_s: float = 15.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not check():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)
