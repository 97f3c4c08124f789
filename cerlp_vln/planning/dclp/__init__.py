"""The DCLP learned local planner (PointNet + SAC actor); imports torch only in its modules."""
