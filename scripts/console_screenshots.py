"""Take the README's console screenshots: docs/console.png (the dashboard mid-mission) and
docs/scene.png (the 3-D scene on its own). Needs Debian's Chromium and playwright (dev extra).

    .venv/bin/python scripts/console_screenshots.py [--sim-speed 2] [--wait-s 9]

The console runs in this process with tokens; the dashboard is opened with the operator
token in the URL fragment, and the robot is sent from home to the courtyard's goal station.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import threading
import time
import urllib.parse
from pathlib import Path

import uvicorn
from playwright.sync_api import FrameLocator, Page, sync_playwright

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from server.app import create_app  # noqa: E402
from server.settings import Settings  # noqa: E402

OPERATOR = "operator-secret-1"
TOAST = "Software WebGL rendering detected"  # viser's note about software rendering


def close_toast(page: Page | FrameLocator) -> None:
    try:
        toast = page.get_by_text(TOAST).locator("xpath=ancestor::*[.//button][1]//button")
        toast.first.click(timeout=3000)
    except Exception:  # the toast may not be there; a screenshot is still worth taking
        pass


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-speed", type=float, default=2.0)
    parser.add_argument("--wait-s", type=float, default=9.0, help="wall s between Go and the shot")
    args = parser.parse_args()
    settings = Settings(
        data_dir=Path(tempfile.mkdtemp(prefix="carga-shots-")),
        tokens=f"operator:{OPERATOR}",
        viser_port=0,
        sim_speed=args.sim_speed,
        planning="thread",
    )
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=0, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    while not server.started:
        time.sleep(0.1)
    port = server.servers[0].sockets[0].getsockname()[1]
    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path="/usr/bin/chromium",
            args=["--headless", "--no-sandbox", "--disable-gpu"],
        )
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.goto(f"http://127.0.0.1:{port}/#token={OPERATOR}")
        frame = page.frame_locator("#scene")
        frame.get_by_role("button", name="Go", exact=True).wait_for(timeout=30_000)
        page.wait_for_timeout(1500)
        page.select_option("#station", "goal")
        page.click("#go-station")
        page.wait_for_timeout(args.wait_s * 1000)
        close_toast(frame)
        page.wait_for_timeout(500)
        page.screenshot(path=str(ROOT / "docs" / "console.png"), full_page=True)
        scene_port = app.state.scene_port
        ws = urllib.parse.quote(f"ws://127.0.0.1:{scene_port}/?token={OPERATOR}", safe="")
        scene = browser.new_page(viewport={"width": 1400, "height": 900})
        scene.goto(f"http://127.0.0.1:{scene_port}/?websocket={ws}")
        scene.get_by_role("button", name="Go", exact=True).wait_for(timeout=30_000)
        scene.wait_for_timeout(3000)
        close_toast(scene)
        scene.wait_for_timeout(800)
        scene.screenshot(
            path=str(ROOT / "docs" / "scene.png"),
            clip={"x": 150, "y": 170, "width": 1250, "height": 730},
        )
        browser.close()
    server.should_exit = True
    thread.join(20)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
