"""A mission on its map: walls, the obstacles the map lacks, the plans, the path, sonar hits."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.maps.grid import OccupancyGrid
from core.maps.world import World
from core.scenarios.mission import MissionResult


def plot_mission(
    grid: OccupancyGrid, world: World | None, result: MissionResult, path: Path, title: str
) -> None:
    """Write a PNG of the mission."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x0, y0 = grid.origin_xy
    extent = (x0, x0 + grid.width_m, y0, y0 + grid.height_m)
    shade = 0.8 * grid.occupied().astype(float)
    if world is not None and world.obstacles:
        unmapped = world.rasterise(grid).occupied() & ~grid.occupied()
        shade = np.maximum(shade, 0.4 * unmapped)
    aspect = grid.height_m / max(grid.width_m, 1e-9)
    fig, ax = plt.subplots(figsize=(8, min(12.0, 8 * aspect + 0.8)))
    ax.imshow(shade, origin="lower", extent=extent, cmap="Greys", vmin=0, vmax=1)
    if len(result.sonar_hits):
        hits = result.sonar_hits
        ax.plot(hits[:, 0], hits[:, 1], ".", ms=1.2, color="tab:orange", alpha=0.5,
                label="sonar echoes")  # fmt: skip
    for k, plan in enumerate(result.plans):
        first = k == 0
        ax.plot(plan[:, 0], plan[:, 1], "--" if first else ":", lw=1.2 if first else 0.9,
                color="tab:blue" if first else "tab:purple",
                label="first plan" if first else ("replans" if k == 1 else None))  # fmt: skip
    tp = result.true_path
    ax.plot(tp[:, 0], tp[:, 1], "-", color="tab:red", lw=1.6, label="travelled (true)")
    ax.plot(tp[0, 0], tp[0, 1], "go", ms=6)
    ax.plot(tp[-1, 0], tp[-1, 1], "rx" if not result.reached else "b*", ms=8)
    status = "reached" if result.reached else f"failed: {result.reason[:60]}"
    ax.set(xlabel="x (m)", ylabel="y (m)",
           title=f"{title}\n{status}; {result.time_s:.1f} s, {result.replans} replans, "
                 f"{result.collisions} collisions")  # fmt: skip
    ax.set_aspect("equal")
    ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
