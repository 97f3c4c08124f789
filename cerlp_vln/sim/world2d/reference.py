"""Plain-numpy ``step_reference``: the same step as the kernels, by brute force over all objects.

The oracle for the tests and the baseline of the benchmark ratio. Vectorised per env over
(beams x objects); no grid, so it is slow on large worlds but obviously right.
"""

from __future__ import annotations

import numpy as np

from cerlp_vln.geometry import wrap_angle

from cerlp_vln.sim.world_spec import WorldSpec


def integrate_reference(pose: np.ndarray, vel: np.ndarray, v_cmd: np.ndarray, w_cmd: np.ndarray,
                        limits: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) poses and (n, 2) velocities after one period (same rule as ``kernels.integrate``)."""
    v = np.clip(np.clip(v_cmd, vel[:, 0] - limits[:, 2] * dt, vel[:, 0] + limits[:, 2] * dt), -limits[:, 0], limits[:, 0])
    w = np.clip(np.clip(w_cmd, vel[:, 1] - limits[:, 3] * dt, vel[:, 1] + limits[:, 3] * dt), -limits[:, 1], limits[:, 1])
    th = pose[:, 2]
    straight = np.abs(w) < 1e-9
    ws = np.where(straight, 1.0, w)
    dx = np.where(straight, v * dt * np.cos(th), v / ws * (np.sin(th + w * dt) - np.sin(th)))
    dy = np.where(straight, v * dt * np.sin(th), -v / ws * (np.cos(th + w * dt) - np.cos(th)))
    out = np.stack([pose[:, 0] + dx, pose[:, 1] + dy, wrap_angle(th + w * dt)], 1)
    return out, np.stack([v, w], 1)


def ray_cast_reference(spec: WorldSpec, origin: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """(k,) nearest hit distance of unit rays (k, 2) from ``origin`` (2,); 0 inside, inf on a miss."""
    best = np.full(len(dirs), np.inf)
    dx, dy = dirs[:, 0:1], dirs[:, 1:2]
    if len(spec.circles):
        fx = origin[0] - spec.circles[None, :, 0]
        fy = origin[1] - spec.circles[None, :, 1]
        c = fx * fx + fy * fy - spec.circles[None, :, 2] ** 2
        b = fx * dx + fy * dy
        disc = b * b - c
        with np.errstate(invalid="ignore"):
            t = -b - np.sqrt(disc)
        t = np.where((disc >= 0) & (b < 0), t, np.inf)
        t = np.where(c <= 0, 0.0, t)
        best = np.minimum(best, t.min(axis=1))
    if len(spec.boxes):
        cx, cy, hx, hy, yaw = (spec.boxes[None, :, i] for i in range(5))
        co, si = np.cos(yaw), np.sin(yaw)
        px = co * (origin[0] - cx) + si * (origin[1] - cy)
        py = -si * (origin[0] - cx) + co * (origin[1] - cy)
        ux = co * dx + si * dy
        uy = -si * dx + co * dy
        with np.errstate(divide="ignore", invalid="ignore"):
            ax, bx = (-hx - px) / ux, (hx - px) / ux
            ay, by = (-hy - py) / uy, (hy - py) / uy
        # A ray parallel to a slab: inside it the slab is no constraint, outside no hit.
        lo_x = np.where(ux == 0, np.where(np.abs(px) <= hx, -np.inf, np.inf), np.minimum(ax, bx))
        hi_x = np.where(ux == 0, np.where(np.abs(px) <= hx, np.inf, -np.inf), np.maximum(ax, bx))
        lo_y = np.where(uy == 0, np.where(np.abs(py) <= hy, -np.inf, np.inf), np.minimum(ay, by))
        hi_y = np.where(uy == 0, np.where(np.abs(py) <= hy, np.inf, -np.inf), np.maximum(ay, by))
        t0 = np.maximum(lo_x, lo_y)
        t1 = np.minimum(hi_x, hi_y)
        t = np.where((t1 >= t0) & (t1 >= 0), np.maximum(t0, 0.0), np.inf)
        inside = (np.abs(px) <= hx) & (np.abs(py) <= hy)
        t = np.where(np.broadcast_to(inside, t.shape), 0.0, t)
        best = np.minimum(best, t.min(axis=1))
    return best


def footprint_collides_reference(spec: WorldSpec, pose: np.ndarray, body: np.ndarray) -> bool:
    """Exact rectangle (l_front, l_rear, width) at pose (x, y, yaw) vs every obstacle."""
    x, y, th = pose
    lf, lr, width = body
    hw = width / 2
    c, s = np.cos(th), np.sin(th)
    if len(spec.circles):
        qx = c * (spec.circles[:, 0] - x) + s * (spec.circles[:, 1] - y)
        qy = -s * (spec.circles[:, 0] - x) + c * (spec.circles[:, 1] - y)
        ex = qx - np.clip(qx, -lr, lf)
        ey = qy - np.clip(qy, -hw, hw)
        if np.any(ex * ex + ey * ey <= spec.circles[:, 2] ** 2):
            return True
    if len(spec.boxes):
        hl = (lf + lr) / 2
        rc = np.array([x + c * (lf - lr) / 2, y + s * (lf - lr) / 2])
        for cx, cy, hx, hy, yaw in spec.boxes:
            co, si = np.cos(yaw), np.sin(yaw)
            d = np.array([cx, cy]) - rc
            axes = np.array([[c, s], [-s, c], [co, si], [-si, co]])
            ra = hl * np.abs(axes @ [c, s]) + hw * np.abs(axes @ [-s, c])
            rb = hx * np.abs(axes @ [co, si]) + hy * np.abs(axes @ [-si, co])
            if np.all(np.abs(axes @ d) <= ra + rb):
                return True
    return False


def step_reference(worlds: list[WorldSpec], env_world: np.ndarray, pose: np.ndarray, vel: np.ndarray,
                   v_cmd: np.ndarray, w_cmd: np.ndarray, body: np.ndarray, limits: np.ndarray, dt: float,
                   goal: np.ndarray, beam_angles: np.ndarray, mount: np.ndarray, range_min: float,
                   range_max: float, ped: np.ndarray | None = None
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One period for all envs: (ranges float32, pose, vel, collided, dist, collided_person), as
    ``BatchedWorld.step``. ``ped`` (n, P, 3): each env's people at the end of the period (x, y, r;
    r <= 0 an empty slot), treated as circles of the env's world."""
    pose, vel = integrate_reference(pose, vel, v_cmd, w_cmd, limits, dt)
    n = len(pose)
    ranges = np.empty((n, len(beam_angles)), dtype=np.float32)
    collided = np.zeros(n, dtype=bool)
    collided_person = np.zeros(n, dtype=bool)
    for e in range(n):
        spec = worlds[env_world[e]]
        people = np.zeros((0, 3)) if ped is None else ped[e][ped[e][:, 2] > 0]
        if len(people):
            spec = WorldSpec(circles=np.concatenate([spec.circles, people]), boxes=spec.boxes)
            collided_person[e] = footprint_collides_reference(WorldSpec(circles=people), pose[e], body[e])
        x, y, th = pose[e]
        c, s = np.cos(th), np.sin(th)
        origin = np.array([x + c * mount[0] - s * mount[1], y + s * mount[0] + c * mount[1]])
        a = th + mount[2] + beam_angles
        t = ray_cast_reference(spec, origin, np.stack([np.cos(a), np.sin(a)], 1))
        ranges[e] = np.where(t >= range_max, range_max, np.maximum(t, range_min))
        collided[e] = footprint_collides_reference(spec, pose[e], body[e])
    dist = np.hypot(goal[:, 0] - pose[:, 0], goal[:, 1] - pose[:, 1])
    return ranges, pose, vel, collided, dist, collided_person


