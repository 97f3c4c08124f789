"""Velocity smoother (Nav2's, closed loop on odometry): the robot's acceleration limits from the
measured velocity, the velocity limits, and a deadband.

Nav2's ``velocity_timeout`` (zero when commands stop coming) is not repeated here: on a robot
the node's watchdog (``stale_timeout_s``, ``ros/pipeline.LatestInputs``) already publishes zero
when an input is missing or stale, and when a tick raises; that is the one mechanism.
"""

from __future__ import annotations

import numpy as np

from cerlp_vln.embodiment import Limits
from cerlp_vln.planning.command import limit_command
from cerlp_vln.planning.safety.config import VelocitySmoother


def smooth(cmd: tuple[float, float], velocity: tuple[float, float], limits: Limits, dt_s: float,
           cfg: VelocitySmoother) -> tuple[float, float]:
    lim = np.array([limits.v_max, limits.w_max, limits.a_v_max, limits.a_w_max])
    v, w = limit_command(np.asarray(cmd, float), np.asarray(velocity, float), lim, dt_s)
    dv, dw = cfg.deadband_velocity
    return (0.0 if abs(v) < dv else float(v)), (0.0 if abs(w) < dw else float(w))
