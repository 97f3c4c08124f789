# WHEELTEC C100 USB camera, wide-angle, at 640x480 (plausible values: three of them form a
# 360 deg ring on DMR1-DMR5, so each sees a little more than 120 deg horizontally).
# Format: the camera_info YAML written by ROS camera_calibration; replace with your own.
image_width: 640
image_height: 480
camera_name: wheeltec_c100
camera_matrix:
  rows: 3
  cols: 3
  data: [166.5, 0.0, 319.5, 0.0, 166.5, 239.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0, 0.0, 0.0, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [166.5, 0.0, 319.5, 0.0, 0.0, 166.5, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0]
