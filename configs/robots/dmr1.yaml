# DMR1 (Base): TurtleBot 2 (Kobuki) with three cameras
# Paper Table III: L_front 0.20, L_rear 0.20, W 0.40, camera z 0.42, x 0.03, v_max 0.5.
# The paper gives no body height; height here is a plausible top of the robot (h_max).
name: dmr1
description: "DMR1 (Base): TurtleBot 2 (Kobuki) with three cameras"
body: {l_front: 0.20, l_rear: 0.20, width: 0.40, height: 0.45}
# Real-world limits of the paper (w_max pi/4, a_v 1 m/s^2, a_w pi rad/s^2).
limits: {v_max: 0.5, w_max: 0.7854, a_v_max: 1.0, a_w_max: 3.1416}
cameras:
  # three WHEELTEC C100 at 120 deg steps form a 360 deg field of view
  - {name: front, camera_info: wheeltec_c100, mount: {x: 0.03, y: 0.0, z: 0.42, roll: 0.0, pitch: 0.0, yaw: 0.0}}
  - {name: left, camera_info: wheeltec_c100, mount: {x: 0.03, y: 0.0, z: 0.42, roll: 0.0, pitch: 0.0, yaw: 2.0944}}
  - {name: right, camera_info: wheeltec_c100, mount: {x: 0.03, y: 0.0, z: 0.42, roll: 0.0, pitch: 0.0, yaw: -2.0944}}
scan: {bins: 360, fov_deg: 360.0, range_min: 0.05, range_max: 10.0, h_min: 0.05}
