"""Run logs: every control tick of a mission as one CSV row, kept under the data directory.

Logging never stops the robot: a full or read-only disk turns logging off for that run
(:attr:`RunLog.failed` says why, once, through ``on_failure``) and the mission goes on. The
store keeps the newest ``keep`` runs and deletes older ones as new runs start.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import IO, Any

log = logging.getLogger("carga.runlog")

#: Runs kept by default (``CARGA_RUNS_KEEP``).
DEFAULT_KEEP_RUNS = 200

#: Columns of every run log, in order (SI units).
COLUMNS: tuple[str, ...] = (
    "t_s",
    "status",
    "ref_x_m",
    "ref_y_m",
    "ref_theta_rad",
    "odom_x_m",
    "odom_y_m",
    "odom_theta_rad",
    "map_x_m",
    "map_y_m",
    "map_theta_rad",
    "loc_status",
    "loc_std_xy_m",
    "true_x_m",
    "true_y_m",
    "true_theta_rad",
    "cmd_v_mps",
    "cmd_omega_radps",
    "left_mps",
    "right_mps",
    "error_m",
    "zone",
    "sonar_m",
)


@dataclass
class RunInfo:
    """What a run was and how it ended."""

    id: str
    kind: str
    started_at: float
    planner: str
    controller: str
    goal: dict[str, float] | None
    status: str = "moving"
    reason: str = ""
    ended_at: float | None = None
    ticks: int = 0
    max_error_m: float = 0.0


def _cell(value: float) -> str:
    return "" if not math.isfinite(value) else f"{value:.5g}"


class RunLog:
    """One mission's log: a CSV file and a JSON file of :class:`RunInfo` beside it.

    Args:
        directory: where the files go.
        info: the run's summary (updated as ticks arrive).
        on_failure: told once, with the reason, when the disk refuses a write.
    """

    def __init__(
        self,
        directory: Path,
        info: RunInfo,
        on_failure: Callable[[str], None] | None = None,
    ) -> None:
        self.info = info
        self.csv_path = directory / f"{info.id}.csv"
        self.meta_path = directory / f"{info.id}.json"
        self.failed: str | None = None
        self._on_failure = on_failure
        self._file: IO[str] | None = None
        try:
            directory.mkdir(parents=True, exist_ok=True)
            self._file = self.csv_path.open("w", newline="")
            self._writer = csv.writer(self._file)
            self._writer.writerow(COLUMNS)
            self._save_meta()
        except OSError as err:
            self._fail(err)

    def _fail(self, err: OSError) -> None:
        """Turn logging off for this run; the mission goes on."""
        if self.failed is not None:
            return
        self.failed = f"run log {self.info.id} turned off: {err.strerror or err}"
        log.warning("%s", self.failed)
        if self._file is not None:
            try:
                self._file.close()
            except OSError:
                pass  # the buffered rows are lost with the disk; nothing more to do
            self._file = None
        if self._on_failure is not None:
            self._on_failure(self.failed)

    def _save_meta(self) -> None:
        """Replace the meta file whole (written beside it, then renamed over it): a reader
        never sees half of it, and each save is a new file (see :meth:`RunStore.list`)."""
        part = self.meta_path.with_name(self.meta_path.name + ".part")
        part.write_text(json.dumps(asdict(self.info)))
        os.replace(part, self.meta_path)

    def write(self, row: dict[str, Any]) -> None:
        """Append one tick (keys of :data:`COLUMNS`; sonar as a sequence of metres)."""
        self.info.ticks += 1
        err = row.get("error_m", 0.0)
        if isinstance(err, float) and math.isfinite(err):
            self.info.max_error_m = max(self.info.max_error_m, err)
        if self._file is None:
            return
        values = []
        for col in COLUMNS:
            v = row.get(col, "")
            if col == "sonar_m":
                v = " ".join(_cell(float(r)) for r in v)
            elif isinstance(v, float):
                v = _cell(v)
            values.append(v)
        try:
            self._writer.writerow(values)
            if self.info.ticks % 50 == 0:
                self._file.flush()
        except OSError as error:
            self._fail(error)

    def close(self, status: str, reason: str) -> None:
        """Finish the log with the mission's outcome."""
        self.info.status, self.info.reason, self.info.ended_at = status, reason, time.time()
        if self.failed is not None and self._file is None and not self.meta_path.exists():
            return
        try:
            if self._file is not None:
                self._file.close()
                self._file = None
            self._save_meta()
        except OSError as err:
            self._fail(err)


