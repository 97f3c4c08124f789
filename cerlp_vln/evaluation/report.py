"""A static HTML report of an evaluation (``eval vln | barn --report DIR``): open ``index.html``
from disk, no server. A summary table (all, per robot, per target class), the plots, and one
thumbnail per episode linking its picture and its ``.rrd``; the figures come from the same
summary as the ``--json`` output, which is written beside it as ``results.json``.
"""

from __future__ import annotations

import html
import os
from dataclasses import dataclass, field
from pathlib import Path

from cerlp_vln.errors import InputError
from cerlp_vln.fileio import atomic_write_text, check_output_dir

# Marks our index.html: a folder holding one is an earlier report, which a new one may replace.
GENERATOR_META = "<meta name='generator' content='cerlp-vln eval --report'>"

# (key in a summary dict, column title, format): eval vln's figures, in the table's order.
VLN_COLUMNS = (("episodes", "episodes", "{:d}"), ("goal_reach", "goal-reach", "{:.1%}"), ("spl", "SPL", "{:.3f}"),
               ("cr", "collision", "{:.1%}"), ("to", "timeout", "{:.1%}"), ("wrong_object", "wrong object", "{:.1%}"))
BARN_COLUMNS = (("n_trials", "trials", "{:d}"), ("sr", "SR", "{:.1%}"), ("cr", "CR", "{:.1%}"), ("to", "TO", "{:.1%}"),
                ("metric_paper", "metric_paper", "{:.4f}"), ("metric_barn", "metric_barn", "{:.4f}"))

_CSS = """
body { font-family: system-ui, sans-serif; margin: 1.5em; color: #1b2631; }
h1 { font-size: 1.3em; } h2 { font-size: 1.1em; margin-top: 1.5em; }
table { border-collapse: collapse; } td, th { padding: 0.25em 0.7em; border-bottom: 1px solid #d5d8dc; }
td.num { text-align: right; font-variant-numeric: tabular-nums; } tr.all td { font-weight: bold; }
.plots img { max-width: 48%; margin: 0.3em; border: 1px solid #d5d8dc; }
.episodes { display: flex; flex-wrap: wrap; gap: 0.6em; }
figure { margin: 0; width: 240px; font-size: 0.8em; } figure img { width: 240px; border: 1px solid #d5d8dc; }
.reached, .success { color: #1e8449; } .collision { color: #c0392b; } .timeout, .wrong_object { color: #b9770e; }
.note { color: #566573; font-size: 0.85em; }
"""


def format_cell(value, fmt: str) -> str:
    """How a figure is written in the table (the test reads it back with the same format)."""
    return "-" if value is None else fmt.format(value)


@dataclass
class Episode:
    """One thumbnail: the picture (PNG), the log (.rrd, optional), a caption and the outcome."""

    picture: Path | None
    log: Path | None
    caption: str
    outcome: str


@dataclass
class Report:
    title: str
    columns: tuple
    groups: list[tuple[str, str, dict]]            # (css class, row name, summary dict) in table order
    plots: list[Path] = field(default_factory=list)
    episodes: list[Episode] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def _rel(path: Path, root: Path) -> str:
    return html.escape(Path(os.path.relpath(Path(path).resolve(), root.resolve())).as_posix(), quote=True)


