"""While a console runs, its threads get the GIL back quickly and the start-up heap stays out
of garbage collection; both are undone when it stops."""

from __future__ import annotations

import gc
import sys
from pathlib import Path

from server.app import GIL_SWITCH_INTERVAL_S, create_app
from server.settings import Settings


async def test_a_running_console_shortens_the_gil_switch_and_freezes_its_heap(
    tmp_path: Path,
) -> None:
    before_s = sys.getswitchinterval()
    assert before_s > GIL_SWITCH_INTERVAL_S  # Python's default, 5 ms
    app = create_app(Settings(data_dir=tmp_path, scene=False, planning="thread"))
    async with app.router.lifespan_context(app):
        assert sys.getswitchinterval() == GIL_SWITCH_INTERVAL_S
        assert gc.get_freeze_count() > 100_000  # numba, scipy, the app: about 200,000
    assert sys.getswitchinterval() == before_s
    assert gc.get_freeze_count() == 0
