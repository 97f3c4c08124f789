"""ROS test plumbing: loopback-only discovery on a domain of this run, a test node that
publishes and records topics, and node processes started with the same environment.

Skips (not fails) when rclpy cannot be imported; CI installs the ROS extra, so they run there.
"""

from __future__ import annotations

import os
import tempfile

import pytest

from cerlp_vln.ros.client import GraphClient, start_cli, stop_process  # noqa: F401 (used by the tests)

# Before rclpy.init (here and in every child): loopback only, a domain of this run, logs in tmp.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(os.getpid() % 100 + 1)
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="cerlp-roslog-"))


def _rclpy_or_skip():
    try:
        import rclpy  # noqa: F401
        from sensor_msgs.msg import Image  # noqa: F401
    except ImportError as exc:
        pytest.skip(f"rclpy not importable ({exc}); install the ROS extra")


@pytest.fixture(scope="module")
def ros_env():
    _rclpy_or_skip()
    return os.environ
