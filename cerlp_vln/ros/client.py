"""A small rclpy client for tests, benchmarks and scripts: publish, record what arrives, wait
for a condition (discovery included) instead of sleeping, and start ``cerlp-vln`` processes
with this environment (the ROS wheels' ``LD_LIBRARY_PATH`` kept).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


class GraphClient:
    """An rclpy node of its own: ``pub(topic, msg)``, ``received[topic]`` lists, ``wait_for(pred)``."""

    _count = 0

    def __init__(self, subscriptions: dict[str, type], publishers: dict[str, type]):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, qos_profile_sensor_data

        if not rclpy.ok():
            rclpy.init()
        GraphClient._count += 1
        self.node = rclpy.create_node(f"cerlp_client_{os.getpid()}_{GraphClient._count}")
        self.received: dict[str, list] = {t: [] for t in subscriptions}
        self.times: dict[str, list[float]] = {t: [] for t in subscriptions}
        sensor = {"virtual_scan", "odom", "scan"}
        for topic, tp in subscriptions.items():
            qos = qos_profile_sensor_data if topic in sensor else QoSProfile(depth=50)
            self.node.create_subscription(tp, topic, lambda m, t=topic: self._got(t, m), qos)
        self.pubs = {}
        for topic, tp in publishers.items():
            qos = qos_profile_sensor_data if ("image" in topic or topic in sensor) else QoSProfile(depth=10)
            self.pubs[topic] = self.node.create_publisher(tp, topic, qos)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def _got(self, topic, msg):
        self.received[topic].append(msg)
        self.times[topic].append(time.monotonic())

    def pub(self, topic: str, msg) -> None:
        self.pubs[topic].publish(msg)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=min(0.05, max(0.0, end - time.monotonic())))

    def wait_for(self, predicate, timeout_s: float, every=None, period_s: float = 0.1) -> bool:
        """Spin until ``predicate()``; call ``every()`` each ``period_s`` (keep publishing inputs)."""
        end = time.monotonic() + timeout_s
        next_call = 0.0
        while time.monotonic() < end:
            if every is not None and time.monotonic() >= next_call:
                every()
                next_call = time.monotonic() + period_s
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return predicate()

    def wait_matched(self, topic: str, timeout_s: float = 30.0) -> bool:
        """Discovery: wait until the publisher on ``topic`` sees a subscriber (no blind sleep)."""
        pub = self.pubs[topic]
        return self.wait_for(lambda: pub.get_subscription_count() > 0, timeout_s)

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown()


def start_cli(*args: str, log: Path) -> subprocess.Popen:
    """``python -m cerlp_vln ARGS`` in this environment (LD_LIBRARY_PATH of the ROS wheels kept)."""
    with open(log, "w") as fh:  # the child keeps its own handle
        return subprocess.Popen([sys.executable, "-m", "cerlp_vln", *args], cwd=REPO, env=dict(os.environ),
                                stdout=fh, stderr=subprocess.STDOUT)


def stop_process(proc: subprocess.Popen, timeout_s: float = 15.0) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode
