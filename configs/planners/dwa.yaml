# DWA baseline (cerlp_vln/planning/dwa). Starting point: the BARN Challenge's move_base DWA
# (shared/barn/README.md): sim_time 2.0 s, vx_samples 6, vtheta_samples 20,
# occdist 0.1 : pdist 0.75 : gdist 1.0, inflation 0.30 m, global path from the scans seen so far.
# Tuned on procedural worlds only (never on BARN); see the commit log for the tuning runs.
sim_time_s: 2.0
sim_dt_s: 0.1
v_samples: 6
w_samples: 20
window_s: 0.5
v_min_mps: 0.0
footprint_padding_m: 0.02
adaptive_padding: true
escape_v_mps: -0.2
critics:
  obstacle: {weight: 0.1, enabled: true, scale_m: 0.3}
  goal_dist: {weight: 1.0, enabled: true}
  path_dist: {weight: 0.75, enabled: true}
  heading: {weight: 0.0, enabled: false}
  speed: {weight: 0.0, enabled: false}
  twirl: {weight: 0.0, enabled: false}
global_path:
  enabled: true
  resolution_m: 0.05
  margin_m: 6.0
  inflation_m: 0.30
  cost_scale: 10.0
  lethal_cost: 50.0
  replan_period_s: 0.5
  lookahead_m: 1.0
  window_m: 2.5
