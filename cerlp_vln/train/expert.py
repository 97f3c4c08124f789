"""A privileged expert for imitation: it sees the true world, the student sees only the scan.

Two parts, both numba:
  * a navigation function per episode: the distance transform of the true obstacles on a
    0.05 m grid (``esdf``), then Dijkstra from the goal (``grid_search.cost_to_go``: a step
    costs its length times the mean of its two cells' costs) where cells closer than
    the body's half-width to an obstacle are nearly forbidden and cells within ``soft_m`` of
    that are dearer (the path keeps to the middle of gaps);
  * a footprint-checked arc sampler (``expert_commands``): for every candidate target
    ``(v, w)`` the robot's motion under its acceleration limits is rolled out (the simulator's
    own ``integrate``), each pose tested with the exact rectangle-vs-obstacles kernel (padded by
    ``margin_m``), and the safe arc that ends lowest on the navigation function wins.
It is a dynamic-window planner with a perfect map and a global cost-to-go, so it beats what a
scan-only planner can do; DAgger (``train.imitation``) labels the student's own states with it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cerlp_vln import grid_search
from cerlp_vln.sim.world2d import kernels
from cerlp_vln.sim.world_spec import WorldSpec
from cerlp_vln.train import pose_field

RES_M = 0.05
ESDF_CAP_M = 1.5          # distances are exact up to here (more is "far")
LETHAL_COST = 1.0e4       # per metre inside the half-width band: one cell = 500 m of free travel
REACHABLE_MAX = 400.0     # cost-to-go below this: a path exists that never enters the band


class NavGrid:
    """Grid geometry and the true distance field of one world (m); row j = y, column i = x."""

    def __init__(self, spec: WorldSpec, extra_pts: np.ndarray, margin_m: float = 1.0, res_m: float = RES_M):
        x0, y0, x1, y1 = spec.bounds()
        pts = np.asarray(extra_pts, dtype=float).reshape(-1, 2)
        x0, y0 = min(x0, pts[:, 0].min()) - margin_m, min(y0, pts[:, 1].min()) - margin_m
        x1, y1 = max(x1, pts[:, 0].max()) + margin_m, max(y1, pts[:, 1].max()) + margin_m
        self.res_m = res_m
        self.x0, self.y0 = float(x0), float(y0)
        self.nx = int(math.ceil((x1 - x0) / res_m)) + 1
        self.ny = int(math.ceil((y1 - y0) / res_m)) + 1
        self.esdf = _esdf(np.ascontiguousarray(spec.circles, dtype=np.float64),
                          np.ascontiguousarray(spec.boxes, dtype=np.float64),
                          self.x0, self.y0, res_m, self.nx, self.ny, ESDF_CAP_M)

    def cell(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) world xy -> (..., 2) integer (i, j), clipped into the grid."""
        ij = np.floor((np.asarray(xy) - (self.x0, self.y0)) / self.res_m + 0.5).astype(np.int64)
        return np.clip(ij, 0, [self.nx - 1, self.ny - 1])

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        ij = self.cell(xy)
        return self.esdf[ij[..., 1], ij[..., 0]]

    def field(self, goal_xy: np.ndarray, half_width_m: float, soft_m: float = 0.3) -> np.ndarray:
        """(ny, nx) float32 cost-to-go to ``goal_xy`` for a body of that half-width."""
        cost = _step_cost(self.esdf, float(half_width_m), float(soft_m))
        return grid_search.cost_to_go(cost, self.cell(goal_xy), self.res_m).astype(np.float32)


