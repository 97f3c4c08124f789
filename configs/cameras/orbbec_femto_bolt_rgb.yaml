# Orbbec Femto Bolt colour camera, 1280x720 scaled to 640x360 (80 deg horizontal FOV; plausible values).
# DMR6 uses only this RGB stream (the paper's narrow-FOV robot).
image_width: 640
image_height: 360
camera_name: orbbec_femto_bolt_rgb
camera_matrix:
  rows: 3
  cols: 3
  data: [381.3, 0.0, 319.5, 0.0, 381.3, 179.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0, 0.0, 0.0, 0.0, 0.0]
