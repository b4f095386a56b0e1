"""``carga calibrate umbmark`` through a parser built here (the lead registers it in cli.py)."""

import argparse
import json
import logging

import pytest

from core.errors import CargaError, InvalidParameter
from server.commands import calibrate


def run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="carga")
    sub = parser.add_subparsers(dest="command", required=True)
    calibrate.register(sub)
    args = parser.parse_args(argv)
    return int(args.run(args))


def test_json_holds_the_estimate_beside_the_simulators_values(
    capsys: pytest.CaptureFixture[str], caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.INFO, logger="carga"):
        assert run(["calibrate", "umbmark", "--rev-count", "2000", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)  # stdout is one JSON object, nothing else
    assert out["ok"] and out["profile"] == "uncalibrated" and out["runs"] == 5
    assert out["true"] == {"e_d": 1.003, "e_b": 1.015}
    est = out["estimate"]
    # 5 squares each way scatter by 0.21 % (E_b) and 0.034 % (E_d) over seeds 0-39 (1σ)
    assert est["e_b"] == pytest.approx(1.015, rel=0.008)
    assert est["e_d"] == pytest.approx(1.003, rel=0.0015)
    assert 0.001 < est["e_b_stderr"] < 0.004 and 0.0001 < est["e_d_stderr"] < 0.0006
    fix = out["corrections"]
    assert fix["rev_count"] == round(2000 * est["e_b"]) and fix["rev_count_scale"] == est["e_b"]
    assert fix["drift_factor"] == round(8192 * (1 / est["e_d"] - 1))
    assert [s["direction"] for s in out["squares"]] == ["cw", "ccw"] * 5
    first = out["squares"][0]
    assert first["error_m"] == pytest.approx(
        [t - o for t, o in zip(first["true_end_m"], first["odometric_end_m"], strict=True)]
    )
    progress = [r.getMessage() for r in caplog.records if r.getMessage().startswith("square")]
    assert len(progress) == 10 and progress[-1].startswith("square 10/10 ccw")


def test_the_ideal_profile_measures_no_error_and_prints_a_table(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert run(["calibrate", "umbmark", "--profile", "ideal", "--runs", "1"]) == 0
    text = capsys.readouterr().out
    rows = {
        line.split()[0]: line.split() for line in text.splitlines() if line[:3] in ("E_d", "E_b")
    }
    assert float(rows["E_d"][1]) == pytest.approx(1.0, abs=2e-5)
    assert float(rows["E_b"][1]) == pytest.approx(1.0, abs=2e-5)
    assert rows["E_b"][-1] == "1.00000"  # the simulator's true value
    assert "DriftFactor 0 -> 0" in text and "pass --rev-count N" in text


def test_plant_options_refine_the_profile(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["calibrate", "umbmark", "--profile", "ideal", "--runs", "1", "--json"]
    run([*argv, "--plant-option", "track_scale=1.02"])
    out = json.loads(capsys.readouterr().out)
    assert out["true"] == {"e_d": 1.0, "e_b": 1.02}
    assert out["estimate"]["e_b"] == pytest.approx(1.02, rel=1e-4)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--runs", "0"], "runs must be at least 1"),
        (["--side-m", "-4"], "side_m must be positive"),
        (["--plant-option", "track_scale=2"], "track_scale is a ratio near 1.0"),
        (["--rev-count", "70000"], "RevCount is a positive 16-bit"),
    ],
)
def test_bad_input_is_a_carga_error_that_says_what_to_fix(extra: list[str], message: str) -> None:
    with pytest.raises(CargaError, match=message) as err:
        run(["calibrate", "umbmark", "--runs", "1", *extra])
    assert isinstance(err.value, InvalidParameter)
