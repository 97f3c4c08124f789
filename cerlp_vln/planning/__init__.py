"""Local planners: the ``LocalPlanner`` interface, DWA, the learned DCLP policy."""

from cerlp_vln.planning.base import LocalPlanner, PlannerInput, list_planners, make_planner, register_planner

__all__ = ["LocalPlanner", "PlannerInput", "list_planners", "make_planner", "register_planner"]