@numba.njit(cache=True)
def _esdf(circ, box, x0, y0, res, nx, ny, cap):
    """Unsigned distance (m) from each cell centre to the nearest obstacle surface (0 inside), capped."""
    d = np.full((ny, nx), cap, dtype=np.float32)
    for k in range(circ.shape[0]):
        cx, cy, r = circ[k, 0], circ[k, 1], circ[k, 2]
        reach = r + cap
        i0, i1 = max(int((cx - reach - x0) / res), 0), min(int((cx + reach - x0) / res) + 1, nx - 1)
        j0, j1 = max(int((cy - reach - y0) / res), 0), min(int((cy + reach - y0) / res) + 1, ny - 1)
        for j in range(j0, j1 + 1):
            py = y0 + j * res - cy
            for i in range(i0, i1 + 1):
                px = x0 + i * res - cx
                v = max(math.sqrt(px * px + py * py) - r, 0.0)
                if v < d[j, i]:
                    d[j, i] = v
    for k in range(box.shape[0]):
        cx, cy, hx, hy, yaw = box[k, 0], box[k, 1], box[k, 2], box[k, 3], box[k, 4]
        co, si = math.cos(yaw), math.sin(yaw)
        reach = math.sqrt(hx * hx + hy * hy) + cap
        i0, i1 = max(int((cx - reach - x0) / res), 0), min(int((cx + reach - x0) / res) + 1, nx - 1)
        j0, j1 = max(int((cy - reach - y0) / res), 0), min(int((cy + reach - y0) / res) + 1, ny - 1)
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                px, py = x0 + i * res - cx, y0 + j * res - cy
                qx = abs(co * px + si * py) - hx
                qy = abs(-si * px + co * py) - hy
                v = math.sqrt(max(qx, 0.0) ** 2 + max(qy, 0.0) ** 2)
                if v < d[j, i]:
                    d[j, i] = v
    return d


def _step_cost(esdf: np.ndarray, hw: float, soft: float) -> np.ndarray:
    """Cost per metre of each cell: 1 in the open, up to 2 within ``soft`` of the half-width
    band, ``LETHAL_COST`` inside it (nearly forbidden, so a cost-to-go always exists)."""
    e = esdf.astype(np.float64)     # float64 before the arithmetic: float32 would round the costs
    return np.where(e < hw, LETHAL_COST, np.where(e < hw + soft, 1.0 + (hw + soft - e) / soft, 1.0))


@numba.njit(cache=True, inline="always")
def _lookup(field, x0, y0, res, x, y):
    """Bilinear cost-to-go at (x, y); outside the grid: the border value plus the distance out."""
    ny, nx = field.shape
    fx = (x - x0) / res
    fy = (y - y0) / res
    out = 0.0
    if fx < 0.0:
        out += -fx * res
        fx = 0.0
    elif fx > nx - 1.001:
        out += (fx - nx + 1.001) * res
        fx = nx - 1.001
    if fy < 0.0:
        out += -fy * res
        fy = 0.0
    elif fy > ny - 1.001:
        out += (fy - ny + 1.001) * res
        fy = ny - 1.001
    i, j = int(fx), int(fy)
    ax, ay = fx - i, fy - j
    v = ((1 - ax) * (1 - ay) * field[j, i] + ax * (1 - ay) * field[j, i + 1]
         + (1 - ax) * ay * field[j + 1, i] + ax * ay * field[j + 1, i + 1])
    return v + 10.0 * out


