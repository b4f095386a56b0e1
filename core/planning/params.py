"""Each planner's own parameters: help text, units, defaults and the bounds of one request.

The upper bounds keep one request (REST ``/plan``, a mission, a job leg) from exhausting the
machine; they are ours, chosen against measured costs:

* RRT's loop allocates its node arrays up front (7 float64 / int64 per node, 12 with Dubins
  edges: at most 96 bytes) and per chunk scratch of the same length (24 bytes a node, 56 with
  Dubins edges); only the pages the tree reaches are touched. 200 000 RRT iterations reserve
  at most ~30 MB. RRT* keeps sampling up to 20× its iterations while no path exists, so
  100 000 iterations are at most 2 000 000 nodes: ~300 MB reserved with Dubins edges (a
  30 s run to an unreachable goal, 141 000 nodes, peaked at 198 MB resident).
* Hybrid A*'s compiled kernel makes about 10⁵ expansions per CPU second, analytic shots
  included (measured: 192 326 in 1.89 s CPU, reverse on, unweighted, the rectangles map at
  0.1 m, (2, 2, 0) to (18, 18, π/2); 8.2 s of wall time at load 8.5 on 2 cores), so
  200 000 expansions take a few seconds, inside its 30 s limit; the bound caps the memory of
  its queue, node arrays and hash table.
* Every planner stops at ``MAX_TIME_LIMIT_S`` of wall time at most (the sampling planners and
  Hybrid A* default to it; A* needs no limit on a map of at most
  :data:`core.maps.limits.MAX_GRID_CELLS` cells).

``None`` in a field means "the planner chooses" (scaled with the map, or its default).
"""

from __future__ import annotations

from typing import Literal

from pydantic.dataclasses import dataclass

from core.params import PARAMS_CONFIG, param

Steering = Literal["straight", "dubins"]

#: The longest wall-clock budget one plan may ask for (s).
MAX_TIME_LIMIT_S = 30.0
#: RRT samples one request may ask for (~18 MB of arrays, see the module docstring).
MAX_RRT_ITERATIONS = 200_000
#: RRT* samples one request may ask for (up to 20× as many drawn while no path exists).
MAX_RRTSTAR_ITERATIONS = 100_000
#: Hybrid A* expansions one request may ask for.
MAX_HYBRID_EXPANSIONS = 200_000
#: The largest turning radius (m): wider than any map this console plans on at its cell size.
MAX_TURNING_RADIUS_M = 100.0
#: The shortest RRT edge (m): the bucket grid of the near-neighbour search has one bucket per
#: edge length squared, so a tiny edge on a large map would allocate billions of buckets.
MIN_CONNECTION_M = 0.05


@dataclass(frozen=True, config=PARAMS_CONFIG)
class CommonPlanParams:
    """What every planner reads: the seed, the time budget, the inflation, smoothing."""

    seed: int | None = param(None, "RNG seed of the sampling planners (none = fresh)", ge=0)
    time_limit_s: float | None = param(
        None,
        "wall-clock budget (none = the planner's default: 30 s, A* unlimited)",
        unit="s",
        gt=0,
        le=MAX_TIME_LIMIT_S,
    )
    inflate_m: float = param(
        0.0, "grow obstacles by this radius first (robot radius + margin)", unit="m", ge=0
    )
    smooth: bool = param(False, "shortcut the path afterwards, in free cells (polylines only)")


@dataclass(frozen=True, config=PARAMS_CONFIG)
class AStarParams(CommonPlanParams):
    """Grid A*: how many directions a move may take."""

    connect: int = param(1, "connection distance: 1, 2 or 3 = 8, 16 or 32 directions", ge=1,
                         le=3)  # fmt: skip


@dataclass(frozen=True, config=PARAMS_CONFIG)
class RRTParams(CommonPlanParams):
    """RRT: edges, their length, the sample budget and the goal bias."""

    steering: Steering = param("straight", "edges: straight segments or Dubins curves")
    turning_radius_m: float = param(
        0.5, "minimum turning radius of Dubins edges", unit="m", gt=0, le=MAX_TURNING_RADIUS_M
    )
    max_connection_m: float | None = param(
        None, "longest edge (none = scaled with the map)", unit="m", ge=MIN_CONNECTION_M
    )
    iterations: int | None = param(
        None, "samples (none = scaled with the map)", ge=1, le=MAX_RRT_ITERATIONS
    )
    goal_bias: float = param(0.05, "probability of sampling the goal", ge=0, lt=1)


@dataclass(frozen=True, config=PARAMS_CONFIG)
class RRTStarParams(RRTParams):
    """RRT*: RRT's parameters with a smaller sample budget (it samples on after a path)."""

    iterations: int | None = param(
        None, "samples after the first path (none = scaled with the map)", ge=1,
        le=MAX_RRTSTAR_ITERATIONS,
    )  # fmt: skip


@dataclass(frozen=True, config=PARAMS_CONFIG)
class HybridAStarParams(CommonPlanParams):
    """Hybrid A*: the car's turning radius, reversing, the costs and the search budget."""

    turning_radius_m: float = param(
        0.5, "minimum turning radius of the arcs", unit="m", gt=0, le=MAX_TURNING_RADIUS_M
    )
    reverse: bool = param(False, "may drive backwards (Reeds-Shepp shots)")
    reverse_penalty: float = param(2.0, "cost factor on reverse driving", ge=1)
    switch_penalty_m: float = param(1.0, "cost added at each change of direction", unit="m", ge=0)
    steer_penalty: float = param(0.05, "extra cost factor on turning arcs", ge=0)
    heading_bins: int = param(72, "heading cells per turn", ge=8, le=720)
    heuristic_weight: float = param(
        1.5, "weight on the heuristic (1 = plain A* order; more = faster, longer paths)", ge=1
    )
    iterations: int | None = param(
        None, "expansions (none = 8 per free cell)", ge=1, le=MAX_HYBRID_EXPANSIONS
    )


#: The parameter classes a planner may take.
PlanParams = AStarParams | RRTParams | HybridAStarParams | CommonPlanParams
