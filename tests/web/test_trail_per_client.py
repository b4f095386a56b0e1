"""The travelled trail is each client's own (issue 12): one operator's "Clear trail" takes the
trail off its own screen only; another client's trail stays as it was, and a client that comes
later sees the trail travelled before it came."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
from fastapi.testclient import TestClient

from tests.web.conftest import TOKEN_SPEC, TOKENS, panels, with_panel
from tests.web.viser_probe import ViserProbe

GOAL = {"goal": {"x": 4.6, "y": 4.5}}  # free space in the courtyard, north of home


def trail(probe: ViserProbe) -> dict[str, np.ndarray]:
    """The trail chunks a client's screen shows: node name → its segment points."""
    with probe._cv:
        return {
            name: np.array(node["points"], copy=True)
            for name, node in probe.nodes.items()
            if name.startswith("/trail/") and node.get("points") is not None
        }


def segments_shown(probe: ViserProbe) -> int:
    return sum(len(points.reshape(-1, 2, 3)) for points in trail(probe).values())


def has_segments(probe: ViserProbe, count: int) -> bool:
    return segments_shown(probe) >= count


def test_one_clients_clear_trail_never_changes_anothers_screen(
    make_console: Callable[..., TestClient], probes: Callable[..., ViserProbe]
) -> None:
    console = make_console(auth="tokens", tokens=TOKEN_SPEC)
    runtime = console.app.state.runtime  # type: ignore[attr-defined]
    clearing = with_panel(probes, console, TOKENS["operator"])
    watching = with_panel(probes, console, TOKENS["viewer"])
    operator = {"Authorization": f"Bearer {TOKENS['operator']}"}
    r = console.post("/api/v1/navigation/goal", json=GOAL, headers=operator)
    assert r.status_code == 200, r.text
    for probe in (clearing, watching):  # 2 cm a point: 10 segments are 0.2 m travelled
        probe.wait_for(partial(has_segments, probe, 10), why="a trail on each screen")
    assert console.post("/api/v1/robot/stop", headers=operator).status_code == 200
    clearing.wait_for(
        lambda: (
            runtime.state().status != "moving"
            and abs(runtime.observation.v_mps) + abs(runtime.observation.omega_radps) < 1e-9
        ),
        why="the robot to stand still",
    )
    # the robot stands still: once both screens show the same trail, nothing more comes
    watching.wait_for(
        lambda: (
            segments_shown(watching) == segments_shown(clearing)
            and segments_shown(watching) == len(runtime_trail(console)) - 1
        ),
        why="both screens to show the whole trail",
    )
    before = trail(watching)

    clearing.press("Clear trail")
    clearing.wait_for(lambda: not trail(clearing), why="the trail off the clearing screen")
    later = with_panel(probes, console, TOKENS["viewer"])  # comes after the clear
    later.wait_for(lambda: segments_shown(later) == segments_shown(watching), why="the trail")

    after = trail(watching)
    assert after.keys() == before.keys()
    assert all(np.array_equal(after[k], before[k]) for k in before)  # not one point changed
    assert trail(later).keys() == before.keys()  # the newcomer sees the trail so far
    assert not trail(clearing)
    assert len(panels(console)) == 3


def runtime_trail(console: TestClient) -> list[tuple[float, float]]:
    """The scene's trail so far (what a new client starts from), as points."""
    history = console.app.state.scene.trail  # type: ignore[attr-defined]
    return [p for i, c in enumerate(history.chunks) for p in (c if i == 0 else c[1:])]
