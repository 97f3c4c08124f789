# The simulated Jackal with a three-camera 360 deg ring (three WHEELTEC C100 at 120 deg steps)
# instead of the front camera: `eval barn --sensor camera --robot jackal_ring` is the paper's
# camera-only setup of DMR1-DMR5 on the BARN body.
name: jackal_ring
description: "Simulated Clearpath Jackal (BARN) with a three-camera 360 deg ring"
body: {l_front: 0.21, l_rear: 0.21, width: 0.5, height: 0.40}
limits: {v_max: 0.5, w_max: 1.5708, a_v_max: 3.0, a_w_max: 3.0}
cameras:
  - {name: front, camera_info: wheeltec_c100, mount: {x: 0.05, y: 0.0, z: 0.35, roll: 0.0, pitch: 0.0, yaw: 0.0}}
  - {name: left, camera_info: wheeltec_c100, mount: {x: 0.05, y: 0.0, z: 0.35, roll: 0.0, pitch: 0.0, yaw: 2.0944}}
  - {name: right, camera_info: wheeltec_c100, mount: {x: 0.05, y: 0.0, z: 0.35, roll: 0.0, pitch: 0.0, yaw: -2.0944}}
lidar: {beams: 360, fov_deg: 360.0, range_min: 0.1, range_max: 30.0, mount: {x: 0.0, y: 0.0, z: 0.3, yaw: 0.0}}
scan: {bins: 360, fov_deg: 360.0, range_min: 0.05, range_max: 10.0, h_min: 0.05}
