"""ROS 2 Jazzy: the node (``node.py``), the simulator bridge (``sim_bridge.py``), rosbag2 replay.

Only ``node.py``, ``sim_bridge.py`` and ``spin.py`` import rclpy; ``convert``, ``params``,
``topics`` (the input topics, one table for the node and the bag replay) and ``pipeline`` are
plain Python (the bag replay and the tests use them without a ROS graph).
"""


def rclpy_missing(exc: ImportError):
    """The CerlpError for a command that needs rclpy where it does not import."""
    from cerlp_vln.errors import CerlpError

    return CerlpError(f"rclpy is not importable ({exc}): install the ROS extra (pip install 'cerlp-vln[ros]') "
                      "or source /opt/ros/jazzy/setup.bash")
