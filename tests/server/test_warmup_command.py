"""``carga warmup`` fills numba's on-disk cache with the console's and the planners' kernels."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

#: The cache index files of one kernel from each part the command warms: the navigation loop
#: (the sonar model), the map loaders (the line rasterizer) and the planners (JPS, Hybrid A*).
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
    probe = subprocess.run(
        [sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120, check=True
    )
    indexes = [Path(p) for p in json.loads(probe.stdout)]
    for index in indexes:  # forget these four: only the command can make them again here
        index.unlink(missing_ok=True)
    run = subprocess.run(
        [sys.executable, "-m", "server.cli", "warmup"],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "every kernel compiled or loaded" in run.stderr
    assert run.stdout == ""  # progress goes to stderr
    for index in indexes:
        assert index.is_file(), f"carga warmup did not compile {index.name}"
