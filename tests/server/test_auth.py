import pytest

from server.api.auth import ROLE_PERMISSIONS, TokenStore, digest, parse_tokens
from server.settings import Settings


def test_tokens_authenticate_to_their_role_and_are_stored_hashed() -> None:
    store = TokenStore.from_spec("operator:secret-op1,viewer:secret-vw2")
    op = store.authenticate("secret-op1")
    assert op is not None and op.role == "operator" and op.may("drive") and not op.may("maps")
    assert store.authenticate("secret-op") is None
    assert "secret-op1" not in repr(store.__dict__) and digest("secret-op1") in store._by_digest


def test_every_role_reads_and_only_admin_edits_maps() -> None:
    assert all("read" in perms for perms in ROLE_PERMISSIONS.values())
    assert [r for r, p in ROLE_PERMISSIONS.items() if "maps" in p] == ["admin"]
    assert [r for r, p in ROLE_PERMISSIONS.items() if "jobs" in p] == ["mes", "admin"]


@pytest.mark.parametrize(
    ("spec", "message"),
    [("operator", "role:secret"), ("pilot:abcdefgh", "unknown"), ("viewer:short", "8 characters")],
)
def test_malformed_token_specs_say_what_is_wrong(spec: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        parse_tokens(spec)


def test_settings_from_environment() -> None:
    s = Settings.from_env(
        {"CARGA_AUTH": "open", "CARGA_VISER_PORT": "0", "CARGA_CORS_ORIGINS": "http://a, http://b"}
    )
    assert s.auth == "open" and s.viser_port == 0 and s.cors_origins == ["http://a", "http://b"]
    with pytest.raises(ValueError, match="auth"):
        Settings.from_env({"CARGA_AUTH": "maybe"})
    with pytest.raises(ValueError, match="role:secret"):
        Settings.from_env({"CARGA_TOKENS": "nonsense"})
