# DCLP training, v2 with the run-time path as the goal: configs/train/dclp_v2.yaml (the pose-field
# teacher), but in every episode the student's goal is the point 1-3 m along the A* path of the scans
# it has been given (goal_mode scan_path, train/dwa_teacher.py's planners), which is what
# `--planner dclp-path` gives it at run time; v2 saw the true shortest path's point in half the
# episodes. Only what differs from dclp_v2.yaml is written here.
base: dclp_v2
imitation:
  goal_mode: scan_path
