import pytest

from tests.server.api.conftest import auth

#: Every mutating route, a valid body, and the roles allowed to call it (who get a 200).
MUTATING = [
    ("POST", "/api/v1/navigation/goal", {"goal": {"x": 1.5, "y": 4.8}}, {"operator", "admin"}),
    ("POST", "/api/v1/navigation/trajectory", {"shape": "circle", "duration_s": 40},
     {"operator", "admin"}),
    ("POST", "/api/v1/navigation/cancel", None, {"operator", "admin"}),
    ("POST", "/api/v1/robot/stop", None, {"operator", "admin"}),
    ("POST", "/api/v1/robot/reset", None, {"operator", "admin"}),
    ("POST", "/api/v1/robot/teleop", {"v_mps": 0.0, "omega_radps": 0.0},
     {"operator", "admin"}),
    ("PUT", "/api/v1/maps/active", {"id": "courtyard"}, {"admin"}),
    ("POST", "/api/v1/plan", {"start": {"x": 0.35, "y": 3.05}, "goal": {"x": 1.5, "y": 4.8}},
     {"operator", "admin"}),
]  # fmt: skip
READS = ["/api/v1/robot", "/api/v1/navigation", "/api/v1/maps", "/api/v1/planners",
         "/api/v1/controllers", "/api/v1/runs"]  # fmt: skip


@pytest.mark.parametrize("path", READS)
async def test_reading_needs_a_token_and_every_role_may_read(console, path: str) -> None:
    _, client = console
    assert (await client.get(path)).status_code == 401
    bad = await client.get(path, headers={"Authorization": "Bearer wrong-token"})
    assert bad.status_code == 401 and "Bearer" in bad.headers["www-authenticate"]
    for role in ("viewer", "operator", "mes", "admin"):
        assert (await client.get(path, headers=auth(role))).status_code == 200


async def test_each_mutating_route_admits_only_its_roles(console) -> None:
    _, client = console
    for method, path, body, allowed in MUTATING:
        assert (await client.request(method, path, json=body)).status_code == 401, path
        for role in ("viewer", "operator", "mes", "admin"):
            r = await client.request(method, path, json=body, headers=auth(role))
            if role in allowed:
                assert r.status_code == 200, (path, role, r.text)
            else:
                assert r.status_code == 403, (path, role, r.text)
                assert role in r.json()["detail"]
        await client.post("/api/v1/navigation/cancel", headers=auth("operator"))


async def test_any_role_may_press_the_emergency_stop(console) -> None:
    _, client = console
    assert (await client.post("/api/v1/robot/estop")).status_code == 401
    r = await client.post("/api/v1/robot/estop", headers=auth("viewer"))
    assert r.status_code == 200 and r.json()["estopped"]


async def test_map_upload_is_admin_only(console) -> None:
    _, client = console
    files = {"files": ("tiny.map", b"2D-Map\nMinPos: 0 0\nMaxPos: 1000 1000\nDATA\n")}
    r = await client.post("/api/v1/maps", files=files, headers=auth("operator"))
    assert r.status_code == 403