def render(report: Report, out_dir: Path) -> str:
    e = html.escape
    head = "".join(f"<th>{e(title)}</th>" for _, title, _ in report.columns)
    rows = []
    for css, name, s in report.groups:
        cells = "".join(f'<td class="num" data-key="{key}">{e(format_cell(s.get(key), fmt))}</td>'
                        for key, _, fmt in report.columns)
        rows.append(f'<tr class="{css}" data-group="{e(name, quote=True)}"><td>{e(name)}</td>{cells}</tr>')
    parts = [f"<!doctype html><html><head><meta charset='utf-8'>{GENERATOR_META}<title>{e(report.title)}</title>",
             f"<style>{_CSS}</style></head><body>", f"<h1>{e(report.title)}</h1>"]
    parts += [f"<p class='note'>{e(n)}</p>" for n in report.notes]
    parts.append(f"<table id='summary'><thead><tr><th></th>{head}</tr></thead><tbody>{''.join(rows)}</tbody></table>")
    parts.append("<p class='note'>The same figures as <a href='results.json'>results.json</a>.</p>")
    if report.plots:
        parts.append("<h2>Plots</h2><div class='plots'>" + "".join(
            f"<a href='{_rel(p, out_dir)}'><img src='{_rel(p, out_dir)}' alt='{e(p.name)}'></a>" for p in report.plots)
            + "</div>")
    if report.episodes:
        figs = []
        for ep in report.episodes:
            img = (f"<a href='{_rel(ep.picture, out_dir)}'><img loading='lazy' src='{_rel(ep.picture, out_dir)}' "
                   f"alt='{e(ep.caption, quote=True)}'></a>") if ep.picture else "<div class='note'>(no picture)</div>"
            log = f" <a href='{_rel(ep.log, out_dir)}'>.rrd</a>" if ep.log else ""
            figs.append(f"<figure class='episode'>{img}<figcaption>{e(ep.caption)}: "
                        f"<span class='{e(ep.outcome)}'>{e(ep.outcome)}</span>{log}</figcaption></figure>")
        parts.append(f"<h2>Episodes ({len(report.episodes)})</h2><div class='episodes'>{''.join(figs)}</div>")
    parts.append("</body></html>")
    return "\n".join(parts)


def is_our_report(folder: Path) -> bool:
    """Whether ``folder`` holds a report written here (its index.html carries ``GENERATOR_META``)."""
    page = folder / "index.html"
    try:
        with page.open("r", encoding="utf-8", errors="replace") as f:
            return GENERATOR_META in f.read(4096)   # the marker is in the page's head
    except OSError:
        return False


def check_report_dir(path: str | Path, option: str, force: bool) -> Path:
    """``check_output_dir``, and refuse a folder that holds files but no earlier report of ours
    (a user's own index.html would be overwritten) unless ``force``."""
    folder = check_output_dir(path, option)
    if force or not folder.is_dir() or not any(folder.iterdir()) or is_our_report(folder):
        return folder
    raise InputError(f"{option} {folder}: the folder holds files and no earlier report of ours (its index.html "
                     "would be overwritten); give a new or empty folder, or --force")


def write(report: Report, out_dir: str | Path) -> Path:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return atomic_write_text(out_dir / "index.html", render(report, out_dir))


def vln_report(summary: dict, rows: list[dict], title: str, plots: list[Path]) -> Report:
    """``eval vln``: all / per robot / per target class, a thumbnail per episode (its log's picture)."""
    groups = [("all", "all", summary)]
    groups += [("robot", f"robot {k}", v) for k, v in summary["per_robot"].items()]
    groups += [("target", f"target {k}", v) for k, v in summary["per_target"].items()]
    episodes = []
    for r in rows:
        log = Path(r["log"]) if r.get("log") else None
        png = log.with_suffix(".png") if log is not None else None
        episodes.append(Episode(png if png is not None and png.is_file() else None,
                                log if log is not None and log.is_file() else None,
                                f"{r['robot']} room {r['room_seed']}, {r['target']}", r["outcome"]))
    return Report(title, VLN_COLUMNS, groups, plots, episodes, ["scorer: " + "; ".join(summary.get("scorer", []))])


def barn_report(summary: dict, rows: list[dict], title: str, robot: str, plot_dir: Path | None,
                plots: list[Path]) -> Report:
    """``eval barn``: the summary (one robot per run), a thumbnail per trial (its picture)."""
    episodes = []
    for r in rows:
        png = plot_dir / f"barn_{r['world']}_run{r['run']}.png" if plot_dir else None
        episodes.append(Episode(png if png is not None and png.is_file() else None, None,
                                f"world {r['world']} run {r['run']}, {r['time_s']:.1f} s", r["status"]))
    return Report(title, BARN_COLUMNS, [("all", "all", summary), ("robot", f"robot {robot}", summary)], plots,
                  episodes, ["metric_paper: T_opt = L / v_max (CeRLP Table II); metric_barn: T_opt = L / 2 m/s"])