@numba.njit(cache=True, parallel=True)
def expert_commands(pose, vel, goal, body, limits, env_world, fields, field_geo, v_fracs, w_fracs, horizon,
                    dt, margin_m, heading_w, circ, box, world_i, world_f, cell_start, cell_items, out):
    """Best target (v, w) per env.

    Args:
        pose (n, 3), vel (n, 2), goal (n, 2), body (n, 3) [L_front, L_rear, W] (full width, as BatchedWorld),
        limits (n, 4); fields (n, ny_max, nx_max) cost-to-go per env; field_geo (n, 5)
        [x0, y0, res, nx, ny]; v_fracs, w_fracs: candidate targets as fractions of v_max,
        w_max; horizon (n,) rollout steps of ``dt``; heading_w: cost (m) of ending the arc
        pointed against the descent direction. ``out`` (n, 2) receives (v, w).
    """
    n = pose.shape[0]
    for e in numba.prange(n):
        x0, y0, res = field_geo[e, 0], field_geo[e, 1], field_geo[e, 2]
        nx, ny = int(field_geo[e, 3]), int(field_geo[e, 4])
        f = fields[e, :ny, :nx]
        w_id = env_world[e]
        lf, lr, hw = body[e, 0] + margin_m, body[e, 1] + margin_m, 0.5 * body[e, 2] + margin_m
        best, best_v, best_w = np.inf, 0.0, 0.0
        fb_steps, fb_cost, fb_v, fb_w = -1, np.inf, 0.0, 0.0       # fallback: longest safe prefix
        lim = limits[e:e + 1]
        for a in range(v_fracs.shape[0]):
            for b in range(w_fracs.shape[0]):
                vd = v_fracs[a] * limits[e, 0]
                wd = w_fracs[b] * limits[e, 1]
                p = pose[e:e + 1].copy()
                q = vel[e:e + 1].copy()
                safe = 0
                c = np.inf
                bx, by, bth = p[0, 0], p[0, 1], p[0, 2]
                for _k in range(horizon[e]):
                    kernels.integrate(p, q, 0, vd, wd, lim, dt)
                    if kernels.footprint_collides(w_id, p[0, 0], p[0, 1], p[0, 2], lf, lr, hw,
                                                  circ, box, world_i, world_f, cell_start, cell_items):
                        break
                    safe += 1
                    # The best point along the arc counts (an arc through the goal scores 0); within
                    # 1 m of the goal the exact distance replaces the grid's field (cell snapping).
                    ck = _lookup(f, x0, y0, res, p[0, 0], p[0, 1])
                    if ck < 1.0:
                        ck = math.sqrt((p[0, 0] - goal[e, 0]) ** 2 + (p[0, 1] - goal[e, 1]) ** 2)
                    ck += 0.002 * _k
                    if ck < c:
                        c, bx, by, bth = ck, p[0, 0], p[0, 1], p[0, 2]
                if safe == 0:
                    c = _lookup(f, x0, y0, res, p[0, 0], p[0, 1])
                # Heading: compare the heading there with the descent direction of the field.
                gx = _lookup(f, x0, y0, res, bx + res, by) - _lookup(f, x0, y0, res, bx - res, by)
                gy = _lookup(f, x0, y0, res, bx, by + res) - _lookup(f, x0, y0, res, bx, by - res)
                gn = math.sqrt(gx * gx + gy * gy)
                if gn > 1e-9 and c > 0.5:
                    c += heading_w * (1.0 + (gx * math.cos(bth) + gy * math.sin(bth)) / gn)
                if safe == horizon[e]:
                    if c < best:
                        best, best_v, best_w = c, vd, wd
                elif safe > fb_steps or (safe == fb_steps and c < fb_cost):
                    fb_steps, fb_cost, fb_v, fb_w = safe, c, vd, wd
        if best < np.inf:
            out[e, 0], out[e, 1] = best_v, best_w
        else:
            out[e, 0], out[e, 1] = fb_v, fb_w


@numba.njit(cache=True, inline="always")
def _value(f, geo, x, y, th):
    """The field at a pose: the pose field (K > 1 headings), or the point field (K == 1)."""
    if f.shape[0] == 1:
        return _lookup(f[0], geo[0], geo[1], geo[2], x, y)
    return pose_field.pose_value(f, geo, x, y, th)


@numba.njit(cache=True, inline="always")
def _hits_people(people, k, x, y, th, lf, lr, hw):
    """True if the footprint at (x, y, th) touches a person where they will be ``k + 1`` periods from
    now: ``people`` (H, P, 3) x, y, r per future period (the expert is privileged: it knows their
    walks); past the last period they are taken to stay put; r <= 0 is an empty slot."""
    if people.shape[0] == 0:
        return False
    kk = min(k, people.shape[0] - 1)
    c = math.cos(th)
    s = math.sin(th)
    for j in range(people.shape[1]):
        r = people[kk, j, 2]
        if r > 0.0 and kernels.rect_circle(x, y, c, s, lf, lr, hw, people[kk, j, 0], people[kk, j, 1], r):
            return True
    return False


