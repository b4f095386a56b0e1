"""``carga mission``, ``carga bench missions|barn``: JSON shapes, plots, errors."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import pytest

from core.scenarios.courtyard import run_courtyard
from server.cli import main

MAPS = Path(__file__).resolve().parents[2] / "maps"
MISSION_KEYS = [
    "reached", "reason", "time_s", "path_length_m", "collisions", "min_clearance_m",
    "max_track_error_m", "replans", "true_error_m", "true_heading_error_rad",
    "localization_error_m", "max_localization_error_m", "settle_error_m", "lost_s",
]  # fmt: skip


def _run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_mission_json_has_exactly_the_summary_and_the_plot_is_written(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    png = tmp_path / "mission.png"
    code, out, _ = _run(
        capsys, "mission", "--map", str(MAPS / "courtyard.yaml"),
        "--world", str(MAPS / "courtyard.world.yaml"), "--start", "home", "--goal", "7.87,2.98",
        "--planner", "hybrid_astar", "--plant", "ideal", "--plot", str(png), "--json",
    )  # fmt: skip
    doc = json.loads(out)
    assert code == 0 and list(doc) == MISSION_KEYS
    assert doc["reached"] and doc["collisions"] == 0 and doc["replans"] >= 1
    # a goal without a heading is judged on position only, on the true pose
    assert doc["true_error_m"] <= 0.15 and doc["true_heading_error_rad"] is None
    assert png.stat().st_size > 10_000


def test_mission_with_an_unknown_station_is_a_user_error(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, err = _run(
        capsys, "mission", "--map", str(MAPS / "courtyard.yaml"), "--start", "home",
        "--goal", "kitchen", "--json",
    )  # fmt: skip
    assert code == 2 and "kitchen" in err and "goal" in err
    assert json.loads(out)["ok"] is False


def test_bench_missions_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "bench", "missions", "--n", "2", "--seed", "3", "--workers", "1",
                        "--json")  # fmt: skip
    doc = json.loads(out)
    assert code == 0 and list(doc) == [
        "n", "success_rate", "collisions", "collided", "mean_time_s", "failures",
        "true_error_m", "localization_error_m", "settle_error_m", "settled_off",
        "failure_causes",
    ]  # fmt: skip
    # seeds 3 and 4 are reached on the truth without a contact (deterministic for the seeds)
    assert doc["n"] == 2 and doc["success_rate"] == 1.0 and doc["failures"] == []
    assert doc["failure_causes"] == {"localization": 0, "navigation": 0}
    assert doc["settled_off"] == [] and doc["settle_error_m"]["max"] <= 0.3
    assert doc["collisions"] == 0 and doc["collided"] == []
    assert set(doc["true_error_m"]) == {"p50", "p95", "max"}
    assert 0.0 < doc["true_error_m"]["max"] <= 0.15  # within the station tolerance


def test_bench_missions_sorts_a_failure_whose_start_cloud_settled_off_as_localization(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # seed 214 (measured in session 18; seed 22, which settled 0.45 m off before, is reached
    # since): the start's cloud settles 0.54 m off among the aisles' boxes, the filter later
    # loses the robot for 3.3 s and relocalizes it 4.4 m off, and the time runs out
    code, out, _ = _run(capsys, "bench", "missions", "--n", "1", "--seed", "214", "--workers",
                        "1", "--json")  # fmt: skip
    doc = json.loads(out)
    assert code == 0 and doc["success_rate"] == 0.0 and doc["settled_off"] == [214]
    assert 0.4 < doc["settle_error_m"]["max"] < 0.7  # measured: 0.537 m
    (failure,) = doc["failures"]
    assert failure["seed"] == 214 and failure["reason"].startswith("time limit")
    assert failure["cause"] == "localization" and failure["lost_s"] > 0.0
    assert 3.0 < failure["max_localization_error_m"] < 6.0  # measured: 4.4 m
    assert doc["failure_causes"] == {"localization": 1, "navigation": 0}


def test_bench_barn_json_on_one_world(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "bench", "barn", "--worlds", "12", "--workers", "1", "--plant",
                        "ideal", "--json")  # fmt: skip
    doc = json.loads(out)
    assert code == 0
    assert list(doc) == [
        "worlds", "runs", "success_rate", "collisions", "timeouts", "score", "true_error_m",
        "localization_error_m", "per_world",
    ]  # fmt: skip
    assert doc["worlds"] == 1 and doc["runs"] == 1 and doc["per_world"][0]["world"] == 12
    assert doc["success_rate"] == 1.0 and doc["collisions"] == 0
    assert 0.0 < doc["score"] <= 0.5  # success × t_opt / clip(t, 2 t_opt, 8 t_opt)
    assert doc["true_error_m"]["max"] <= 1.0  # success is the true pose within 1 m


def test_bench_barn_refuses_a_world_it_does_not_have(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(capsys, "bench", "barn", "--worlds", "7", "--workers", "1")
    assert code == 2 and "world 7" in err


def test_courtyard_rows_carry_the_thesis_errors_for_impedance() -> None:
    runs = run_courtyard(MAPS, planners=("hybrid_astar",))
    rows = [r.row() for r in runs]
    assert [(r["avoid"], r["controller"]) for r in rows] == [
        ("costmap", "kanayama-pred"), ("impedance", "pid"),
    ]  # fmt: skip
    assert all(r["thesis_max_error"] == "0.2-0.5 m" for r in rows)
    assert rows[0]["reached"] and rows[0]["collisions"] == 0  # Hybrid A* ends on the heading
    assert rows[0]["true_error_m"] <= 0.15 and rows[0]["true_heading_error_rad"] <= 0.175


def test_bench_shift_json_has_exactly_the_issue_keys(
    capsys: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="carga")
    code, out, _ = _run(capsys, "bench", "shift", "--legs", "1", "--seed", "2",
                          "--localization", "odometry", "--json")  # fmt: skip
    doc = json.loads(out)
    assert code == 0 and list(doc) == [
        "legs", "reached", "success_rate", "collisions", "distance_m", "true_error_m",
        "localization_error_m", "failures", "wall_s", "collided",
    ]  # fmt: skip
    assert doc["legs"] == 1 and set(doc["localization_error_m"]) == {"p50", "p95", "max"}
    assert "leg 1/1" in caplog.text  # progress goes to the log (stderr)


def test_bench_shift_refuses_no_legs(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = _run(capsys, "bench", "shift", "--legs", "0")
    assert code == 2 and "--legs must be at least 1" in err


def test_experiment_courtyard_json_names_its_plant(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = _run(capsys, "experiment", "courtyard", "--plant", "ideal", "--json")
    doc = json.loads(out)
    assert code == 0 and list(doc) == ["scenario", "plant", "rows"]
    assert doc["plant"]["track_scale"] == 1.0 and len(doc["rows"]) == 8
    assert all(r["localization_error_m"] is not None for r in doc["rows"])
