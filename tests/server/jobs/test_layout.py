"""The jobs package has no import cycle: the store interface imports no back-end, each back-end
imports the interface, and only the factory knows every back-end."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

JOBS = Path(__file__).resolve().parents[3] / "server" / "jobs"


def _imports(module: str) -> set[str]:
    """Every ``server.jobs.*`` module ``module`` imports, at its top or inside a function."""
    tree = ast.parse((JOBS / f"{module}.py").read_text())
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
        elif isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
    return {name.removeprefix("server.jobs.") for name in found if name.startswith("server.jobs.")}


def test_the_store_interface_imports_no_back_end() -> None:
    assert not _imports("store") & {"sqlite", "postgres", "factory"}
    assert "store" in _imports("sqlite") and "store" in _imports("postgres")
    assert {"sqlite", "postgres"} <= _imports("factory")


def test_importing_the_store_loads_no_back_end() -> None:
    code = (
        "import sys, server.jobs.store; "
        "print(sorted(m for m in sys.modules if m.startswith('server.jobs.')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split("\n")[0] == str(
        ["server.jobs.errors", "server.jobs.models", "server.jobs.rows", "server.jobs.store"]
    )
