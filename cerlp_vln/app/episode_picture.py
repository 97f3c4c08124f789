"""A top-down picture of one episode (matplotlib, Agg): what happened, without the rerun viewer.

The room's walls, every object with its class label, the target class highlighted, the path
coloured by time, every high-level decision as an arrow to its goal with its S_max, and the
outcome where it happened. Drawn from an ``EpisodeTrace``, which the recorder keeps while the
episode runs and ``replay_log.trace_of`` rebuilds from a log, so ``run``, ``eval vln --log-dir``
and ``replay --plot`` draw the same picture. World frame REP-103 (x right, y up on the page).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cerlp_vln.app.records import EpisodeTrace

TARGET_COLOUR = "#e6007e"      # the target class: a magenta no other element (nor viridis) uses
WALL_COLOUR = "#2c3e50"
OBJECT_COLOUR = "#d0d3d4"
CLUTTER_COLOUR = "#e5e8e8"
TRAJECTORY_CMAP = "viridis"    # time along the path: dark blue (start) to yellow (end)
LEG_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#17becf")   # one per target of an errand
OUTCOME_MARKERS = {            # where it ended: marker, colour
    "reached": ("*", "#27ae60"), "wrong_object": ("*", "#f39c12"), "collision": ("X", "#c0392b"),
    "timeout": ("s", "#7f8c8d"), "truncated": ("s", "#7f8c8d"), "interrupted": ("s", "#7f8c8d"),
    "error": ("X", "#7f8c8d"),
}
DPI = 100


@dataclass(frozen=True)
class Picture:
    """The written PNG and where world points land on it (for tests and thumbnails)."""

    path: Path
    width_px: int
    height_px: int
    world_to_display: np.ndarray   # (3, 3) affine: (x, y, 1) world -> display pixels (origin bottom left)

    def pixel_of(self, xy_world) -> tuple[int, int]:
        """(row, column) of the picture's pixel at world point (x, y)."""
        dx, dy, _ = self.world_to_display @ np.array([xy_world[0], xy_world[1], 1.0])
        return int(round(self.height_px - dy)), int(round(dx))


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _draw_world(ax, world, target: str | set[str]) -> None:
    from matplotlib.patches import Circle, Polygon

    labels = list(world.labels) or ["object"] * world.n_objects
    nc = len(world.circles)
    for i, (x, y, r) in enumerate(world.circles):
        _object(ax, Circle((x, y), r), labels[i], target, (x, y))
    for j, corners in enumerate(world.box_corners()):
        label = labels[nc + j]
        _object(ax, Polygon(corners, closed=True), label, target, tuple(world.boxes[j, :2]))


def _object(ax, patch, label: str, target: str | set[str], centre) -> None:
    if label == "wall":
        patch.set(facecolor=WALL_COLOUR, edgecolor=WALL_COLOUR, zorder=2)
        ax.add_patch(patch)
        return
    is_target = label in target if isinstance(target, set) else label == target
    colour = TARGET_COLOUR if is_target else (CLUTTER_COLOUR if label == "clutter" else OBJECT_COLOUR)
    patch.set(facecolor=colour, edgecolor="#7b7d7d" if not is_target else "#7a0044", lw=0.8, zorder=2)
    ax.add_patch(patch)
    if label != "clutter":
        ax.annotate(label, centre, fontsize=7, ha="center", va="center", zorder=6,
                    color="white" if is_target else "#1b2631", fontweight="bold" if is_target else "normal")


def leg_of_pose(targets, sim_time_s: np.ndarray) -> np.ndarray:
    """(n,) index of the errand's target each pose was on its way to, from the targets' own leg
    times (``EpisodeSummary.targets``)."""
    ends = np.cumsum([float(row.get("time_s", 0.0)) for row in targets])
    return np.minimum(np.searchsorted(ends, np.asarray(sim_time_s, dtype=float), side="left"), len(targets) - 1)


def _bounds(world, poses: np.ndarray) -> tuple[float, float, float, float]:
    pts = [poses[:, :2]] if len(poses) else []
    if world is not None and world.n_objects:
        x0, y0, x1, y1 = world.bounds()
        pts.append(np.array([[x0, y0], [x1, y1]]))
    p = np.concatenate(pts) if pts else np.zeros((1, 2))
    lo, hi = p.min(axis=0) - 0.4, p.max(axis=0) + 0.4
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


PEOPLE_COLOUR = "#34495e"


def _draw_people(ax, people: np.ndarray) -> None:
    """Each walking person's track (dashed) and where they stood at the episode's end (their circle)."""
    from matplotlib.patches import Circle

    for j in range(people.shape[1]):
        ax.plot(people[:, j, 0], people[:, j, 1], "--", color=PEOPLE_COLOUR, lw=1.0, alpha=0.7, zorder=3,
                label="people (end: circle)" if j == 0 else None)
        x, y, r = people[-1, j]
        ax.add_patch(Circle((x, y), r, facecolor=PEOPLE_COLOUR, edgecolor="black", alpha=0.6, zorder=3))


