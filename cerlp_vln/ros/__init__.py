"""ROS 2 Jazzy: the node (``node.py``), the simulator bridge (``sim_bridge.py``), rosbag2 replay.

Only ``node.py``, ``sim_bridge.py`` and ``spin.py`` import rclpy; ``convert``, ``params`` and
``pipeline`` are plain Python (the bag replay and the tests use them without a ROS graph).
"""
