"""The thesis' three tracking panels (Fig. 63-65): path in XY, wheel speeds, error vs t."""

from __future__ import annotations

from pathlib import Path

from core.scenarios.tracking import TrackingRun


def plot_run(run: TrackingRun, path: str | Path, title: str) -> None:
    """Write a PNG with reference vs travelled path, wheel speeds and position error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_xy, ax_w, ax_e) = plt.subplots(1, 3, figsize=(15, 4.6))
    ax_xy.plot(run.ref[:, 0], run.ref[:, 1], "k--", lw=1.2, label="reference")
    ax_xy.plot(run.odom[:, 0], run.odom[:, 1], "tab:blue", lw=1.2, label="odometry")
    ax_xy.plot(run.true[:, 0], run.true[:, 1], "tab:orange", lw=0.8, alpha=0.7, label="true")
    ax_xy.set(xlabel="x (m)", ylabel="y (m)", title="path")
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.legend(loc="best", fontsize=8)
    ax_w.plot(run.t_s, run.wheels[:, 0], label="left")
    ax_w.plot(run.t_s, run.wheels[:, 1], label="right")
    ax_w.set(xlabel="t (s)", ylabel="wheel speed (m/s)", title="wheel speeds")
    ax_w.legend(loc="best", fontsize=8)
    ax_e.plot(run.t_s, run.error_m, "tab:red")
    ax_e.axvline(run.duration_s, color="grey", lw=0.8, ls=":")
    ax_e.set(xlabel="t (s)", ylabel="error (m)", title="position error (odometric)")
    for ax in (ax_xy, ax_w, ax_e):
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
