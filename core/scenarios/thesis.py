"""The thesis' nine tracking tests (digest §8) and its measured errors, run on the simulator.

The thesis reports one error per test and controller, read off its MobileSim runs; for the
rose it gives a range. Those values are kept here beside the tests so every report can
print ours next to theirs.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from core.control.registry import make_controller
from core.robot import P3DX, RobotModel
from core.scenarios.tracking import TrackingRun, run_tracking
from core.sim.plant import DiffDrivePlant, PlantOptions
from core.trajectory import Reference, make_shape


@dataclass(frozen=True)
class ThesisTest:
    """One of the thesis' tests and its reported errors.

    Args:
        name: the test's name (``circle-R1-T40``).
        shape: ``line``, ``circle``, ``snail`` or ``rose``.
        duration_s: T.
        radius_m: R of the formula shapes.
        to_xy: end point of a line.
        pid_error_m: the thesis' PID error (lo, hi).
        pid2dof_error_m: the thesis' 2-DOF PID error (lo, hi).
    """

    name: str
    shape: str
    duration_s: float
    radius_m: float = 1.0
    to_xy: tuple[float, float] = (3.0, 0.0)
    pid_error_m: tuple[float, float] | None = None
    pid2dof_error_m: tuple[float, float] | None = None

    def reference(self) -> Reference:
        """The test's reference trajectory."""
        return make_shape(self.shape, self.duration_s, self.radius_m, self.to_xy)

    def thesis_error_m(self, controller: str) -> tuple[float, float] | None:
        """The thesis' value for ``controller`` (``pid`` or ``pid2dof``), else None."""
        return {"pid": self.pid_error_m, "pid2dof": self.pid2dof_error_m}.get(controller)


def _one(value: float) -> tuple[float, float]:
    return (value, value)


#: Digest §8 (thesis tables of ch. 5; MobileSim runs).
THESIS_TESTS: tuple[ThesisTest, ...] = (
    ThesisTest("line-3-0-T30", "line", 30, to_xy=(3, 0), pid_error_m=_one(0.01),
               pid2dof_error_m=_one(0.001)),
    ThesisTest("line-3-2-T30", "line", 30, to_xy=(3, 2), pid_error_m=_one(0.011),
               pid2dof_error_m=_one(0.004)),
    ThesisTest("line-3-m2-T30", "line", 30, to_xy=(3, -2), pid_error_m=_one(0.02),
               pid2dof_error_m=_one(0.004)),
    ThesisTest("circle-R1-T40", "circle", 40, pid_error_m=_one(0.045),
               pid2dof_error_m=_one(0.023)),
    ThesisTest("circle-R1-T60", "circle", 60, pid_error_m=_one(0.020),
               pid2dof_error_m=_one(0.010)),
    ThesisTest("snail-R1-T40", "snail", 40, pid_error_m=_one(0.102),
               pid2dof_error_m=_one(0.064)),
    ThesisTest("snail-R1-T60", "snail", 60, pid_error_m=_one(0.049),
               pid2dof_error_m=_one(0.027)),
    ThesisTest("rose-R1-T40", "rose", 40, pid_error_m=(0.168, 0.223),
               pid2dof_error_m=(0.152, 0.205)),
    ThesisTest("rose-R1-T60", "rose", 60, pid_error_m=(0.076, 0.092),
               pid2dof_error_m=(0.057, 0.078)),
)  # fmt: skip

TESTS_BY_NAME: dict[str, ThesisTest] = {t.name: t for t in THESIS_TESTS}


def run_test(
    test: ThesisTest,
    controller: str,
    options: PlantOptions | None = None,
    params: Mapping[str, object] | None = None,
    model: RobotModel = P3DX,
) -> TrackingRun:
    """Run one test with a registered controller on a fresh plant."""
    plant = DiffDrivePlant(model, options or PlantOptions())
    ctl = make_controller(controller, model, plant.options.cycle_s, params)
    return run_tracking(test.reference(), ctl, plant)


def result_row(test: ThesisTest, controller: str, run: TrackingRun) -> dict[str, Any]:
    """The experiment's JSON row for one run."""
    m = run.metrics()
    thesis = test.thesis_error_m(controller)
    return {
        "test": test.name,
        "shape": test.shape,
        "duration_s": test.duration_s,
        "controller": controller,
        "max_error_m": m.max_error_m,
        "steady_max_error_m": m.steady_max_error_m,
        "rms_error_m": m.rms_error_m,
        "final_error_m": m.final_error_m,
        "max_wheel_speed_mps": m.max_wheel_speed_mps,
        "thesis_error_m": list(thesis) if thesis else None,
    }


def plant_description(options: PlantOptions, model: RobotModel = P3DX) -> dict[str, Any]:
    """The plant options and robot model a report was made with."""
    return {"model": model.name, "track_m": model.track_m, **dataclasses.asdict(options)}
