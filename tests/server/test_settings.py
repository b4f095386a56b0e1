"""Settings from ``CARGA_*`` variables (pydantic-settings): names, lists, errors, overrides."""

from __future__ import annotations

from pathlib import Path

import pytest

from core.catalogue import DEFAULT_PLANNER
from server.api.auth import parse_tokens
from server.settings import Settings, SettingsError


def test_defaults_include_the_hardening_fields() -> None:
    s = Settings.from_env({})
    assert s.trusted_hosts == ["localhost", "127.0.0.1", "::1", "testserver"]
    assert s.max_body_bytes == 16 * 1024 * 1024
    assert (s.localization, s.plant_profile, s.runs_keep) == ("mcl", "uncalibrated", 200)
    assert s.jobs_planner == DEFAULT_PLANNER
    assert s.map_path.name == "courtyard.yaml" and s.world_path is not None


@pytest.mark.parametrize(
    ("var", "field"),
    [("CARGA_CORS_ORIGINS", "cors_origins"), ("CARGA_TRUSTED_HOSTS", "trusted_hosts")],  # fmt: skip
)
def test_list_variables_are_comma_separated_or_json(var: str, field: str) -> None:
    assert getattr(Settings.from_env({var: " a.example, b.example ,"}), field) == [
        "a.example",
        "b.example",
    ]
    assert getattr(Settings.from_env({var: '["c.example"]'}), field) == ["c.example"]
    assert getattr(Settings.from_env({var: ""}), field) == []


def test_tokens_stay_a_comma_separated_role_secret_list() -> None:
    s = Settings.from_env({"CARGA_TOKENS": "viewer:viewer-secret-1,admin:admin-secret-1"})
    assert [role for role, _ in parse_tokens(s.tokens)] == ["viewer", "admin"]


def test_every_variable_keeps_its_name(tmp_path: Path) -> None:
    env = {
        "CARGA_DATA_DIR": str(tmp_path),
        "CARGA_MAP": str(tmp_path / "m.yaml"),
        "CARGA_WORLD": str(tmp_path / "w.yaml"),
        "CARGA_SCENE": "false",
        "CARGA_JOBS_PLANNER": "astar",
        "CARGA_JOBS_AUTO_CONFIRM": "0",
        "CARGA_MAX_BODY_BYTES": "1024",
        "CARGA_LOCALIZATION": "odometry",
        "CARGA_PLANT_PROFILE": "ideal",
        "CARGA_RUNS_KEEP": "5",
        "CARGA_VDA5050_BROKER": "mqtt://broker:1883",  # another settings object's variable
    }
    s = Settings.from_env(env)
    assert (s.data_dir, s.map_path, s.world_path) == (
        tmp_path,
        tmp_path / "m.yaml",
        tmp_path / "w.yaml",
    )
    assert (s.scene, s.jobs_planner, s.jobs_auto_confirm) == (False, "astar", False)
    assert (s.max_body_bytes, s.localization, s.plant_profile, s.runs_keep) == (
        1024,
        "odometry",
        "ideal",
        5,
    )


def test_keywords_win_over_the_environment_and_os_environ_is_read(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    assert Settings.from_env({"CARGA_SIM_SPEED": "4"}, sim_speed=2.0).sim_speed == 2.0
    monkeypatch.setenv("CARGA_LOOP_HZ", "20")
    monkeypatch.setenv("CARGA_MAP", str(tmp_path / "env.yaml"))
    assert Settings().loop_hz == 20.0 and Settings.from_env().loop_hz == 20.0
    assert Settings(map_path=tmp_path / "kw.yaml").map_path == tmp_path / "kw.yaml"
    assert Settings.from_env({}).loop_hz == 10.0  # a given mapping replaces os.environ


@pytest.mark.parametrize(
    ("env", "says"),
    [
        ({"CARGA_JOBS_PLANNER": "dstar"}, "jobs_planner (CARGA_JOBS_PLANNER) = 'dstar'"),
        ({"CARGA_LOCALIZATION": "gps"}, "'mcl' or 'odometry'"),
        ({"CARGA_RUNS_KEEP": "0"}, "runs_keep (CARGA_RUNS_KEEP) = '0': Input should be greater"),
        ({"CARGA_MAX_BODY_BYTES": "lots"}, "CARGA_MAX_BODY_BYTES) = 'lots'"),
        ({"CARGA_TRUSTED_HOSTS": '["a"'}, "CARGA_TRUSTED_HOSTS"),
        ({"CARGA_VISER_PORT": "70000"}, "less than or equal to 65535"),
    ],
)
def test_a_bad_variable_is_named_with_its_value_and_what_it_must_be(
    env: dict[str, str], says: str
) -> None:
    with pytest.raises(SettingsError) as err:
        Settings.from_env(env)
    assert says in str(err.value)


def test_a_bad_keyword_is_named_as_the_keyword() -> None:
    with pytest.raises(SettingsError, match=r"^setting sim_speed = -1: Input should be greater"):
        Settings.from_env({}, sim_speed=-1)
