"""The results page, ``docs/results.md``, generated from the summary files in ``benchmarks/summaries/``.

An evaluation's JSON (``eval vln``, ``eval barn``, ``eval bodies``) holds one row per trial; what
is committed is its summary only, with the command that made it and the commit it was recorded
at, one file per headline row:

    python benchmarks/results_page.py add OUT.json --name barn_dwa_v0.5 --command "cerlp-vln eval barn ..." \\
        --label planner=DWA [--label weights=v2 ...]
    python benchmarks/results_page.py render            # rewrites docs/results.md and the README's table
    python benchmarks/results_page.py render --check    # exit 1 if either is not what render writes

``tests/test_results_page.py`` runs the check, so a summary added without re-rendering fails CI.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SUMMARIES = REPO / "benchmarks" / "summaries"
PAGE = REPO / "docs" / "results.md"
README = REPO / "README.md"
# The README's headline table lies between these two lines, written by ``render`` (never by hand).
README_BEGIN, README_END = "<!-- headline table: benchmarks/results_page.py render -->", "<!-- end of headline table -->"

_BARN_CONFIG = ("planner", "robot", "v_max", "seed", "sensor", "depth", "safety", "pedestrians",
                "pedestrian_behaviour", "runs")


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def _commit_of(path: Path) -> str:
    """The commit that added ``path`` to git, else HEAD (a fresh result)."""
    def git(*args: str) -> str:
        res = subprocess.run(["git", *args], cwd=REPO, capture_output=True, text=True, check=False)
        return res.stdout.strip()
    return git("log", "--diff-filter=A", "--format=%h", "-1", "--", str(path)) or git("rev-parse", "--short", "HEAD")


def summarize(result: dict, name: str, command: str, labels: dict[str, str], commit: str) -> dict:
    """A summary file's content: the evaluation's aggregates, never its per-trial rows."""
    out = {"name": name, "command": command, "commit": commit, "labels": labels}
    if "episodes" in result and "summary" in result and "goal_reach" in result["summary"]:   # eval vln
        seeds = sorted({e["room_seed"] for e in result["episodes"]})
        kinds = {e.get("scene_kind", "room") for e in result["episodes"]}
        keep = ("episodes", "goal_reach", "spl", "cr", "to", "wrong_object", "per_robot", "causes", "scorer", "safety",
                "errand")
        out.update(section="vln", scenes=f"{'apartments' if kinds == {'apartment'} else 'rooms'} {seeds[0]}-{seeds[-1]}",
                   planners=sorted({e["planner"] for e in result["episodes"]}),
                   summary={k: result["summary"][k] for k in keep if k in result["summary"]})
    elif "trials" in result:                                                                 # eval barn
        cfg = result["config"]
        out.update(section="barn", worlds=len(set(cfg["worlds"])), summary=result["summary"],
                   config={k: cfg.get(k) for k in _BARN_CONFIG})
    elif "rows" in result and "title" in result:                                             # bench figures
        out.update(section="measured", title=result["title"], rows=result["rows"])
    elif "results" in result:                                                                # eval bodies
        out.update(section="bodies", worlds=result["config"]["worlds"], episodes=result["config"]["episodes"],
                   results=[{k: v for k, v in r.items() if k != "episodes"} for r in result["results"]])
    else:
        raise SystemExit(f"{name}: not an eval vln / barn / bodies JSON")
    return out


def _vln_table(rows: list[dict]) -> list[str]:
    lines = ["| scenes | robot | planner | high level | episodes | reach | SPL | collision | timeout | wrong object | command |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in rows:
        for i, (robot, r) in enumerate(s["summary"]["per_robot"].items()):
            lab, command = s["labels"], f"`{s['command']}`" if i == 0 else "(the same run)"
            lines.append(f"| {s['scenes']} | {robot.upper()} | {lab.get('planner', '')} | {lab.get('high_level', 'default')} "
                         f"| {r['episodes']} | {_pct(r['goal_reach'])} | {r['spl']:.3f} | {_pct(r['cr'])} | {_pct(r['to'])} "
                         f"| {_pct(r['wrong_object'])} | {command} |")
    return lines


def _errand_table(rows: list[dict]) -> list[str]:
    lines = ["| scenes | robot | targets | episodes | every target | target 1 | target 2 | SPL | collision "
             "| 2nd seen on the way: reached, time | 2nd not seen: reached, time | command |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in rows:
        m, e = s["summary"], s["summary"]["errand"]
        seen, unseen = e["second_target"]["seen on the way"], e["second_target"]["not seen"]

        def split(v: dict) -> str:
            return f"{v['episodes']}: {_pct(v['reached'])}, {v['time_s']:.1f} s" if v["episodes"] else "-"
        robot = ", ".join(r.upper() for r in m["per_robot"])
        lines.append(f"| {s['scenes']} | {robot} | {len(e['per_leg'])} | {e['episodes']} | {_pct(e['every_target'])} "
                     f"| {_pct(e['per_leg'][0]['reached'])} | {_pct(e['per_leg'][1]['reached'])} | {m['spl']:.3f} "
                     f"| {_pct(m['cr'])} | {split(seen)} | {split(unseen)} | `{s['command']}` |")
    return lines


def _barn_table(rows: list[dict]) -> list[str]:
    lines = ["| worlds x runs | planner | v_max | sensor | safety | people | SR | CR | TO | metric_paper | metric_barn | command |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for s in rows:
        c, m = s["config"], s["summary"]
        people = f"{c['pedestrians']} {c.get('pedestrian_behaviour') or ''}".strip() if c.get("pedestrians") else "-"
        lines.append(f"| {s['worlds']} x {c['runs']} | {s['labels'].get('planner', c['planner'])} | {c['v_max']} "
                     f"| {c['sensor']} | {'on' if c.get('safety') else 'off'} | {people} | {_pct(m['sr'])} | {_pct(m['cr'])} "
                     f"| {_pct(m['to'])} | {m['metric_paper']:.3f} | {m['metric_barn']:.3f} | `{s['command']}` |")
    return lines


def _bodies_table(s: dict) -> list[str]:
    by = {(r["robot"], r["planner"]): r for r in s["results"]}
    robots = list(dict.fromkeys(r["robot"] for r in s["results"]))
    lines = [f"{s['worlds'].capitalize()} worlds, {s['episodes']} episodes per robot and planner "
             f"(`{s['command']}`; DCLP: {s['labels'].get('planner', 'DCLP')}); success / collision:", "",
             "| robot | " + " | ".join(robots) + " |", "|---|" + "---|" * len(robots)]
    for planner in ("dclp", "dwa"):
        cells = [f"{_pct(by[(r, planner)]['success'])} / {_pct(by[(r, planner)]['collision'])}" if (r, planner) in by
                 else "" for r in robots]
        lines.append(f"| {planner.upper()} | " + " | ".join(cells) + " |")
    return lines


def render(summaries: list[dict]) -> str:
    intro = (REPO / "benchmarks" / "results_intro.md").read_text().rstrip()
    sections = {"vln": [], "errand": [], "barn": [], "bodies": [], "measured": []}
    for s in sorted(summaries, key=lambda s: s.get("order", 0)):
        sections["errand" if "errand" in s.get("summary", {}) else s["section"]].append(s)
    out = [intro, "", "## Vision-language navigation", "",
           "Oracle scorer (PRIVILEGED: the renderer's segmentation), simulated depth (ground truth through a hidden "
           "affine map and noise, not a depth model), safety layer on, 90 s per episode.", ""]
    out += _vln_table(sections["vln"])
    if sections["errand"]:
        out += ["", "### Errands: several targets in order (`eval vln --targets N`)", "",
                "One instruction per episode, \"find a chair, then a sofa\": the episode's class, then other classes "
                "its scene holds (seeded); every target reached counts as reached, SPL is over the shortest path "
                "through the targets in order, 90 s for the whole errand. The second target's leg (in the episodes "
                "whose first target was reached: how many, how often reached, its mean time) is split by whether "
                "it was seen (best score over s_turn) on the way to the first.", ""]
        out += _errand_table(sections["errand"])
    out += ["", "## BARN", "",
            "Jackal in this project's 2D simulator (perfect odometry, exact collision at 10 Hz, 360-beam lidar: easier "
            "than the paper's Gazebo, so compare rows here with each other, not with the paper's Table II). "
            "metric_paper: T_opt = L / v_max; metric_barn: T_opt = L / 2 m/s.", ""]
    out += _barn_table(sections["barn"])
    out += ["", "## Robots of every size (`eval bodies`)", ""]
    for s in sections["bodies"]:
        out += _bodies_table(s) + [""]
    for s in sections["measured"]:
        out += [f"## {s['title']}", "", "| what | figure | command |", "|---|---|---|"]
        out += [f"| {what} | {figure} | `{command}` |" for what, figure, command in s["rows"]] + [""]
    out += ["## Where each row comes from", "",
            "Each row is one file in `benchmarks/summaries/` (the evaluation's aggregates, its command, the commit "
            "that recorded it); the per-trial rows are not kept in git: rerun the command to get them.", "",
            "| summary | commit |", "|---|---|"]
    out += [f"| `{s['name']}.json` | {s['commit']} |" for s in sorted(summaries, key=lambda s: s["name"])]
    return "\n".join(out).rstrip() + "\n"


def headline(summaries: list[dict]) -> list[str]:
    """The README's table: VLN reach, BARN and bodies, DCLP (shipped) beside DWA, each row's command."""
    by = {s["name"]: s for s in summaries}

    def vln(name: str) -> str:
        r = by[name]["summary"]
        return f"{_pct(r['goal_reach'])} / {r['spl']:.3f}"

    def barn(name: str) -> str:
        m = by[name]["summary"]
        return f"{_pct(m['sr'])} / {_pct(m['cr'])}"

    def commands(dclp: str, dwa: str) -> str:
        a, b = by[dclp]["command"], by[dwa]["command"]
        return f"`{a} [--planner dwa]`" if b == f"{a} --planner dwa" else f"`{a}`; DWA: `{b}`"

    def span(values) -> str:
        lo, hi = min(values), max(values)
        return _pct(lo) if lo == hi else f"{100 * lo:.1f}-{_pct(hi)}"

    bodies = by["bodies_procedural"]
    success = {p: [r["success"] for r in bodies["results"] if r["planner"] == p] for p in ("dclp", "dwa")}
    others = by["vln_rooms_dmr2-7_dclp"]["summary"]["per_robot"]
    dwa_barn = by["barn_dwa_v0.5"]
    return ["| what | DCLP (shipped) | DWA | command |", "|---|---|---|---|",
            f"| VLN, DMR1, rooms 0-99: reach / SPL | {vln('vln_rooms_dmr1_dclp')} | {vln('vln_rooms_dmr1_dwa')} "
            f"| {commands('vln_rooms_dmr1_dclp', 'vln_rooms_dmr1_dwa')} |",
            f"| VLN, DMR1, apartments 0-49: reach / SPL | {vln('vln_apartments_dmr1_dclp')} "
            f"| {vln('vln_apartments_dmr1_dwa')} | {commands('vln_apartments_dmr1_dclp', 'vln_apartments_dmr1_dwa')} |",
            f"| VLN, DMR1, rooms 0-99, two targets in order: every target | "
            f"{_pct(by['vln_errands_rooms_dmr1_dclp']['summary']['errand']['every_target'])} | "
            f"| `{by['vln_errands_rooms_dmr1_dclp']['command']}` |",
            f"| VLN, DMR2-DMR7, rooms 0-29: reach | {span([r['goal_reach'] for r in others.values()])} | "
            f"| `{by['vln_rooms_dmr2-7_dclp']['command']}` |",
            f"| BARN, Jackal, 250 worlds, v_max 0.5, raw: SR / CR | {barn('barn_dclp_v1_v0.5')} "
            f"| {barn('barn_dwa_v0.5')} (`--runs {dwa_barn['config']['runs']}`) "
            f"| {commands('barn_dclp_v1_v0.5', 'barn_dwa_v0.5')} |",
            f"| {len(success['dclp'])} robots, procedural worlds, point to point: success | {span(success['dclp'])} "
            f"(`weights={bodies['labels'].get('planner', 'v1')}`) | {span(success['dwa'])} | `{bodies['command']}` |"]


def readme_with(summaries: list[dict], text: str) -> str:
    """``text`` (the README) with its headline table rewritten from ``summaries``."""
    begin, end = text.index(README_BEGIN), text.index(README_END)
    return text[:begin] + README_BEGIN + "\n" + "\n".join(headline(summaries)) + "\n" + text[end:]


def load_summaries(folder: Path = SUMMARIES) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted(folder.glob("*.json"))]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="what", required=True)
    a = sub.add_parser("add", help="summarize an evaluation JSON into benchmarks/summaries/NAME.json")
    a.add_argument("result", type=Path)
    a.add_argument("--name", required=True)
    a.add_argument("--command", required=True, help="the command that made RESULT")
    a.add_argument("--label", action="append", default=[], metavar="KEY=VALUE", help="planner=, high_level=")
    a.add_argument("--order", type=int, default=0, help="position among the rows of its table")
    a.add_argument("--commit", default=None, help="default: the commit that added RESULT to git, else HEAD")
    r = sub.add_parser("render", help="write docs/results.md from the summaries")
    r.add_argument("--check", action="store_true", help="only compare; exit 1 if the page is stale")
    args = p.parse_args(argv)
    if args.what == "add":
        labels = dict(item.split("=", 1) for item in args.label)
        summary = summarize(json.loads(args.result.read_text()), args.name, args.command, labels,
                            args.commit or _commit_of(args.result))
        summary["order"] = args.order
        SUMMARIES.mkdir(exist_ok=True)
        (SUMMARIES / f"{args.name}.json").write_text(json.dumps(summary, indent=1) + "\n")
        return 0
    summaries = load_summaries()
    outputs = {PAGE: render(summaries), README: readme_with(summaries, README.read_text())}
    if args.check:
        stale = [path for path, text in outputs.items() if path.read_text() != text]
        for path in stale:
            print(f"{path}: stale; run python benchmarks/results_page.py render", file=sys.stderr)
        return 1 if stale else 0
    for path, text in outputs.items():
        path.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
