"""Local planners: the ``LocalPlanner`` interface, DWA, the learned DCLP policy."""

from cerlp_vln.planning.base import LocalPlanner, PlannerInput, list_planners, make_planner, register_planner

# Lazy: the factories are imported on first use (dclp pulls in torch).
register_planner("dclp", "cerlp_vln.planning.dclp.policy:make_dclp")
register_planner("dclp-path", "cerlp_vln.planning.dclp.policy:make_dclp_path")
register_planner("dwa", "cerlp_vln.planning.dwa.planner:make_dwa")

__all__ = ["LocalPlanner", "PlannerInput", "list_planners", "make_planner", "register_planner"]
