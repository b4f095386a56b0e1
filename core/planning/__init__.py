"""Path planners on occupancy grids: A*, RRT, RRT*, Hybrid A*, and their post-processing."""

from core.planning.base import Planner, PlannerCapabilities, PlannerSpec, PlanResult
from core.planning.registry import MAX_GRID_CELLS, PLANNERS, plan, planner_spec

__all__ = [
    "MAX_GRID_CELLS",
    "PLANNERS",
    "PlanResult",
    "Planner",
    "PlannerCapabilities",
    "PlannerSpec",
    "plan",
    "planner_spec",
]
