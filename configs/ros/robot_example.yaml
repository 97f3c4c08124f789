# Parameters of `cerlp-vln ros --params-file configs/ros/robot_example.yaml` (ROS 2 params-file format).
# Names are the fields of cerlp_vln/ros/params.py:NodeConfig; "{camera}" is each camera's name in the
# robot config. Topic names are relative: a namespace (--ros-args -r __ns:=/robot) or remaps apply.
cerlp_vln:
  ros__parameters:
    robot: dmr1                       # configs/robots/NAME.yaml or a path to your own
    planner: dwa                      # dclp once its trained weights ship; dwa works now
    depth: depth-anything-v2-small    # ground-truth for an RGB-D camera's metric depth topic
    calibration: ["front=cal_front.yaml", "left=cal_left.yaml", "right=cal_right.yaml"]  # `cerlp-vln calibrate --out`
    scorer: auto                      # CLIP if its weights load (clip_weights), else point-to-point only
    clip_weights: ""
    rate_hz: 10.0
    stale_timeout_s: 0.5
    twist_stamped: false
    compressed: false                 # true: subscribe to image_topic + "/compressed"
    image_topic: "{camera}/image_raw"
    camera_info_topic: "{camera}/camera_info"
    odom_topic: odom
    cmd_vel_topic: cmd_vel
    base_frame: base_link
