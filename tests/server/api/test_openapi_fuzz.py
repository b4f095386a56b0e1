"""Property-based run of the whole OpenAPI schema (schemathesis) with every check it has:
no request may get a 5xx, and every answer must be one the document declares (status, media
type, headers, body schema), valid data accepted and invalid data refused.

One check is refined, not dropped: schemathesis' ``positive_data_acceptance`` expects every
schema-valid request to succeed, but a goal inside an obstacle or a station that is not on the
map is schema-valid and still wrong; no schema can say where the obstacles are. Such a request
may get a 422 whose ``kind`` is one of the domain errors mapped to 422 in
``server.api.errors.STATUS_BY_ERROR``, never a ``ValidationError`` (that would be the schema
and the validator disagreeing, which is what the check is for).

The console runs for real (uvicorn on a loopback port, the simulated robot at 25x), and
schemathesis sends what the schema allows and what it does not, as an admin (who may call
every route), so the requests reach the handlers instead of stopping at 403.
"""

from __future__ import annotations

import socket
import tempfile
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis
import uvicorn
from hypothesis import HealthCheck, given, settings
from schemathesis.checks import CHECKS, CheckContext, load_all_checks
from schemathesis.specs.openapi.checks import positive_data_acceptance

from server.api.errors import STATUS_BY_ERROR
from server.app import create_app
from server.settings import Settings

ADMIN = {"Authorization": "Bearer admin-secret-fuzz"}
load_all_checks()
#: The kinds of a schema-valid request refused on what the map or the catalogue holds.
DOMAIN_422 = frozenset(cls.__name__ for cls, status in STATUS_BY_ERROR if status == 422)


def positive_data_acceptance_but_domain_refusals(
    ctx: CheckContext, response: schemathesis.Response, case: schemathesis.Case
) -> bool | None:
    """``positive_data_acceptance``, except for a 422 naming a domain error (see above)."""
    if response.status_code == 422:
        kind = response.json().get("kind")
        if kind in DOMAIN_422:
            return None
    return positive_data_acceptance(ctx, response, case)


#: Every check schemathesis has (response schema and status code conformance included).
ALL_CHECKS = [
    positive_data_acceptance_but_domain_refusals if c is positive_data_acceptance else c
    for c in CHECKS.get_all()
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def open_room(directory: Path, side_m: float = 6.0, resolution_m: float = 0.05) -> Path:
    """A walled square room with nothing inside (ROS map_server image + YAML), the robot's home
    in its middle: every goal in it is reachable or refused at once (off the map, in the wall),
    so no fuzzed goal costs a planner its whole budget searching for a path that is not there."""
    import numpy as np
    from PIL import Image

    cells = round(side_m / resolution_m)
    shade = np.full((cells, cells), 254, dtype=np.uint8)
    shade[:3, :], shade[-3:, :], shade[:, :3], shade[:, -3:] = 0, 0, 0, 0
    Image.fromarray(shade).save(directory / "room.png")
    (directory / "room.yaml").write_text(
        f"image: room.png\nresolution: {resolution_m}\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    home = side_m / 2
    (directory / "room.stations.yaml").write_text(
        f"stations:\n  home: {{x: {home}, y: {home}, theta: 0.0, kind: home}}\n"
        f"  a: {{x: 1.5, y: 1.5, theta: 0.0, kind: pickup}}\n"
        f"  b: {{x: 4.5, y: 4.5, theta: 0.0, kind: dropoff}}\n"
    )
    return directory / "room.yaml"


@pytest.fixture(scope="module")
def console_url() -> Iterator[str]:
    data = Path(tempfile.mkdtemp(prefix="carga-fuzz-"))
    app = create_app(
        Settings(
            data_dir=data,
            tokens="admin:admin-secret-fuzz",
            sim_speed=25.0,
            scene=False,
            map_path=open_room(data),
            world_path=None,
            planning="process",  # plans off the loop, as served: the loop keeps its rate
        )
    )
    port = _free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="error"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    for _ in range(200):
        if server.started:
            break
        time.sleep(0.05)
    assert server.started, "the console did not start"
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    thread.join(10)


def test_every_answer_conforms_to_the_schema(console_url: str) -> None:
    schema = schemathesis.openapi.from_url(f"{console_url}/openapi.json")
    checked: list[str] = []
    statuses: dict[int, int] = {}
    for result in schema.get_all_operations():
        operation = result.ok()

        @given(case=operation.as_strategy())
        @settings(
            max_examples=40,
            deadline=None,
            database=None,
            derandomize=True,  # the same requests on every run: a CI failure reproduces
            suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
        )
        def conforms(case: schemathesis.Case) -> None:
            response = case.call_and_validate(
                base_url=console_url, headers=ADMIN, checks=ALL_CHECKS, timeout=30
            )
            statuses[response.status_code] = statuses.get(response.status_code, 0) + 1

        conforms()
        checked.append(operation.label)
    assert len(ALL_CHECKS) >= 14 and positive_data_acceptance not in ALL_CHECKS, ALL_CHECKS
    assert len(checked) >= 34, checked  # every route of the schema was exercised
    assert sum(statuses.values()) >= 10 * len(checked), statuses
    assert any(200 <= code < 300 for code in statuses), statuses  # some requests were valid


#: Requests known to succeed on the open room, whose answers the fuzzer rarely reaches (a random
#: goal is almost never free): each answer is checked against the document all the same.
KNOWN_GOOD: tuple[tuple[str, str, dict[str, object] | None, int], ...] = (
    ("/api/v1/plan", "POST", {"goal": {"x": 4.5, "y": 4.5, "theta": 0.0}, "planner": "astar"}, 200),
    ("/api/v1/maps", "GET", None, 200),
    ("/api/v1/localization", "GET", None, 200),
    ("/api/v1/navigation", "GET", None, 200),
)


@pytest.mark.parametrize(("path", "method", "body", "status"), KNOWN_GOOD)
def test_successful_answers_conform_to_the_schema(
    console_url: str, path: str, method: str, body: dict[str, object] | None, status: int
) -> None:
    schema = schemathesis.openapi.from_url(f"{console_url}/openapi.json")
    operation = schema[path][method]
    case = operation.Case(body=body, media_type="application/json") if body else operation.Case()
    response = case.call_and_validate(
        base_url=console_url, headers=ADMIN, checks=ALL_CHECKS, timeout=30
    )
    assert response.status_code == status, response.text
