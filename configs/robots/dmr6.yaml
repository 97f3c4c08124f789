# DMR6 (Low camera): TurtleBot 2 with one Orbbec Femto Bolt (RGB only), narrow field of view
# Paper Table III: L_front 0.20, L_rear 0.20, W 0.40, camera z 0.20, x 0.15, v_max 0.5.
# The paper gives no body height; height here is a plausible top of the robot (h_max).
name: dmr6
description: "DMR6 (Low camera): TurtleBot 2 with one Orbbec Femto Bolt (RGB only), narrow field of view"
body: {l_front: 0.20, l_rear: 0.20, width: 0.40, height: 0.45}
# Real-world limits of the paper (w_max pi/4, a_v 1 m/s^2, a_w pi rad/s^2).
limits: {v_max: 0.5, w_max: 0.7854, a_v_max: 1.0, a_w_max: 3.1416}
cameras:
  - {name: front, camera_info: orbbec_femto_bolt_rgb, mount: {x: 0.15, y: 0.0, z: 0.20, roll: 0.0, pitch: 0.0, yaw: 0.0}}
scan: {bins: 360, fov_deg: 360.0, range_min: 0.05, range_max: 10.0, h_min: 0.05}
