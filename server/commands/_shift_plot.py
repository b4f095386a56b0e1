"""Localization error against distance driven, one line per localizer (``bench shift --plot``)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from core.scenarios.shift import ShiftResult


def plot_localization_error(runs: Mapping[str, ShiftResult], path: Path, title: str) -> None:
    """Write a PNG: estimate-to-truth distance (m) over the true distance driven (m)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.2))
    for name, run in sorted(runs.items()):
        ep = run.episode
        reached = sum(leg.verdict.reached for leg in ep.legs)
        ax.plot(ep.distance_m, ep.localization_error_m, lw=1.0,
                label=f"{name} ({reached}/{len(ep.legs)} legs reached)")  # fmt: skip
    ax.axhline(0.15, color="grey", ls=":", lw=0.8, label="station tolerance 0.15 m")
    ax.set(xlabel="distance driven (m, true)", ylabel="localization error (m)",
           title=f"localization error vs distance driven\n{title}")  # fmt: skip
    ax.set_yscale("log")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