@numba.njit(cache=True)
def _brake_safe(p, q, lim, dt, w_id, lf, lr, hw, circ, box, world_i, world_f, cell_start, cell_items,
                people, k0):
    """True if braking from (p, q) (reached ``k0`` periods from now) under the acceleration limits
    stays clear of everything, the people included."""
    p = p.copy()
    q = q.copy()
    for k in range(200):
        if abs(q[0, 0]) < 1e-6 and abs(q[0, 1]) < 1e-6:
            return True
        kernels.integrate(p, q, 0, 0.0, 0.0, lim, dt)
        if kernels.footprint_collides(w_id, p[0, 0], p[0, 1], p[0, 2], lf, lr, hw,
                                      circ, box, world_i, world_f, cell_start, cell_items):
            return False
        if _hits_people(people, k0 + k, p[0, 0], p[0, 1], p[0, 2], lf, lr, hw):
            return False
    return True


@numba.njit(cache=True)
def _best_arc(e, pose, vel, goal, body, limits, w_id, f, geo, v_fracs, w_fracs, horizon, hold_steps, dt, margin_m,
              heading_w, circ, box, world_i, world_f, cell_start, cell_items, people):
    """(found, v, w, fallback_v, fallback_w) for env ``e``.

    A candidate (v, w) is held for the horizon, or, when ``hold_steps`` lists shorter holds, for the
    longest of them after which braking to rest stays clear (a dynamic window's admissibility: the
    robot may approach a gap it must turn in). Its cost is the lowest field value along the held
    part. ``found``: some candidate is admissible with the margin; else the longest safe prefix wins.
    """
    lf, lr, hw = body[e, 0] + margin_m, body[e, 1] + margin_m, 0.5 * body[e, 2] + margin_m
    best, best_v, best_w = np.inf, 0.0, 0.0
    fb_steps, fb_cost, fb_v, fb_w = -1, np.inf, 0.0, 0.0
    lim = limits[e:e + 1]
    for a in range(v_fracs.shape[0]):
        for b in range(w_fracs.shape[0]):
            vd = v_fracs[a] * limits[e, 0]
            wd = w_fracs[b] * limits[e, 1]
            p = pose[e:e + 1].copy()
            q = vel[e:e + 1].copy()
            safe = 0
            c = np.inf
            c_ok = np.inf                      # cost up to the longest admissible hold
            bx, by, bth = p[0, 0], p[0, 1], p[0, 2]
            ok_x, ok_y, ok_th = bx, by, bth
            h = 0
            for _k in range(horizon):
                kernels.integrate(p, q, 0, vd, wd, lim, dt)
                if kernels.footprint_collides(w_id, p[0, 0], p[0, 1], p[0, 2], lf, lr, hw,
                                              circ, box, world_i, world_f, cell_start, cell_items):
                    break
                if _hits_people(people, _k, p[0, 0], p[0, 1], p[0, 2], lf, lr, hw):
                    break
                safe += 1
                # The best point along the arc counts (an arc through the goal scores 0); within
                # 1 m of the goal the exact distance replaces the grid's field (cell snapping).
                ck = _value(f, geo, p[0, 0], p[0, 1], p[0, 2])
                if ck < 1.0:
                    ck = math.sqrt((p[0, 0] - goal[e, 0]) ** 2 + (p[0, 1] - goal[e, 1]) ** 2)
                ck += 0.002 * _k
                if ck < c:
                    c, bx, by, bth = ck, p[0, 0], p[0, 1], p[0, 2]
                if h < hold_steps.shape[0] and safe == hold_steps[h]:
                    h += 1
                    if _brake_safe(p, q, lim, dt, w_id, lf, lr, hw, circ, box, world_i, world_f, cell_start,
                                   cell_items, people, safe):
                        c_ok, ok_x, ok_y, ok_th = c, bx, by, bth
            if safe == 0:
                c = _value(f, geo, p[0, 0], p[0, 1], p[0, 2])
            admissible = safe == horizon
            if not admissible and c_ok < np.inf:
                admissible = True
                c, bx, by, bth = c_ok, ok_x, ok_y, ok_th
            if heading_w > 0.0:
                # Heading (point field only): the heading there against the descent direction of the field.
                gx = _value(f, geo, bx + geo[2], by, 0.0) - _value(f, geo, bx - geo[2], by, 0.0)
                gy = _value(f, geo, bx, by + geo[2], 0.0) - _value(f, geo, bx, by - geo[2], 0.0)
                gn = math.sqrt(gx * gx + gy * gy)
                if gn > 1e-9 and c > 0.5:
                    c += heading_w * (1.0 + (gx * math.cos(bth) + gy * math.sin(bth)) / gn)
            if admissible:
                if c < best:
                    best, best_v, best_w = c, vd, wd
            elif safe > fb_steps or (safe == fb_steps and c < fb_cost):
                fb_steps, fb_cost, fb_v, fb_w = safe, c, vd, wd
    return best < np.inf, best_v, best_w, fb_v, fb_w, best


