"""numba kernel: roll out velocity samples under acceleration limits and check the footprint.

As ``base_local_planner``'s ``generateTrajectory`` does, each sample is a *target* velocity that
the rollout approaches at the acceleration limits, then holds, for ``sim_time``. Every step
checks the padded rectangle (not a circle) against every scan point (base frame).
"""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True)
def rollout(points, v0, w0, targets, a_v, a_w, dt, n_steps, lf, lr, hw, pad, traj, collide_step, min_clear):
    """Fill traj (S, K, 3) base-frame poses, collide_step (S,) (first colliding step or -1) and
    min_clear (S,) (smallest point-to-footprint distance along the rollout, m).

    points (P, 2) base frame; targets (S, 2) target (v, w); a_v, a_w acceleration limits.
    """
    for s in range(targets.shape[0]):
        x = 0.0
        y = 0.0
        th = 0.0
        v = v0
        w = w0
        collide_step[s] = -1
        best = np.inf
        for k in range(n_steps):
            v = v + min(max(targets[s, 0] - v, -a_v * dt), a_v * dt)
            w = w + min(max(targets[s, 1] - w, -a_w * dt), a_w * dt)
            if abs(w) < 1e-9:
                x += v * dt * math.cos(th)
                y += v * dt * math.sin(th)
            else:
                x += v / w * (math.sin(th + w * dt) - math.sin(th))
                y -= v / w * (math.cos(th + w * dt) - math.cos(th))
            th += w * dt
            traj[s, k, 0] = x
            traj[s, k, 1] = y
            traj[s, k, 2] = th
            c = math.cos(th)
            sn = math.sin(th)
            for p in range(points.shape[0]):
                px = points[p, 0] - x
                py = points[p, 1] - y
                qx = c * px + sn * py
                qy = -sn * px + c * py
                ex = max(-lr - qx, 0.0, qx - lf)
                ey = max(abs(qy) - hw, 0.0)
                d2 = ex * ex + ey * ey
                if d2 < best:
                    best = d2
                if collide_step[s] < 0 and qx <= lf + pad and qx >= -lr - pad and abs(qy) <= hw + pad:
                    collide_step[s] = k
            if collide_step[s] >= 0:
                # Nothing after a collision is executed: freeze the rest of the rollout there.
                for j in range(k + 1, n_steps):
                    traj[s, j, 0] = x
                    traj[s, j, 1] = y
                    traj[s, j, 2] = th
                break
        min_clear[s] = math.sqrt(best) if best < np.inf else np.inf
