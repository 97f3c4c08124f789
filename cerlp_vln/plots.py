"""Pictures people would rather look at than read (matplotlib, headless Agg backend)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cerlp_vln.embodiment import Body
from cerlp_vln.scan import Scan


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_scan(scan: Scan, body: Body, out: str | Path, title: str = "") -> Path:
    """Top view of a scan's returns over the robot's footprint (base frame, x forward = up)."""
    plt = _pyplot()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(6, 6))
    a = scan.grid.angles()
    hit = scan.ranges < scan.range_max
    r = np.minimum(scan.ranges, scan.range_max)
    # Plot with x forward pointing up and y left pointing left: screen = (-y, x).
    ax.fill(-r * np.sin(a), r * np.cos(a), color="#dfe9f5", zorder=0, label="no return closer than this")
    pts = scan.points_base()
    ax.scatter(-pts[:, 1], pts[:, 0], s=6, c="#c0392b", label=f"returns ({int(hit.sum())} bins)", zorder=2)
    c = body.corners_base()
    ax.fill(-c[:, 1], c[:, 0], color="#2c3e50", alpha=0.8, label="footprint", zorder=3)
    ax.annotate("", xy=(0, body.l_front + 0.3), xytext=(0, 0), arrowprops={"arrowstyle": "->", "color": "w"}, zorder=4)
    lim = float(min(scan.range_max, max(2.0, 1.2 * (r[hit].max() if hit.any() else 2.0))))
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_aspect("equal")
    ax.set_xlabel("-y (m): right is right")
    ax.set_ylabel("x (m): forward")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=8)
    ax.set_title(title, fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out