@numba.njit(cache=True, parallel=True)
def expert_commands_v2(pose, vel, goal, body, limits, env_world, fields, field_geo, v_fracs, w_fracs, horizon,
                       hold_steps, dt, margin_m, heading_w, circ, box, world_i, world_f, cell_start, cell_items,
                       people, out):
    """Best target (v, w) per env: ``expert_commands`` with the choices that fix its timeouts.

    fields (n, K, ny_max, nx_max): the pose field (``train.pose_field``, K headings; field_geo (n, 6)
    ``PoseField.geo``) or the point field as K = 1 (field_geo (n, 5) padded to 6); ``heading_w``
    applies to the point field only (the pose field has the yaw in it). ``hold_steps``: shorter holds
    admitted when braking after them is clear (empty: the old full-horizon rule). Arcs keep
    ``margin_m``; when none is admissible with it (the robot already inside the margin), the arcs
    are judged again with the bare footprint, then the longest safe prefix wins. ``people``
    (n, H, P, 3): every env's people over the next H periods (``_hits_people``; H = 0: nobody).
    """
    n = pose.shape[0]
    for e in numba.prange(n):
        nx, ny = int(field_geo[e, 3]), int(field_geo[e, 4])
        f = fields[e, :, :ny, :nx]
        geo = field_geo[e]
        w_id = env_world[e]
        hw_e = heading_w if fields.shape[1] == 1 else 0.0
        found, v, w, fv, fw, c = _best_arc(e, pose, vel, goal, body, limits, w_id, f, geo, v_fracs, w_fracs,
                                           horizon[e], hold_steps, dt, margin_m, hw_e, circ, box, world_i, world_f,
                                           cell_start, cell_items, people[e])
        # Standing still is always admissible; when nothing else is, with the margin, and the robot is
        # at rest, the margin blocks the way (a gap barely wider than body + margin): judge again bare.
        at_rest = abs(vel[e, 0]) < 1e-3 and abs(vel[e, 1]) < 1e-3
        idle = found and abs(v) < 1e-9 and abs(w) < 1e-9 and at_rest
        if (not found or idle) and margin_m > 0.0:
            found2, v2, w2, fv, fw, c2 = _best_arc(e, pose, vel, goal, body, limits, w_id, f, geo, v_fracs, w_fracs,
                                                   horizon[e], hold_steps, dt, 0.0, hw_e, circ, box, world_i,
                                                   world_f, cell_start, cell_items, people[e])
            if found2 and (not found or c2 < c - 0.01):
                found, v, w = True, v2, w2
        if found:
            out[e, 0], out[e, 1] = v, w
        else:
            out[e, 0], out[e, 1] = fv, fw
