"""Run logs: every control tick of a mission as one CSV row, kept under the data directory."""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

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
    """One mission's log: a CSV file and a JSON file of :class:`RunInfo` beside it."""

    def __init__(self, directory: Path, info: RunInfo) -> None:
        directory.mkdir(parents=True, exist_ok=True)
        self.info = info
        self.csv_path = directory / f"{info.id}.csv"
        self.meta_path = directory / f"{info.id}.json"
        self._file = self.csv_path.open("w", newline="")
        self._writer = csv.writer(self._file)
        self._writer.writerow(COLUMNS)
        self._save_meta()

    def _save_meta(self) -> None:
        self.meta_path.write_text(json.dumps(asdict(self.info)))

    def write(self, row: dict[str, Any]) -> None:
        """Append one tick (keys of :data:`COLUMNS`; sonar as a sequence of metres)."""
        values = []
        for col in COLUMNS:
            v = row.get(col, "")
            if col == "sonar_m":
                v = " ".join(_cell(float(r)) for r in v)
            elif isinstance(v, float):
                v = _cell(v)
            values.append(v)
        self._writer.writerow(values)
        self.info.ticks += 1
        err = row.get("error_m", 0.0)
        if isinstance(err, float) and math.isfinite(err):
            self.info.max_error_m = max(self.info.max_error_m, err)
        if self.info.ticks % 50 == 0:
            self._file.flush()

    def close(self, status: str, reason: str) -> None:
        """Finish the log with the mission's outcome."""
        self.info.status, self.info.reason, self.info.ended_at = status, reason, time.time()
        self._file.close()
        self._save_meta()


class RunStore:
    """The run logs in one directory."""

    def __init__(self, directory: Path) -> None:
        self.directory = directory
        directory.mkdir(parents=True, exist_ok=True)

    def open(self, info: RunInfo) -> RunLog:
        """Start a new log."""
        return RunLog(self.directory, info)

    def list(self) -> list[RunInfo]:
        """Every run, newest first."""
        infos = []
        for meta in self.directory.glob("*.json"):
            try:
                infos.append(RunInfo(**json.loads(meta.read_text())))
            except (ValueError, TypeError):
                continue  # a half-written file of a run that is starting
        return sorted(infos, key=lambda r: r.started_at, reverse=True)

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
