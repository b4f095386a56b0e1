"""``carga warmup``: compile the console's numba kernels into their on-disk cache.

numba compiles a kernel at its first call and caches the machine code beside its source (in
``__pycache__``). In a fresh install that is most of a minute of compiling on two cores, which
the console's first start would otherwise pay before it answers (its runtime warms every
kernel up before the loop runs, and both planning workers compiled the same planners side by
side). ``make install`` and the Docker image run this once.
"""

from __future__ import annotations

import argparse
import multiprocessing
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from core.nav.config import NavigatorConfig
from core.nav.warmup import warm_up_navigation
from core.robot import P3DX
from server.commands import summary
from server.commands._io import log
from server.maps_store import MapStore
from server.runtime.planning import warm_up_planners

#: The loop period the kernels are warmed with (their machine code does not depend on it).
WARM_UP_CYCLE_S = 0.1


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``warmup`` sub-command."""
    p = sub.add_parser(
        "warmup",
        help=summary("warmup"),
        description="Compile every numba kernel that the console and the planners use into "
        "numba's on-disk cache (beside the sources), so that the first `carga serve` does not "
        "compile them. Safe to run again: cached kernels are only loaded.",
    )
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Warm the planners up in a worker process while the navigation loop's kernels compile
    here (the two sets share few kernels, so the two cores work side by side), then load the
    built-in maps (a MobileSim map's lines are rasterized by a kernel of their own)."""
    t0 = time.perf_counter()
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=spawn) as pool:
        planners = pool.submit(warm_up_planners)
        log.info("compiling the navigation loop's kernels (the planners' in a worker)")
        warm_up_navigation(P3DX, NavigatorConfig(), WARM_UP_CYCLE_S)
        with tempfile.TemporaryDirectory() as uploads:  # the map store's rasterizers
            store = MapStore(Path(uploads))
            for entry in store.entries():
                store.grid(entry.id)
        log.info("navigation and maps ready after %.1f s; waiting for the planners",
                 time.perf_counter() - t0)  # fmt: skip
        planners.result()
    log.info("every kernel compiled or loaded in %.1f s", time.perf_counter() - t0)
    return 0
