"""The one algorithm catalogue: names, defaults, parameter descriptions, bounds, capabilities."""

from __future__ import annotations

import typing

import numpy as np
import pytest

from core.catalogue import (
    CONTROLLERS,
    DEFAULT_CONTROLLER,
    DEFAULT_PLANNER,
    PLANNERS,
    ControllerName,
    PlannerName,
    controller_names,
    planner_names,
)
from core.errors import InvalidOption, InvalidParameter
from core.maps.grid import OccupancyGrid
from core.params import param_specs, parse_params
from core.planning import MAX_GRID_CELLS, plan
from core.planning.params import (
    MAX_HYBRID_EXPANSIONS,
    MAX_RRT_ITERATIONS,
    MAX_RRTSTAR_ITERATIONS,
    MAX_TIME_LIMIT_S,
)
from core.sim.plant import PlantOptions

OPEN = OccupancyGrid.from_array(np.zeros((40, 40), dtype=bool), 0.1)
START, GOAL = (0.5, 0.5), (3.5, 3.5)


def test_the_defaults_are_registered_and_the_literals_are_the_registries() -> None:
    assert DEFAULT_PLANNER in PLANNERS and DEFAULT_CONTROLLER in CONTROLLERS
    assert typing.get_args(PlannerName) == planner_names() == tuple(PLANNERS)
    assert typing.get_args(ControllerName) == controller_names() == tuple(CONTROLLERS)


def test_every_parameter_of_every_algorithm_has_help_and_a_default_inside_its_bounds() -> None:
    for spec in [*PLANNERS.values(), *CONTROLLERS.values()]:
        assert spec.summary, spec.name
        for p in spec.param_specs:
            assert p.help, (spec.name, p.name)
            if p.default is None or p.kind not in ("number", "integer"):
                continue
            assert isinstance(p.default, (int, float))
            if p.minimum is not None:
                assert p.default > p.minimum if p.exclusive_minimum else p.default >= p.minimum
            if p.maximum is not None:
                assert p.default < p.maximum if p.exclusive_maximum else p.default <= p.maximum


def test_units_come_with_the_descriptions() -> None:
    hybrid = {p.name: p for p in PLANNERS["hybrid_astar"].param_specs}
    assert hybrid["turning_radius_m"].unit == "m" and hybrid["time_limit_s"].unit == "s"
    assert hybrid["time_limit_s"].maximum == MAX_TIME_LIMIT_S
    assert hybrid["time_limit_s"].exclusive_minimum and hybrid["time_limit_s"].nullable
    kanayama = {p.name: p for p in CONTROLLERS["kanayama"].param_specs}
    assert kanayama["ky_pm2"].unit == "1/m²" and kanayama["ky_pm2"].minimum == 0


@pytest.mark.parametrize(
    ("planner", "option", "limit"),
    [
        ("rrt", "iterations", MAX_RRT_ITERATIONS),
        ("rrtstar", "iterations", MAX_RRTSTAR_ITERATIONS),
        ("hybrid_astar", "iterations", MAX_HYBRID_EXPANSIONS),
        ("astar", "time_limit_s", MAX_TIME_LIMIT_S),
    ],
)
def test_an_option_over_its_bound_is_refused_naming_the_limit(
    planner: str, option: str, limit: float
) -> None:
    over = limit * 1500 if option == "iterations" else limit + 1
    with pytest.raises(InvalidOption, match=rf"{option} must be .*≤ {int(limit)}.*its limit"):
        plan(OPEN, START, GOAL, planner, **{option: over})
    # the bound itself is allowed (an anytime planner's search is cut by its time limit: using
    # every one of RRT*'s 100,000 iterations would take half a minute and show nothing more)
    cut = {"time_limit_s": 1.0} if option == "iterations" else {}
    plan(OPEN, START, GOAL, planner, seed=1, **{option: limit}, **cut)


def test_the_rest_example_of_the_issue_is_refused_before_any_work() -> None:
    with pytest.raises(InvalidOption, match="planner 'rrt': parameter iterations") as err:
        plan(OPEN, START, GOAL, "rrt", iterations=300_000_000)
    assert "200000" in str(err.value) and "300000000" in str(err.value)


def test_a_map_over_the_cell_limit_is_refused_with_how_to_shrink_it() -> None:
    huge = OccupancyGrid.from_array(np.zeros((1, MAX_GRID_CELLS + 1), dtype=bool), 0.1)
    with pytest.raises(InvalidOption, match=r"limited to MAX_GRID_CELLS = 25000000.*coarser"):
        plan(huge, (0.05, 0.05), (1.0, 0.05), "astar")


def test_an_rrt_edge_shorter_than_a_cell_is_refused() -> None:
    coarse = OccupancyGrid.from_array(np.zeros((10, 10), dtype=bool), 0.5)
    with pytest.raises(InvalidOption, match="below the map's resolution 0.5 m"):
        plan(coarse, (0.25, 0.25), (4.75, 4.75), "rrt", max_connection_m=0.1)


def test_capabilities_say_what_the_names_used_to() -> None:
    hybrid, astar, rrt = PLANNERS["hybrid_astar"], PLANNERS["astar"], PLANNERS["rrt"]
    assert hybrid.capabilities.returns_curves and hybrid.capabilities.supports_reverse
    assert hybrid.capabilities.may_fall_back_to == "astar"
    assert hybrid.capabilities.may_fall_back_to in PLANNERS
    assert not astar.capabilities.returns_curves and astar.capabilities.may_fall_back_to is None
    assert rrt.capabilities.supports_dubins and not rrt.capabilities.returns_curves
    assert rrt.capabilities.curved(rrt.options({"steering": "dubins"}))
    assert not rrt.capabilities.curved(rrt.options({}))
    # what plan() says about the result agrees with the flag
    assert plan(OPEN, START, (3.5, 3.5, 0.0), "hybrid_astar").curved
    assert not plan(OPEN, START, GOAL, "astar").curved


def test_cli_and_gui_strings_are_coerced_once() -> None:
    opts = PLANNERS["rrt"].options({"iterations": "5000", "goal_bias": "0.1", "seed": "3"})
    assert (opts.iterations, opts.goal_bias, opts.seed) == (5000, 0.1, 3)
    pid = CONTROLLERS["pid"].params
    p = parse_params(pid, {"kp": "1.5", "anti_windup": "false", "mapping": "thesis"})
    assert (p.kp, p.anti_windup, p.mapping) == (1.5, False, "thesis")
    with pytest.raises(InvalidParameter, match="parameter kp must be a finite float"):
        parse_params(pid, {"kp": "nan"})
    with pytest.raises(InvalidParameter, match="parameter kp must be ≥ 0 1/s; got -0.5"):
        parse_params(pid, {"kp": -0.5})
    with pytest.raises(InvalidParameter, match="mapping must be one of sound, thesis"):
        parse_params(pid, {"mapping": "best"})


def test_plain_dataclasses_go_through_the_same_coercion() -> None:
    names = [p.name for p in param_specs(PlantOptions)]
    assert names[:2] == ["command_mode", "cycle_s"]
    assert parse_params(PlantOptions, {"wheel_lag_s": "0.3"}).wheel_lag_s == 0.3
    with pytest.raises(InvalidParameter, match="wheel_lag_s must be a number ≥ 0"):
        parse_params(PlantOptions, {"wheel_lag_s": "-1"})  # its own __post_init__ check
