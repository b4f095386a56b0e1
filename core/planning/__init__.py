"""Path planners on occupancy grids: A*, RRT, RRT*, Hybrid A*, and their post-processing."""

from core.planning.base import (
    PLANNERS,
    Planner,
    PlanOptions,
    PlanResult,
    plan,
)

__all__ = ["PLANNERS", "PlanOptions", "PlanResult", "Planner", "plan"]
