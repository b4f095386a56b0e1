"""The ``carga`` command imports only what the command that runs needs."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from server.cli import build_parser, chosen_command
from server.commands import COMMANDS

HEAVY = ("numba", "scipy", "matplotlib", "fastapi", "viser")
ROOT = Path(__file__).resolve().parents[2]


def _imported_after(code: str, packages_only: bool = True) -> set[str]:
    """The modules loaded once ``code`` ran in a fresh interpreter (top-level packages only,
    unless ``packages_only`` is false)."""
    probe = (
        "import sys, contextlib, io\n"
        "from server.cli import main\n"
        f"with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    try:\n        {code}\n    except SystemExit:\n        pass\n"
        f"top = {packages_only}\n"
        "print(' '.join(sorted(m for m in sys.modules if not top or '.' not in m)))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe],
        check=True,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    return set(out.stdout.split())


def test_help_lists_every_command_without_importing_any_heavy_library() -> None:
    loaded = _imported_after("main(['--help'])")
    assert not loaded & set(HEAVY), loaded & set(HEAVY)


def test_a_command_imports_its_own_libraries_and_not_the_console() -> None:
    loaded = _imported_after("main(['plan', '--help'])")
    assert "numba" in loaded  # the planners
    assert not loaded & {"matplotlib", "fastapi", "viser"}, loaded


def test_an_astar_plan_does_not_import_scipy_ndimage() -> None:
    # numba imports scipy's top package itself; ndimage (about 0.2 s of a fresh process) is
    # needed only for the other planners' reachability test and for error messages
    argv = ["plan", "--map", "maps/courtyard.yaml", "--start", "home", "--goal", "goal"]
    loaded = _imported_after(f"main({argv!r})", packages_only=False)
    assert "core.planning.jps" in loaded  # the plan was made
    assert "scipy.ndimage" not in loaded
    # nor scipy.linalg, which numba's BLAS check would import (server.commands._numba)
    assert "numba.np.arraymath" in loaded  # numba's NumPy layer was loaded ...
    assert not {"scipy.linalg", "numpy.f2py"} & loaded  # ... without it


def test_numba_started_without_scipy_blas_leaves_scipy_importable() -> None:
    code = (
        "from server.commands._numba import start_numba_without_scipy_blas as s; "
        "assert s(); assert not s(); "
        "import numba.np.arraymath as a; assert a._HAVE_BLAS is False; "
        "import scipy.linalg.cython_blas"
    )
    loaded = _imported_after(code, packages_only=False)
    assert "scipy.linalg.cython_blas" in loaded


def test_a_plan_is_the_same_with_numba_started_without_scipy_blas() -> None:
    argv = ["plan", "--map", "maps/courtyard.yaml", "--start", "home", "--goal", "goal", "--json"]
    runs = []
    # as the command runs (BLAS hidden), and with SciPy's BLAS loaded first (nothing to hide)
    for preload in ("", "import scipy.linalg.cython_blas; "):
        probe = (
            f"{preload}from server.cli import main; main({argv!r}); "
            "import numba.np.arraymath as a; print(a._HAVE_BLAS)"
        )
        out = subprocess.run(
            [sys.executable, "-c", probe], check=True, capture_output=True, text=True,
            timeout=120, cwd=ROOT,
        )  # fmt: skip
        plan_json, have_blas = out.stdout.rsplit("\n", 2)[:2]
        runs.append((json.loads(plan_json), have_blas))
    assert [have for _, have in runs] == ["False", "True"]
    for run, _ in runs:
        run.pop("time_s")
        run["stats"].pop("time_s", None)
    assert runs[0][0] == runs[1][0]


def test_the_full_parser_knows_every_command_and_the_lazy_one_names_them_all() -> None:
    full = build_parser()
    lazy = build_parser(["plan", "--help"])
    for parser in (full, lazy):
        sub = next(a for a in parser._actions if a.dest == "command")
        assert set(sub.choices) == set(COMMANDS)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("argv", "command"),
    [(["-v", "bench", "shift"], "bench"), (["--help"], None), (["plan", "--map", "x"], "plan")],
)
def test_the_command_is_the_first_token_that_names_one(argv: list[str], command: str) -> None:
    assert chosen_command(argv) == command
