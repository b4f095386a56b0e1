import json
from pathlib import Path

import pytest

from core.control import CONTROLLERS
from server.cli import main

ROW_KEYS = {
    "test",
    "shape",
    "duration_s",
    "controller",
    "max_error_m",
    "steady_max_error_m",
    "rms_error_m",
    "final_error_m",
    "max_wheel_speed_mps",
    "thesis_error_m",
}


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    out = capsys.readouterr().out
    return json.loads(out)  # the whole of stdout is one JSON object


def test_track_json_csv_and_plot(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    argv = ["track", "--shape", "circle", "--radius", "1", "--duration", "40"]
    argv += ["--controller", "kanayama", "--csv", str(csv), "--plot", str(png), "--json"]
    out = _json(capsys, argv)
    assert out["ok"] and out["controller"] == "kanayama"
    assert out["metrics"]["steady_max_error_m"] < 0.01
    assert out["plant"]["command_mode"] == "vel_rvel"
    assert csv.read_text().splitlines()[0].startswith("t_s,ref_x_m,ref_y_m")
    assert png.stat().st_size > 10_000


def test_ident_reads_the_track_csv(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    csv = tmp_path / "ol.csv"
    argv = ["track", "--shape", "line", "--to", "3,0", "--duration", "30", "--controller", "pid"]
    argv += ["--param", "kp=0", "--param", "ti_s=0", "--param", "td_s=0", "--csv", str(csv)]
    assert main(argv) == 0
    capsys.readouterr()
    out = _json(capsys, ["ident", "--csv", str(csv), "--model", "integrator_lag", "--json"])
    (fit,) = out["models"]
    assert fit["kind"] == "integrator_lag" and fit["fit_percent"] > 99
    assert fit["gain"] == pytest.approx(1.0, rel=0.01)


def test_experiment_json_schema_on_one_test(capsys: pytest.CaptureFixture[str]) -> None:
    out = _json(capsys, ["experiment", "thesis", "--test", "circle-R1-T40", "--json"])
    assert set(out) == {"plant", "rows"} and out["plant"]["payload_kg"] == 0.0
    rows = out["rows"]
    assert [r["controller"] for r in rows] == list(CONTROLLERS)
    for r in rows:
        assert set(r) == ROW_KEYS
        assert r["test"] == "circle-R1-T40" and r["shape"] == "circle" and r["duration_s"] == 40
    by = {r["controller"]: r for r in rows}
    assert by["pid"]["thesis_error_m"] == [0.045, 0.045]
    assert by["pid2dof"]["thesis_error_m"] == [0.023, 0.023]
    assert by["kanayama"]["thesis_error_m"] is None
    # the acceptance on this test: pid within 1/3-3x of the thesis, the best within half 2-DOF
    assert 0.045 / 3 <= by["pid"]["steady_max_error_m"] <= 0.045 * 3
    assert min(r["steady_max_error_m"] for r in rows) <= 0.023 / 2


def test_design_json_reproduces_the_thesis(capsys: pytest.CaptureFixture[str]) -> None:
    out = _json(capsys, ["design", "--model", "thesis", "--json"])
    assert [round(out["pid"][k], 2) for k in ("kp", "ti_s", "td_s")] == [0.64, 2.42, 0.65]
    assert out["thesis_printed"]["pid2dof"]["kp"] == 2.99
    out = _json(capsys, ["design", "--model", "integrator_lag", "--tau", "0.25", "--json"])
    assert out["pid"]["kp"] == pytest.approx(1.76)


def test_human_outputs(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["experiment", "thesis", "--test", "line-3-0-T30", "--controller", "pid"]) == 0
    out = capsys.readouterr().out
    assert "line-3-0-T30" in out and "0.01" in out
    assert main(["design", "--model", "thesis"]) == 0
    assert "printed" in capsys.readouterr().out


@pytest.mark.parametrize(
    "argv, message",
    [
        (["track", "--shape", "circle", "--duration", "40", "--param", "kq=1"], "known:"),
        (["track", "--shape", "line", "--radius", "1", "--duration", "30"], "--to"),
        (["track", "--shape", "rose", "--duration", "-1"], "duration"),
        (["track", "--shape", "rose", "--duration", "40", "--plant-option", "lag=1"], "known:"),
        (["experiment", "thesis", "--test", "circle-R2"], "unknown test"),
        (["design", "--model", "lag", "--tau", "0.23", "--gain", "48.82"], "settling_s"),
    ],
)
def test_bad_input_is_one_json_error(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    assert main([*argv, "--json"]) == 2
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["ok"] is False and out["kind"] == "InvalidParameter"
    assert message in out["error"] and message in captured.err
