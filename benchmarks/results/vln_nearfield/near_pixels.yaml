# configs/vln/default.yaml of 77d9c53 (the default with stop.near_pixels_m, before explore.route_goals)
# The default VLN config: the one that measured best (README "Finding the target"). Today that is
# configs/vln/explore.yaml, copied here unchanged below this header (tests/vln/test_config.py holds them
# equal); the paper's rules literally are configs/vln/paper.yaml (--vln-config paper).
#
# Our extension of the paper's high-level planner (measured against configs/vln/paper.yaml, the paper's):
# an episode map (occupancy grid from the fused scans, frontiers, a value map of every camera's region
# scores); whenever the paper's rules see the target (S_max > s_turn on the front camera) the decision is
# the paper's, the stop rule is the paper's (the robot standing while it confirms a target in reach);
# otherwise the robot goes to the best reachable frontier along an A* path (cerlp_vln/vln/explore.py).
# Everything not set here as paper.yaml.
scorer: clip:ViT-B-32
policy: explore
rules: {center_margin: 0.05}   # ours (as look_around): the center wins near-ties (a target filling the view)
goal_clearance_m: 0.6          # ours: the rules' goals stop 0.6 m short of the first obstacle on their heading
stop:                          # ours (the paper: k 3, threshold 0.8, nothing else)
  hold_m: 0.8                  # stand while the stop rule confirms a target within 0.8 m (scan, center region)
  max_depth_m: 1.0             # a stop counts only with the scan's nearest return in the center region within 1 m
  depth_statistic: min
  depth_where: best_third      # ... read over the best-scoring third of the center region (its crop scored too)
  near_pixels_m: 1.0           # ... and only if the center region still scores over s_turn with its pixels beyond 1 m masked
rotate_to_goal_deg: 45.0       # ours: turn on the spot to a goal more than 45 deg off the heading (Nav2's rotation shim default)
explore:
  value_weight: 4.0            # frontier utility = value_weight * value - distance_weight * path_m
  distance_weight: 0.25
  min_goal_m: 0.6              # frontiers nearer than this (by path) count as visited
  lookahead_m: 1.0             # the local planner's goal: this far along the A* path, refreshed every tick
  side_cameras: true           # a side camera seeing the target above s_turn: head there
  recall_decisions: 4          # keep the last sighting's goal for 4 decisions in which nothing sees the target
  candidates: {min_value: 0.15}   # value-map surfaces of value >= 0.15 not seen from within 1 m compete with frontiers
  occupancy: {resolution_m: 0.05, size_m: 24.0}
  frontiers: {clearance_m: 0.15}   # A* paths and frontiers keep 0.15 m beyond half the body width off mapped obstacles
  blind_fill_m: 1.0              # bearings no camera's field holds now (a one-camera robot's sides, a field's near edge): the map's obstacles, to 1 m
