"""Record a process's own topics to a rosbag2 folder (MCAP), with ``rosbags`` (no ros2 bag here).

Messages are serialised by rclpy (CDR, what ``ros2 bag record`` stores) and written with the
Jazzy message definitions of ``rosbags``' type store, so ``ros2 bag play``, ``rosbags`` and
``cerlp-vln replay BAG_DIR`` read the folder back.
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

from cerlp_vln.errors import InputError


def msgtype_name(msg: Any) -> str:
    """``sensor_msgs/msg/Image`` of an rclpy message instance."""
    cls = type(msg)
    return f"{cls.__module__.split('.')[0]}/msg/{cls.__name__}"


class BagRecorder:
    """One rosbag2 folder; ``write(topic, msg, stamp_ns)`` from any callback (thread-safe)."""

    def __init__(self, path: str | Path):
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore

        self.path = Path(path)
        if self.path.exists():
            raise InputError(f"{self.path}: exists; a rosbag2 folder is written fresh (choose another --bag)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._connections: dict[str, Any] = {}
        self._lock = threading.Lock()
        self.count = 0

    def write(self, topic: str, msg: Any, stamp_ns: int) -> None:
        from rclpy.serialization import serialize_message

        raw = serialize_message(msg)
        with self._lock:
            if self._writer is None:
                return
            conn = self._connections.get(topic)
            if conn is None:
                conn = self._connections[topic] = self._writer.add_connection(
                    topic if topic.startswith("/") else "/" + topic, msgtype_name(msg), typestore=self._typestore)
            self._writer.write(conn, int(stamp_ns), raw)
            self.count += 1

    def close(self) -> None:
        with self._lock:
            if self._writer is not None:
                self._writer.close()
                self._writer = None