def _draw_path(fig, ax, cax, poses: np.ndarray, t: np.ndarray, legs: np.ndarray | None, targets) -> None:
    """The path: coloured by simulated time, or on an errand by the target each leg went to."""
    from matplotlib.collections import LineCollection

    if len(poses) < 2:
        cax.set_axis_off()
        return
    seg = np.stack([poses[:-1, :2], poses[1:, :2]], axis=1)
    if legs is not None:    # an errand: one colour per target's leg
        ax.add_collection(LineCollection(seg, colors=[LEG_COLOURS[k % len(LEG_COLOURS)] for k in legs[:-1]],
                                         linewidths=3.0, zorder=4))
        for k, row in enumerate(targets):
            ax.plot([], [], "-", lw=3, color=LEG_COLOURS[k % len(LEG_COLOURS)],
                    label=f"{k + 1}: {row.get('text')} ({str(row.get('outcome')).replace('_', ' ')})")
        cax.set_axis_off()
        return
    tt = t if np.isfinite(t).all() and len(t) == len(poses) else np.arange(len(poses), dtype=float)
    lc = LineCollection(seg, cmap=TRAJECTORY_CMAP, linewidths=3.0, zorder=4)
    lc.set_array(0.5 * (tt[:-1] + tt[1:]))
    lc.set_clim(float(tt[0]), float(max(tt[-1], tt[0] + 1e-6)))
    ax.add_collection(lc)
    fig.colorbar(lc, cax=cax, label="simulated time (s)")


def draw_episode(trace: EpisodeTrace, out: str | Path, world=None, title: str | None = None) -> Picture:
    """Write the picture of ``trace`` to ``out`` (PNG, atomically) and return where things lie on it.

    ``world``: the labelled ``WorldSpec`` to draw; by default rebuilt from the trace's scene
    document (nothing but the path where there is none, as in a rosbag replay).
    """
    from cerlp_vln.app.scene_document import world_of_scene_document

    plt = _pyplot()
    if world is None and trace.scene:
        world = world_of_scene_document(trace.scene)
    target = str(trace.scene.get("target", ""))
    poses, t = np.asarray(trace.poses_world, dtype=float), np.asarray(trace.sim_time_s, dtype=float)
    legs = leg_of_pose(trace.targets, t) if len(trace.targets) > 1 and len(t) == len(poses) else None
    x0, x1, y0, y1 = _bounds(world, poses)
    # A fixed layout (no bbox_inches="tight"), so the axes' transform is the picture's.
    span = max(x1 - x0, y1 - y0)
    fig = plt.figure(figsize=(8.0, 7.0), dpi=DPI)
    ax = fig.add_axes((0.08, 0.13, 0.74, 0.8))
    cax = fig.add_axes((0.86, 0.13, 0.025, 0.8))
    if world is not None:
        _draw_world(ax, world, {str(row.get("class")) for row in trace.targets} if legs is not None else target)
    _draw_path(fig, ax, cax, poses, t, legs, trace.targets)
    if len(poses):
        ax.plot(*poses[0, :2], "o", ms=9, mfc="white", mec="black", zorder=7, label="start")
    if trace.people is not None and len(trace.people):
        _draw_people(ax, np.asarray(trace.people, dtype=float))
    arrow = 0.05 * span
    for x, y, yaw, theta, d, s_max, stop in trace.decisions:
        heading = yaw + theta
        if stop:
            ax.plot(x, y, "o", ms=6, mfc="none", mec="#c0392b", zorder=8)
            continue
        ax.annotate("", xy=(x + d * np.cos(heading), y + d * np.sin(heading)), xytext=(x, y), zorder=5,
                    arrowprops={"arrowstyle": "-|>", "color": "#566573", "lw": 0.9, "alpha": 0.8,
                                "shrinkA": 0, "shrinkB": 0})
        if np.isfinite(s_max):   # at the arrow's head: the goal it set
            ax.annotate(f"{s_max:.2f}", (x + (d + 0.15 * arrow) * np.cos(heading),
                                         y + (d + 0.15 * arrow) * np.sin(heading)),
                        fontsize=6, color="#424949", ha="center", va="center", zorder=6)
    outcome = trace.outcome or "running"
    if len(poses):
        marker, colour = OUTCOME_MARKERS.get(outcome, ("s", "#7f8c8d"))
        ax.plot(*poses[-1, :2], marker, ms=16, mfc=colour, mec="black", zorder=9, label=outcome.replace("_", " "))
    ax.plot([], [], "->", color="#566573", label="decision: goal (S_max)")
    ax.plot([], [], "s", color=TARGET_COLOUR, label="targets" if legs is not None else
            (f"target: {target}" if target else "target"))
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.2, zorder=0)
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=4, fontsize=8, frameon=False)
    seed = trace.scene.get("room_seed")
    ax.set_title(title or (f'"{trace.instruction}" -> {outcome.upper()}' + (f", room {seed}" if seed is not None else "")
                           + (f", {trace.robot}" if trace.robot else "")
                           + f", {len(trace.decisions)} decisions, {t[-1] if len(t) else 0:.1f} s"), fontsize=9)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp.png")
    fig.savefig(tmp, dpi=DPI)   # the figure's own dpi: transData is then in the PNG's pixels
    w, h = (int(round(v)) for v in fig.get_size_inches() * DPI)
    picture = Picture(out, w, h, np.asarray(ax.transData.get_matrix(), dtype=float))
    plt.close(fig)
    tmp.replace(out)
    return picture
