"""``kill -9`` of a real ``carga serve`` while jobs run, then a restart: no accepted job is lost,
the job in progress resumes from a safe state, and every job is delivered once. Against SQLite
(the default file in the data directory) and PostgreSQL."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx

from server.jobs.factory import open_store
from server.jobs.models import RESUME_STATE
from tests.server.jobs.conftest import TOKENS, auth, states_of

JOBS = 8
ACTIVE = {"assigned", "to_pickup", "loading", "to_dropoff", "unloading"}
ROUTES = [("a", "b"), ("c", "d"), ("b", "c"), ("d", "a")]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextmanager
def carga_serve(
    map_path: Path, data_dir: Path, database_url: str, log: Path
) -> Iterator[tuple[str, subprocess.Popen[bytes]]]:
    """``carga serve`` in a subprocess; yields its base URL and the process (SIGKILLed at the
    end if still alive)."""
    port = _free_port()
    env = {
        **os.environ,
        "CARGA_DATA_DIR": str(data_dir),
        "CARGA_TOKENS": ",".join(f"{r}:{s}" for r, s in TOKENS.items()),
        "CARGA_DATABASE_URL": database_url,
        "CARGA_CONSOLE_ID": "robot-1",
        "CARGA_PLANNING": "thread",
        "CARGA_JOBS_DWELL_S": "1.0",
        "CARGA_JOBS_PLANNER": "astar",
        "CARGA_JOBS_AVOID": "none",
        "CARGA_JOBS_POLL_S": "0.1",
    }
    carga = Path(sys.executable).with_name("carga")
    cmd = [str(carga), "serve", "--port", str(port), "--map", str(map_path), "--no-scene",
           "--sim-speed", "50"]  # fmt: skip
    with log.open("ab") as out:
        proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            assert proc.poll() is None, f"carga serve exited: {log.read_text()[-3000:]}"
            try:
                if httpx.get(f"{url}/api/v1/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert time.monotonic() < deadline, f"carga serve did not start: {log.read_text()}"
            time.sleep(0.1)
        yield url, proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)


def _jobs(url: str) -> list[dict[str, Any]]:
    r = httpx.get(f"{url}/api/v1/jobs?limit=500&order=oldest", headers=auth("viewer"), timeout=5)
    return list(r.json()["items"])


def test_kill_9_while_jobs_run_then_restart_loses_nothing(
    database_url: str, tmp_path: Path, test_map: Path
) -> None:
    data, log = tmp_path / "data", tmp_path / "serve.log"
    accepted: list[int] = []
    with carga_serve(test_map, data, database_url, log) as (url, proc):
        for i in range(JOBS):
            pickup, dropoff = ROUTES[i % len(ROUTES)]
            body = {"pickup": pickup, "dropoff": dropoff, "payload_kg": 5, "external_id": f"k{i}"}
            r = httpx.post(f"{url}/api/v1/jobs", json=body, headers=auth("mes"), timeout=5)
            assert r.status_code == 201, r.text
            accepted.append(r.json()["id"])
        # kill the console while a job is under way and at least one is delivered
        deadline = time.monotonic() + 60
        while True:
            states = {j["id"]: j["state"] for j in _jobs(url)}
            running = [i for i, s in states.items() if s in ("to_dropoff", "unloading")]
            if running and "done" in states.values():
                break
            assert time.monotonic() < deadline, states
            time.sleep(0.01)
        # and a job accepted the instant before the kill must survive it too
        body = {"pickup": "a", "dropoff": "c", "external_id": "last-second"}
        r = httpx.post(f"{url}/api/v1/jobs", json=body, headers=auth("mes"), timeout=5)
        assert r.status_code == 201
        accepted.append(r.json()["id"])
        proc.send_signal(signal.SIGKILL)  # kill -9: no shutdown code runs
        proc.wait(timeout=30)
    # the job in progress at the kill, as stored (it may have moved on since the last look)
    store = open_store(database_url, data)
    (killed,) = store.in_progress("robot-1")
    store.close()
    in_flight, was = killed.id, killed.state

    with carga_serve(test_map, data, database_url, log) as (url, _):
        deadline = time.monotonic() + 90
        while True:
            jobs = _jobs(url)
            if all(j["state"] in ("done", "failed", "cancelled") for j in jobs):
                break
            assert time.monotonic() < deadline, [(j["id"], j["state"]) for j in jobs]
            time.sleep(0.05)
        again = httpx.post(f"{url}/api/v1/jobs", json=body, headers=auth("mes"), timeout=5)
        assert again.status_code == 200 and again.json()["id"] == accepted[-1]

    assert sorted(j["id"] for j in jobs) == sorted(accepted)  # none lost, none duplicated
    assert all(j["state"] == "done" for j in jobs), [(j["id"], j["state"]) for j in jobs]
    for job in jobs:
        assert states_of(job).count("done") == 1 and states_of(job).count("assigned") == 1
    resumed = next(j for j in jobs if j["id"] == in_flight)
    notes = [h["detail"] for h in resumed["history"]]
    assert f"resumed on robot-1 after a restart (was {was})" in notes, notes
    # after the restart the leg is driven again (with the load, if it was on board), and on
    tail = states_of(resumed)[notes.index(f"resumed on robot-1 after a restart (was {was})") :]
    legs = ["to_pickup", "loading", "to_dropoff", "unloading", "done"]
    assert tail == legs[legs.index(RESUME_STATE[was]) :], tail
