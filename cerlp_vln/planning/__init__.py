"""Local planners: the ``LocalPlanner`` interface, DWA, the learned DCLP policy."""

from cerlp_vln.planning.base import LocalPlanner, PlannerInput, list_planners, make_planner, register_planner

# Lazy: the module is imported on first make_planner("dwa").
register_planner("dwa", "cerlp_vln.planning.dwa.planner:make_dwa")

__all__ = ["LocalPlanner", "PlannerInput", "list_planners", "make_planner", "register_planner"]
