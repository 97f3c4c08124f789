# DMR7 (Quadruped): Unitree Go2 with one WHEELTEC C100 on a mast
# Paper Table III: L_front 0.35, L_rear 0.35, W 0.30, camera z 0.60, x 0.00, v_max 0.6.
# The mast camera looks 0.2 rad (11 deg) down to see the ground ahead of the legs.
# The paper gives no body height; height here is a plausible top of the robot (h_max).
name: dmr7
description: "DMR7 (Quadruped): Unitree Go2 with one WHEELTEC C100 on a mast"
body: {l_front: 0.35, l_rear: 0.35, width: 0.30, height: 0.65}
# Real-world limits of the paper (w_max pi/4, a_v 1 m/s^2, a_w pi rad/s^2).
limits: {v_max: 0.6, w_max: 0.7854, a_v_max: 1.0, a_w_max: 3.1416}
cameras:
  - {name: front, camera_info: wheeltec_c100, mount: {x: 0.00, y: 0.0, z: 0.60, roll: 0.0, pitch: 0.2, yaw: 0.0}}
scan: {bins: 360, fov_deg: 360.0, range_min: 0.05, range_max: 10.0, h_min: 0.05}
