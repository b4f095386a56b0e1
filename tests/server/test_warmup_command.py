"""``carga warmup`` fills numba's on-disk cache with the console's and the planners' kernels."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

PROBE = """
import json
from core.localization.sonar_model import _score_beams
from core.maps.raycast import _mark_segments
from core.planning.jps import _jps_kernel
from core.planning._hybrid_kernel import search
print(json.dumps([f._cache._cache_file._index_path for f in
                  (_score_beams, _mark_segments, _jps_kernel, search)]))
"""


def test_warmup_compiles_the_kernels_of_the_loop_the_planners_and_the_maps() -> None:
    run = subprocess.run(
        [sys.executable, "-m", "server.cli", "warmup"],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "every kernel compiled or loaded" in run.stderr
    assert run.stdout == ""  # progress goes to stderr
    probe = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120, check=True
    )
    for index in json.loads(probe.stdout):
        assert Path(index).is_file(), f"no numba cache index {index}"
