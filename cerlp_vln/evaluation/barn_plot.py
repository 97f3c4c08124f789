"""Picture of one episode: obstacles, start/goal, the footprint along the trajectory, the end state."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cerlp_vln.embodiment import Body
from cerlp_vln.sim import barn
from cerlp_vln.sim.world_spec import WorldSpec

STATUS_COLOUR = {"success": "tab:green", "collision": "tab:red", "timeout": "tab:orange"}


def footprint_world(body: Body, pose: np.ndarray) -> np.ndarray:
    """(4, 2) footprint corners at pose (x, y, yaw)."""
    x, y, th = pose
    c, s = np.cos(th), np.sin(th)
    p = body.corners_base()
    return np.stack([x + c * p[:, 0] - s * p[:, 1], y + s * p[:, 0] + c * p[:, 1]], 1)


def plot_episode(path: Path, spec: WorldSpec, body: Body, traj: np.ndarray, start: np.ndarray, goal: np.ndarray,
                 status: str, title: str, success_m: float = barn.SUCCESS_RADIUS_M) -> Path:
    """Write a PNG to ``path`` (atomically: temp file, then rename)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon

    x0, y0, x1, y1 = spec.bounds()
    x0, x1 = min(x0, goal[0], start[0]) - 0.5, max(x1, goal[0], start[0]) + 0.5
    y0, y1 = min(y0, goal[1], start[1]) - 0.5, max(y1, goal[1] + success_m, start[1]) + 0.5
    fig, ax = plt.subplots(figsize=(max(3.0, 8 * (x1 - x0) / (y1 - y0)), 8) if y1 - y0 > x1 - x0 else (8, 8 * (y1 - y0) / (x1 - x0) + 0.8))
    for x, y, r in spec.circles:
        ax.add_patch(Circle((x, y), r, color="0.25"))
    for corners in spec.box_corners():
        ax.add_patch(Polygon(corners, closed=True, color="0.4"))
    every = max(len(traj) // 40, 1)
    for p in traj[::every]:
        ax.add_patch(Polygon(footprint_world(body, p), closed=True, fill=False, lw=0.5, color="tab:blue", alpha=0.5))
    ax.add_patch(Polygon(footprint_world(body, traj[-1]), closed=True, fill=True, alpha=0.6,
                         color=STATUS_COLOUR.get(status, "tab:purple")))
    ax.plot(traj[:, 0], traj[:, 1], "-", color="tab:blue", lw=1)
    ax.plot(start[0], start[1], "rs")
    ax.text(start[0] + 0.15, start[1], "S", color="red")
    ax.add_patch(Circle(tuple(goal[:2]), success_m, fill=False, color="red", ls="--"))
    ax.text(goal[0] + 0.15, goal[1], "G", color="red")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(path)
    return path


def plot_trial(path: Path, world: barn.BarnWorld, body: Body, traj: np.ndarray, row: dict,
               planner: str, v_max: float) -> Path:
    """A BARN trial's picture, titled with its outcome and metric."""
    title = (f"BARN {world.index} run {row['run']}: {planner}, v_max {v_max} m/s\n"
             f"{row['status']} after {row['time_s']:.1f} s, metric_paper {row['metric_paper']:.3f}")
    return plot_episode(path, world.spec, body, traj, np.array(barn.START_POSE), np.array(barn.GOAL_XY),
                        row["status"], title)


def plot_worlds(rows: list[dict], out: Path, title: str) -> Path:
    """metric_paper of every trial against its world, coloured by outcome (the report's plot)."""
    import textwrap

    from cerlp_vln.plots import _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    for status, colour in STATUS_COLOUR.items():
        pts = [(r["world"], r["metric_paper"]) for r in rows if r["status"] == status]
        if pts:
            ax.scatter(*zip(*pts), s=14, color=colour, label=f"{status} ({len(pts)})")
    ax.set_xlabel("BARN world")
    ax.set_ylabel("metric_paper")
    ax.set_ylim(-0.02, 1.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(textwrap.fill(title, 105), fontsize=8)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out
