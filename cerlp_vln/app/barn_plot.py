"""Picture of one BARN trial: cylinders, start/goal, footprint along the trajectory, end state."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cerlp_vln.embodiment import Body
from cerlp_vln.sim import barn


def footprint_world(body: Body, pose: np.ndarray) -> np.ndarray:
    """(4, 2) footprint corners at pose (x, y, yaw)."""
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    p = body.corners_base()
    return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], 1)


def plot_trial(path: Path, world: barn.BarnWorld, body: Body, traj: np.ndarray, row: dict,
               planner: str, v_max: float) -> Path:
    """Write a PNG of the trial to ``path`` (atomically: temp file, then rename)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    fig, ax = plt.subplots(figsize=(4.5, 8))
    for x, y, r in world.spec.circles:
        ax.add_patch(Circle((x, y), r, color="0.25"))
    every = max(len(traj) // 40, 1)
    for p in traj[::every]:
        ax.add_patch(Polygon(footprint_world(body, p), closed=True, fill=False, lw=0.5, color="tab:blue", alpha=0.5))
    colour = {"success": "tab:green", "collision": "tab:red", "timeout": "tab:orange"}[row["status"]]
    ax.add_patch(Polygon(footprint_world(body, traj[-1]), closed=True, fill=True, alpha=0.6, color=colour))
    ax.plot(traj[:, 0], traj[:, 1], "-", color="tab:blue", lw=1)
    ax.plot(*barn.START_POSE[:2], "rs")
    ax.text(barn.START_POSE[0] + 0.15, barn.START_POSE[1], "S", color="red")
    ax.add_patch(Circle(barn.GOAL_XY, barn.SUCCESS_RADIUS_M, fill=False, color="red", ls="--"))
    ax.text(barn.GOAL_XY[0] + 0.15, barn.GOAL_XY[1], "G", color="red")
    ax.set_xlim(-5.5, 1.0)
    ax.set_ylim(-0.5, 14.0)
    ax.set_aspect("equal")
    ax.set_title(f"BARN {world.index} run {row['run']}: {planner}, v_max {v_max} m/s\n"
                 f"{row['status']} after {row['time_s']:.1f} s, metric_paper {row['metric_paper']:.3f}", fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(path)
    return path
