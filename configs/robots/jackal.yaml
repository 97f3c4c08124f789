# Simulated Clearpath Jackal of the paper's BARN experiments (Sec. V-A): L_front = L_rear = 0.21,
# W = 0.5, w_max pi/2, a_v 3 m/s^2, a_w 3 rad/s^2; v_max 0.5 (eval overrides it, e.g. 1.0).
# Front camera: 75 deg (Flea3); lidar: 360 deg (the DRL-DCLP row of Table II).
name: jackal
description: "Simulated Clearpath Jackal (BARN)"
body: {l_front: 0.21, l_rear: 0.21, width: 0.5, height: 0.40}
limits: {v_max: 0.5, w_max: 1.5708, a_v_max: 3.0, a_w_max: 3.0}
cameras:
  - {name: front, camera_info: flea3_75deg, mount: {x: 0.12, y: 0.0, z: 0.35, roll: 0.0, pitch: 0.0, yaw: 0.0}}
lidar: {beams: 360, fov_deg: 360.0, range_min: 0.1, range_max: 30.0, mount: {x: 0.0, y: 0.0, z: 0.3, yaw: 0.0}}
scan: {bins: 360, fov_deg: 360.0, range_min: 0.05, range_max: 10.0, h_min: 0.05}
