"""Run logs fail soft on a full disk and keep only the newest runs."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from server.runlog import RunInfo, RunStore


def _info(run_id: str, started_at: float) -> RunInfo:
    return RunInfo(run_id, "goal", started_at, "astar", "pid", None)


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="needs Linux's /dev/full")
def test_a_full_disk_turns_logging_off_once_and_the_mission_goes_on(tmp_path: Path) -> None:
    store = RunStore(tmp_path)
    (tmp_path / "r1.csv").symlink_to("/dev/full")  # every write reports ENOSPC, as a full disk
    told: list[str] = []
    run = store.open(_info("r1", 1.0), on_failure=told.append)
    for k in range(120):
        run.write({"t_s": 0.1 * k, "status": "moving", "error_m": 0.01 * k, "sonar_m": ()})
    run.close("arrived", "")
    assert len(told) == 1 and "No space left on device" in told[0]
    assert run.failed == told[0]
    # the summary still counts every tick, so the API reports the run truthfully
    assert run.info.ticks == 120
    assert run.info.max_error_m == pytest.approx(1.19)
    assert store.get("r1") is not None and store.get("r1").status == "arrived"  # type: ignore[union-attr]


def test_the_store_keeps_the_newest_runs(tmp_path: Path) -> None:
    store = RunStore(tmp_path, keep=3)
    for k in range(5):
        store.open(_info(f"r{k}", 100.0 + k)).close("arrived", "")
        if k == 0:  # a save of r0 that a crash cut short goes with r0
            (tmp_path / "r0.json.part").write_text('{"id": "r0", "ki')
    kept = [r.id for r in store.list()]
    assert kept == ["r4", "r3", "r2"]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        f"r{k}.{ext}" for k in (2, 3, 4) for ext in ("csv", "json")
    )


def test_keeping_no_runs_is_refused() -> None:
    with pytest.raises(ValueError, match="at least 1"):
        RunStore(Path("/nonexistent"), keep=0)


def test_a_listing_reads_again_only_the_runs_that_changed_and_sees_their_end(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    store = RunStore(tmp_path)
    for k in range(5):
        store.open(_info(f"r{k}", 100.0 + k)).close("arrived", "")
    live = store.open(_info("r5", 105.0))  # still under way
    reads: list[str] = []
    read_text = Path.read_text

    def counted(self: Path, *args: object, **kw: object) -> str:
        reads.append(self.name)
        return read_text(self, *args, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(Path, "read_text", counted)
    first = store.list()
    assert [r.id for r in first] == ["r5", "r4", "r3", "r2", "r1", "r0"]
    assert first[0].status == "moving" and len(reads) == 6
    reads.clear()
    assert [r.id for r in store.list()] == [r.id for r in first] and reads == []
    live.close("failed", "blocked")
    listed = store.list()
    assert reads == ["r5.json"]  # only the run whose file was replaced
    assert (listed[0].id, listed[0].status, listed[0].reason) == ("r5", "failed", "blocked")
    assert not list(tmp_path.glob("*.part"))  # every save renamed over its file
