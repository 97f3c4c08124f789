"""Run one rclpy node until SIGINT / SIGTERM, then let it stop the robot before rclpy goes.

rclpy's own signal handler would shut the context down first, after which nothing can be
published; so it is disabled here and the node's ``stop()`` (a zero command) runs while the
context is still up.
"""

from __future__ import annotations

import signal
import threading
import time
from typing import Callable

import rclpy
from rclpy.executors import MultiThreadedExecutor, SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from cerlp_vln.errors import CerlpError


def spin_node(make_node: Callable[[], object], ros_args: list[str],
              ready: Callable[[object], None] | None = None, threads: int = 1) -> int:
    """Create the node with ``ros_args`` (``--ros-args ...``), spin it on ``threads`` threads (a
    node's callback groups run beside each other with more than one), stop it cleanly; exit code."""
    rclpy.init(args=["cerlp-vln", *ros_args], signal_handler_options=SignalHandlerOptions.NO)
    stop = threading.Event()
    previous = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    node = None
    try:
        try:
            node = make_node()
        except CerlpError:
            raise
        except Exception as exc:  # parameter errors of rclpy name the parameter
            raise CerlpError(f"{type(exc).__name__}: {exc}") from None
        if ready is not None:
            ready(node)
        executor = MultiThreadedExecutor(num_threads=threads) if threads > 1 else SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
        return 0
    finally:
        if node is not None:
            if hasattr(node, "stop"):
                node.stop()
                time.sleep(0.3)  # let the middleware hand the last messages over
            if hasattr(node, "close"):
                node.close()
            node.destroy_node()
        for s, h in previous.items():
            signal.signal(s, h)
        rclpy.try_shutdown()