def positions_reference(waypoints: np.ndarray, arc_m: np.ndarray, params: np.ndarray, t_s: np.ndarray,
                        lag_s: np.ndarray | None = None) -> np.ndarray:
    """(n, P, 2): ``sim.pedestrians.people_positions`` in plain numpy (``sim.pedestrians`` packs the arrays)."""
    speed, start, bounce = params[..., 0], params[..., 1], params[..., 2] > 0.5
    total = arc_m[..., -1]
    lag = np.zeros(speed.shape) if lag_s is None else lag_s
    s = speed * np.maximum(np.asarray(t_s, dtype=np.float64)[:, None] - lag - start, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        folded = total - np.abs(np.mod(s, 2.0 * total) - total)     # back and forth: a triangle wave
    s = np.where(bounce & (total > 0), folded, np.minimum(s, total))
    k = arc_m.shape[-1]
    if k == 1:
        return waypoints[..., 0, :].copy()
    # The segment holding s: the last waypoint at or before it (padding has zero length).
    i = np.clip((arc_m <= s[..., None]).sum(-1) - 1, 0, k - 2)
    a0 = np.take_along_axis(arc_m, i[..., None], -1)[..., 0]
    a1 = np.take_along_axis(arc_m, i[..., None] + 1, -1)[..., 0]
    p0 = np.take_along_axis(waypoints, i[..., None, None].repeat(2, -1), -2)[..., 0, :]
    p1 = np.take_along_axis(waypoints, i[..., None, None].repeat(2, -1) + 1, -2)[..., 0, :]
    f = np.where(a1 > a0, (s - a0) / np.where(a1 > a0, a1 - a0, 1.0), 0.0)
    return p0 + f[..., None] * (p1 - p0)