class RunStore:
    """The run logs in one directory, the newest ``keep`` of them.

    Args:
        directory: where the runs are kept.
        keep: how many runs to keep; older ones are deleted when a run starts.
    """

    def __init__(self, directory: Path, keep: int = DEFAULT_KEEP_RUNS) -> None:
        if keep < 1:
            raise ValueError(f"runs to keep must be at least 1; got {keep}")
        self.directory = directory
        self.keep = keep
        #: per meta file: its identity (inode, size, time) when read, and what it said
        self._read: dict[str, tuple[tuple[int, int, int], RunInfo]] = {}
        directory.mkdir(parents=True, exist_ok=True)

    def open(self, info: RunInfo, on_failure: Callable[[str], None] | None = None) -> RunLog:
        """Start a new log (never raises: a disk fault turns that run's logging off)."""
        self.prune(self.keep - 1)
        return RunLog(self.directory, info, on_failure)

    def prune(self, keep: int) -> int:
        """Delete all but the newest ``keep`` runs; how many were deleted."""
        try:
            metas = sorted(self.directory.glob("*.json"), key=_started_at, reverse=True)
        except OSError:
            return 0
        deleted = 0
        for meta in metas[max(keep, 0) :]:
            part = meta.with_name(meta.name + ".part")  # a save cut short by a crash
            for path in (meta, meta.with_suffix(".csv"), part):
                try:
                    path.unlink(missing_ok=True)
                except OSError as err:
                    log.warning("could not delete old run file %s: %s", path, err)
            deleted += 1
        return deleted

    def list(self) -> list[RunInfo]:
        """Every run, newest first.

        A meta file is read again only when it is another file than last time (its inode,
        size or modification time differ; a run replaces its file whole at each save), so a
        listing of 200 runs costs 200 stats, not 200 reads and parses. The answers are shared
        between calls: read them, do not change them."""
        try:
            with os.scandir(self.directory) as scan:
                entries = [e for e in scan if e.name.endswith(".json")]
        except OSError:
            return []
        read: dict[str, tuple[tuple[int, int, int], RunInfo]] = {}
        for entry in entries:
            try:
                st = entry.stat()
                identity = (st.st_ino, st.st_size, st.st_mtime_ns)
                known = self._read.get(entry.name)
                if known is not None and known[0] == identity:
                    read[entry.name] = known
                else:
                    read[entry.name] = (
                        identity,
                        RunInfo(**json.loads(Path(entry.path).read_text())),
                    )
            except (OSError, ValueError, TypeError):
                continue  # gone since the scan, or not a run's meta file
        self._read = read  # whole, so a listing in another thread sees one or the other
        return sorted((info for _, info in read.values()), key=lambda r: r.started_at, reverse=True)

    def get(self, run_id: str) -> RunInfo | None:
        """One run's info, or None."""
        meta = self.directory / f"{Path(run_id).name}.json"
        if not meta.is_file():
            return None
        return RunInfo(**json.loads(meta.read_text()))

    def csv_path(self, run_id: str) -> Path | None:
        """The CSV of a run, or None."""
        path = self.directory / f"{Path(run_id).name}.csv"
        return path if path.is_file() else None


def _started_at(meta: Path) -> float:
    """When the run of a meta file started (its file time if the file is unreadable)."""
    try:
        return float(json.loads(meta.read_text())["started_at"])
    except (OSError, ValueError, KeyError, TypeError):
        try:
            return meta.stat().st_mtime
        except OSError:
            return 0.0
