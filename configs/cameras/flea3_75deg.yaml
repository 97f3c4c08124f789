# FLIR Flea3 as in the paper's Jackal simulation: the camera scan covers the front 75 deg.
# 320x240, fx = 160 / tan(37.5 deg).
image_width: 320
image_height: 240
camera_name: flea3_75deg
camera_matrix:
  rows: 3
  cols: 3
  data: [208.5, 0.0, 159.5, 0.0, 208.5, 119.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0, 0.0, 0.0, 0.0, 0.0]
