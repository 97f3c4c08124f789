"""Goal-reach evaluation of the VLN application over seeded scenes (``cerlp-vln eval vln``).

Episode k of a run with seed S: scene seed S + k (of the run's scene kind: room or apartment),
target class TARGETS[k % 6], instruction "find a <target>", one episode per robot. With
``targets`` N > 1 the instruction is an errand: that class, then N - 1 other classes the scene
holds (drawn in an order seeded by the scene), "find a chair, then a sofa"; the episode is
reached when every target is, and its SPL is over the shortest path through them in order. Rows are appended to a JSONL file as they finish
(a crash or Ctrl-C keeps what was done); the summary is written atomically at the end.
"""

from __future__ import annotations

import math
import textwrap
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from cerlp_vln.config import non_negative
from cerlp_vln.evaluation.failures import CAUSES
from cerlp_vln.sim.scenes import SCENE_KINDS

TARGETS = ("chair", "sofa", "table", "potted plant", "traffic cone", "box")
OUTCOMES = ("reached", "wrong_object", "collision", "timeout")


@dataclass(frozen=True)
class EpisodeSpec:
    robot: str
    room_seed: int
    target: str
    planner: str = "dclp"
    scorer: str = "oracle"
    depth: str = "simulated"
    policy: str | None = None        # None: the VLN config's
    vln_config: str = "default"
    max_time_s: float = 90.0
    log_dir: str | None = None
    clip_weights: str | None = None
    safety: str | None = "default"   # safety config name (None: off)
    scene_kind: str = "room"         # room | apartment (sim/scenes.py)
    scan_width: int | str | None = "auto"   # EpisodeConfig.scan_width: px, "auto" or None (the render width)
    pedestrians: int = 0             # EpisodeConfig.pedestrians: people stepping into the robot's way
    pedestrian_behaviour: str = "yielding"   # EpisodeConfig.pedestrian_behaviour
    planner_overrides: tuple[str, ...] = ()   # --planner-set KEY=VALUE (e.g. weights=runs/x/policy.pt)
    targets: int = 1                 # classes per episode, in order (an errand): ``target`` first
    decisions: str = "lockstep"      # app.navigator.DecisionTiming.mode
    decision_latency_s: float | None = None   # ... its latency_s (async; None: measured)

    @property
    def instruction(self) -> str:
        return f"find a {self.target}"


def errand_classes(room, first: str, n: int, room_seed: int) -> tuple[str, ...]:
    """``first``, then up to n - 1 other target classes the scene holds, in an order seeded by the
    scene (fewer where it holds fewer)."""
    held = [t for t in TARGETS if t != first and t in set(room.world.labels)]
    rng = np.random.default_rng([room_seed, 33])
    return (first, *(held[i] for i in rng.permutation(len(held))[: n - 1]))


def errand_instruction(classes: tuple[str, ...]) -> str:
    return "find a " + ", then a ".join(classes)


def _errand(spec: EpisodeSpec, scene, body_width_m: float) -> tuple[tuple[str, ...], str]:
    """The episode's target classes and its instruction (one target: the spec's own)."""
    if spec.targets == 1:
        return (spec.target,), spec.instruction
    from cerlp_vln.sim.scenes import generate

    classes = errand_classes(generate(scene, spec.target, body_width_m), spec.target, spec.targets, spec.room_seed)
    return classes, errand_instruction(classes)


def episode_specs(episodes: int, seed: int, robots: list[str], **kw) -> list[EpisodeSpec]:
    """The episodes of a run, after checking what can be checked without running one (counts,
    seed, time, robots, planner, depth, VLN config), so a bad input fails before any episode."""
    from cerlp_vln.app.assembly import GROUND_TRUTH
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.errors import InputError
    from cerlp_vln.perception.depth import DEPTH_MODELS
    from cerlp_vln.planning import list_planners
    from cerlp_vln.vln.config import load_vln_config

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise InputError(f"--episodes must be an integer >= 1, got {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InputError(f"--seed must be an integer >= 0 (room seeds are), got {seed!r}")
    max_time = kw.get("max_time_s", 90.0)
    if not (isinstance(max_time, (int, float)) and math.isfinite(max_time) and max_time > 0):
        raise InputError(f"--max-time must be a finite number > 0, got {max_time!r}")
    if not robots:
        raise InputError("--robot: no robot given")
    from cerlp_vln.evaluation.resumable import check_trial_count

    check_trial_count(episodes * len(robots), f"--episodes {episodes} x {len(robots)} robots")
    for r in robots:
        if not load_embodiment(r).cameras:
            raise InputError(f"--robot {r}: the robot has no cameras; a VLN episode needs one")
    planner = kw.get("planner", "dclp")
    if planner not in list_planners():
        raise InputError(f"--planner {planner!r}: unknown (known: {', '.join(list_planners())})")
    overrides = tuple(kw.get("planner_overrides", ()))
    if overrides:
        from cerlp_vln.config import overrides_blamed
        from cerlp_vln.planning import make_planner

        with overrides_blamed(overrides, "--planner-set"):
            make_planner(planner, overrides)   # a bad key or weights file fails here
    depth = kw.get("depth", "simulated")
    if depth != GROUND_TRUTH and depth not in DEPTH_MODELS and "/" not in depth and not Path(depth).expanduser().exists():
        raise InputError(f"--depth {depth!r}: not {GROUND_TRUTH}, a known depth model ({', '.join(DEPTH_MODELS)}) "
                         "or a checkpoint folder")
    people = kw.get("pedestrians", 0)
    if isinstance(people, bool) or not isinstance(people, int) or not 0 <= people <= 32:
        raise InputError(f"--pedestrians must be an integer in 0..32, got {people!r}")
    from cerlp_vln.sim.yielding import check_behaviour

    check_behaviour(kw.get("pedestrian_behaviour", "yielding"))
    if kw.get("scene_kind", "room") not in SCENE_KINDS:
        raise InputError(f"--scene-kind {kw['scene_kind']!r}: not one of {', '.join(SCENE_KINDS)}")
    policy = kw.get("policy")
    load_vln_config(kw.get("vln_config", "default"), [f"policy={policy}"] if policy else [])
    n = kw.get("targets", 1)
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= len(TARGETS):
        raise InputError(f"--targets {n!r}: must be an integer within 1-{len(TARGETS)}")
    return [EpisodeSpec(r, seed + k, TARGETS[k % len(TARGETS)], **kw) for r in robots for k in range(episodes)]


def shortest_to_target(room, target: str, width_m: float, reach_m: float) -> float:
    """Shortest collision-free path from the scene's start to within ``reach_m`` of a target object
    (through doorways in an apartment: the walls are obstacles, the openings free space)."""
    from cerlp_vln.sim.shortest_path import shortest_path_m

    return shortest_path_m(room.world, np.asarray(room.start_pose[:2]), _within(room, target, reach_m),
                           radius_m=width_m / 2.0)


def shortest_errand(room, targets: tuple[str, ...], width_m: float, reach_m: float) -> float:
    """Shortest collision-free path from the scene's start to within ``reach_m`` of an object of
    each target class in turn (``sim.shortest_path.errand_shortest_m``)."""
    from cerlp_vln.sim.shortest_path import errand_shortest_m

    return errand_shortest_m(room.world, np.asarray(room.start_pose[:2]), [_within(room, t, reach_m) for t in targets],
                             radius_m=width_m / 2.0)


def _within(room, target: str, reach_m: float):
    """points (n, 2) -> (n,) bool: within ``reach_m`` of an object of class ``target``."""
    from cerlp_vln.sim.shortest_path import clearance_m
    from cerlp_vln.sim.world_spec import WorldSpec

    w = room.world
    labels = np.asarray(w.labels)
    nc = len(w.circles)
    tgt = WorldSpec(circles=w.circles[labels[:nc] == target], boxes=w.boxes[labels[nc:] == target])
    return lambda p: clearance_m(tgt, p) <= reach_m


_NAV_CACHE: dict = {}


def run_one(spec: EpisodeSpec) -> dict:
    """One episode in this process (navigators are cached per robot/planner/scorer/depth)."""
    from cerlp_vln.app.assembly import sim_navigator, sim_scorer
    from cerlp_vln.app.episode import EpisodeConfig, run_vln_episode, scaled_embodiment
    from cerlp_vln.app.navigator import DecisionTiming
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.evaluation.failures import episode_features, failure_cause
    from cerlp_vln.sim.scenes import SceneConfig
    from cerlp_vln.vln.config import load_vln_config

    cfg = EpisodeConfig(max_time_s=spec.max_time_s, scan_width=spec.scan_width, pedestrians=spec.pedestrians,
                        pedestrian_behaviour=spec.pedestrian_behaviour)
    key = (spec.robot, spec.planner, spec.planner_overrides, spec.scorer, spec.depth, spec.policy, spec.vln_config,
           spec.safety, spec.decisions, spec.decision_latency_s)
    if key not in _NAV_CACHE:
        emb = scaled_embodiment(load_embodiment(spec.robot), cfg.render_width)
        vln_cfg = load_vln_config(spec.vln_config, [f"policy={spec.policy}"] if spec.policy else [])
        scorer, _ = sim_scorer(spec.scorer, vln_cfg, spec.clip_weights)
        nav, depth_label = sim_navigator(emb, spec.planner, spec.depth, scorer, vln_cfg, safety=spec.safety,
                                         planner_overrides=spec.planner_overrides,
                                         decisions=DecisionTiming(spec.decisions, spec.decision_latency_s))
        _NAV_CACHE[key] = (emb, nav, scorer.label, depth_label, vln_cfg)
    emb, nav, scorer_label, depth_label, vln_cfg = _NAV_CACHE[key]
    nav.reset()
    scene = SceneConfig(kind=spec.scene_kind, seed=spec.room_seed)
    classes, instruction = _errand(spec, scene, emb.body.width)
    recorder = None
    if spec.log_dir:
        from cerlp_vln.app.recorder import EpisodeRecorder, log_path

        name = spec.room_seed if spec.scene_kind == "room" else f"{spec.scene_kind}-{spec.room_seed}"
        recorder = EpisodeRecorder(log_path(spec.log_dir, "eval", emb.name, name), emb,
                                   {**asdict(spec), "scorer": scorer_label, "depth": depth_label,
                                    "episode": cfg, "vln": vln_cfg}, instruction)
    res = run_vln_episode(instruction, scene, emb, nav, cfg, recorder, scorer_label)
    room = res.room
    shortest = (shortest_to_target(room, spec.target, emb.body.width, cfg.reach_m) if spec.targets == 1 else
                shortest_errand(room, classes, emb.body.width, cfg.reach_m))
    row = row_of(asdict(spec), res.summary.to_dict(), shortest, res.wall_time_s, scorer_label, depth_label, room)
    # The cause is read from the leg that failed (an errand's decisions then scored its target).
    leg = next((k for k, t in enumerate(res.summary.targets) if t["outcome"] != "reached"), 0)
    t0 = sum(t["time_s"] for t in res.summary.targets[:leg])
    since = res.decisions[:, 0] >= t0 - 1e-9
    features = episode_features(res.decisions[since, 0], res.decisions[since, 1], res.poses, room.world, classes[leg],
                                nav.high_level.cfg.rules.s_turn, cfg)
    if spec.targets > 1:
        row.update(instruction=instruction, targets=[dict(t) for t in res.summary.targets],
                   failed_target=None if res.summary.outcome == "reached" else leg + 1,
                   seen_before=[bool(v > nav.high_level.cfg.rules.s_turn) for v in nav.high_level.seen_ahead])
    row = {**row, "safety": spec.safety, "recoveries": res.extra.get("recoveries", 0),
           "cause": failure_cause(res.summary.outcome, features), **features}
    if spec.scan_width is not None:
        row["scan_width"] = spec.scan_width
    if spec.planner_overrides:
        row["planner_overrides"] = list(spec.planner_overrides)
    if spec.decisions != "lockstep":
        row.update(decisions=spec.decisions, decision_latency_s=spec.decision_latency_s)
    if spec.pedestrians:
        row.update(pedestrians=res.extra["pedestrians"], pedestrian_behaviour=spec.pedestrian_behaviour,
                   hit=res.extra["hit"])
    return row


def row_of(spec: dict, summary: dict, shortest_m: float, wall_s: float, scorer_label: str, depth_label: str,
           room=None) -> dict:
    """One episode's row; ``room`` (the scene) adds its kind and whether the target was in another
    room than the start (``target_elsewhere``, apartments)."""
    success = summary["outcome"] == "reached"
    p = summary["path_length_m"]
    spl = float(success) * shortest_m / max(p, shortest_m) if math.isfinite(shortest_m) and shortest_m > 0 else float(success)
    return {"robot": spec["robot"], "room_seed": spec["room_seed"], "target": spec["target"],
            "planner": spec["planner"], "policy": spec.get("policy") or spec.get("vln_config", "default"),
            "outcome": summary["outcome"],
            "steps": summary["steps"], "sim_time_s": summary["sim_time_s"], "path_length_m": p,
            "shortest_m": round(shortest_m, 3) if math.isfinite(shortest_m) else None, "spl": round(spl, 4),
            "wall_s": round(wall_s, 2), "scorer": scorer_label, "depth": depth_label, "log": summary.get("log", ""),
            "scene_kind": getattr(room, "kind", "room"),
            "target_elsewhere": None if room is None else room.start_room not in room.target_rooms}


def summarize(rows: list[dict]) -> dict:
    def rates(rs: list[dict]) -> dict:
        n = len(rs)
        out = {"episodes": n}
        if not n:
            return out
        out["goal_reach"] = sum(r["outcome"] == "reached" for r in rs) / n
        out["spl"] = float(np.mean([r["spl"] for r in rs]))
        out["cr"] = sum(r["outcome"] == "collision" for r in rs) / n
        out["to"] = sum(r["outcome"] == "timeout" for r in rs) / n
        out["wrong_object"] = sum(r["outcome"] == "wrong_object" for r in rs) / n
        out["with_recovery"] = sum(r.get("recoveries", 0) > 0 for r in rs)   # episodes (count)
        if any("hit" in r for r in rs):     # with pedestrians: whom the robot ran into
            out["cr_person"] = sum(r.get("hit") == "person" for r in rs) / n
            out["cr_scene"] = sum(r["outcome"] == "collision" and r.get("hit") != "person" for r in rs) / n
        return out

    s = rates(rows)
    s["per_robot"] = {r: rates([x for x in rows if x["robot"] == r]) for r in sorted({x["robot"] for x in rows})}
    s["per_target"] = {t: rates([x for x in rows if x["target"] == t]) for t in TARGETS if any(x["target"] == t for x in rows)}
    if any(x.get("scene_kind") == "apartment" for x in rows):
        # Apartments: is a target in another room than the start (to be found beyond a doorway) harder?
        s["per_start"] = {name: rates([x for x in rows if x.get("target_elsewhere") is flag])
                          for name, flag in (("target: other", True), ("target: start", False))}
    if all("cause" in x for x in rows):   # rows rebuilt from logs have no decision trace
        from cerlp_vln.evaluation.failures import cause_table

        s["causes"] = cause_table(rows)
    errands = [x for x in rows if len(x.get("targets") or ()) > 1]
    if errands:
        s["errand"] = errand_summary(errands)
    s["scorer"] = sorted({x["scorer"] for x in rows})
    s["safety"] = sorted({str(x.get("safety")) for x in rows})
    return s


def errand_summary(rows: list[dict]) -> dict:
    """What the errands' rows say per target: per position k in the instruction, how often target
    k was reached and how the rest ended; per class, how often it was reached where it was sought;
    and the second target's leg split by whether it was seen on the way to the first (its best
    score then above ``s_turn``)."""
    from cerlp_vln.app.records import summary_targets

    legs = [summary_targets(r["targets"], f"row of room {r.get('room_seed')}") for r in rows]
    seen = [list(r.get("seen_before") or []) for r in rows]
    n = len(rows)
    per_leg = []
    for k in range(max(len(t) for t in legs)):
        ends = [t[k]["outcome"] for t in legs if len(t) > k]
        per_leg.append({"reached": ends.count("reached") / n,
                        "outcomes": {o: ends.count(o) for o in (*OUTCOMES, "skipped") if ends.count(o)}})
    per_class: dict[str, list[bool]] = {}
    for t in legs:
        for row in t:
            if row["outcome"] != "skipped":
                per_class.setdefault(str(row["class"]), []).append(row["outcome"] == "reached")
    split = {}
    for name, flag in (("seen on the way", True), ("not seen", False)):
        second = [t[1] for t, v in zip(legs, seen) if len(t) > 1 and t[0]["outcome"] == "reached"
                  and len(v) > 1 and v[1] is flag]
        done = [row for row in second if row["outcome"] == "reached"]
        split[name] = {"episodes": len(second), "reached": len(done) / len(second) if second else None,
                       "time_s": float(np.mean([r["time_s"] for r in done])) if done else None,
                       "path_m": float(np.mean([r["path_m"] for r in done])) if done else None}
    causes: dict[str, dict[str, int]] = {}   # target k (1-based) that failed -> its cause -> episodes
    for r in rows:
        if r.get("failed_target") and r.get("cause"):
            by = causes.setdefault(str(r["failed_target"]), {})
            by[r["cause"]] = by.get(r["cause"], 0) + 1
    return {"episodes": n, "every_target": sum(all(r["outcome"] == "reached" for r in t) for t in legs) / n,
            "per_leg": per_leg, "per_class": {c: sum(v) / len(v) for c, v in per_class.items()},
            "second_target": split, "causes_by_target": causes}


def format_table(summary: dict, title: str) -> str:
    lines = [title, f"  {'':<14} {'episodes':>8} {'reach':>7} {'SPL':>6} {'coll':>6} {'timeout':>8} {'wrong':>6}"]

    def line(name: str, s: dict) -> str:
        if not s.get("episodes"):
            return f"  {name:<14} {0:>8}"
        return (f"  {name:<14} {s['episodes']:>8} {s['goal_reach']:>7.1%} {s['spl']:>6.3f} {s['cr']:>6.1%} "
                f"{s['to']:>8.1%} {s['wrong_object']:>6.1%}")

    lines.append(line("all", summary))
    for k, v in summary["per_robot"].items():
        lines.append(line(f"robot {k}", v))
    for k, v in summary["per_target"].items():
        lines.append(line(k, v))
    for k, v in summary.get("per_start", {}).items():
        lines.append(line(k, v))
    if "cr_person" in summary:
        lines.append(f"  collisions: {summary['cr_person']:.1%} with people, {summary['cr_scene']:.1%} with the scene")
    if "causes" in summary:
        lines.append("  causes: " + ", ".join(f"{k} {v}" for k, v in summary["causes"].items() if v))
    if "errand" in summary:
        e = summary["errand"]
        lines.append(f"  every target reached: {e['every_target']:.1%} of {e['episodes']} errands")
        for k, leg in enumerate(e["per_leg"], start=1):
            why = e["causes_by_target"].get(str(k), {})
            lines.append(f"  target {k}: reached {leg['reached']:.1%} ("
                         + ", ".join(f"{o} {c}" for o, c in leg["outcomes"].items()) + ")"
                         + ("; failed: " + ", ".join(f"{c} {v}" for c, v in why.items()) if why else ""))
        for name, v in e["second_target"].items():
            if v["episodes"]:
                lines.append(f"  target 2, {name}: {v['episodes']} episodes, reached {v['reached']:.1%}"
                             + (f", {v['time_s']:.1f} s, {v['path_m']:.2f} m" if v["time_s"] is not None else ""))
    lines.append("  scorer: " + "; ".join(summary["scorer"]))
    return "\n".join(lines)


def plot_summary(summary: dict, out: str | Path, title: str) -> Path:
    from cerlp_vln.plots import _pyplot

    plt = _pyplot()
    robots = list(summary["per_robot"])
    width_in = max(5, 1.1 * len(robots) + 2)
    fig, ax = plt.subplots(figsize=(width_in, 3.8))
    bottom = np.zeros(len(robots))
    colours = {"reached": "#27ae60", "wrong_object": "#f39c12", "collision": "#c0392b", "timeout": "#7f8c8d"}
    keys = {"reached": "goal_reach", "wrong_object": "wrong_object", "collision": "cr", "timeout": "to"}
    for outcome in OUTCOMES:
        vals = np.array([summary["per_robot"][r].get(keys[outcome], 0.0) for r in robots])
        ax.bar(robots, vals, bottom=bottom, color=colours[outcome], label=outcome)
        bottom += vals
    ax.set_ylim(0, 1)
    ax.set_ylabel("fraction of episodes")
    # A long title is wrapped to the figure's width (~15 characters per inch at 8 pt), not cut off.
    ax.set_title(textwrap.fill(title, width=int(15 * width_in)), fontsize=8)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
    return out


def config_of(specs: list[EpisodeSpec]) -> dict:
    """What every episode of a run shares (its rows file's header; ``--resume`` checks it)."""
    d = asdict(specs[0])
    for k in ("robot", "room_seed", "target", "log_dir"):
        d.pop(k)
    # The header of a run with the defaults added since (one target, lockstep) is as it was before them.
    for key, default in (("targets", 1), ("decisions", "lockstep"), ("decision_latency_s", None)):
        if d[key] == default:
            d.pop(key)
    return d


@dataclass(frozen=True)
class VlnRow:
    """What ``summarize``, the table and the report read of an episode's row (``row_of`` and
    ``run_one``): ``--resume`` checks every row of a rows file against it (``resumable.check_row``),
    so a forged ``spl: 1e308`` or a row lacking a key is named, not averaged."""

    robot: str
    room_seed: int = field(metadata=non_negative())
    target: str = field(metadata={"choices": TARGETS})
    outcome: str = field(metadata={"choices": OUTCOMES})
    steps: int = field(metadata=non_negative())
    sim_time_s: float = field(metadata=non_negative())
    path_length_m: float = field(metadata=non_negative())
    spl: float = field(metadata=non_negative(max=1.0))
    scorer: str
    shortest_m: float | None = field(default=None, metadata=non_negative())
    log: str = ""
    scene_kind: str = field(default="room", metadata={"choices": SCENE_KINDS})
    target_elsewhere: bool | None = None
    recoveries: int = field(default=0, metadata=non_negative())
    hit: str = field(default="", metadata={"choices": ("", "scene", "person")})
    cause: str | None = field(default=None, metadata={"choices": (None, *CAUSES)})


def key_of_spec(s: EpisodeSpec) -> tuple:
    return (s.robot, s.room_seed, s.target)


def key_of_row(r: dict) -> tuple:
    return (r["robot"], r["room_seed"], r["target"])


def run_all(specs: list[EpisodeSpec], workers: int, rows_path: Path | None, progress: bool,
            backend=None, resume: bool = False) -> list[dict]:
    """Every episode's row in spec order (``backends.Backend``: this process, a spawned pool, or
    Ray), each appended to ``rows_path`` as it finishes; ``resume`` runs only those not there."""
    from cerlp_vln.evaluation.backends import Backend
    from cerlp_vln.evaluation.resumable import run_resumable

    return run_resumable(run_one, specs, key_of_spec, key_of_row, rows_path, "eval vln", config_of(specs),
                         backend or Backend("local", workers), resume, progress, "episodes", VlnRow)


def rows_from_logs(log_dir: str | Path) -> list[dict]:
    """The same rows from logged episodes alone (eval vln --logs DIR)."""
    from cerlp_vln.app.replay_log import read_episode, require_episode, summarize as summarize_log
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.errors import InputError
    from cerlp_vln.sim.scenes import scene_from_document

    paths = sorted(Path(log_dir).glob("*.rrd"))
    if not paths:
        raise InputError(f"--logs {log_dir}: no .rrd files")
    rows = []
    for p in paths:
        log = require_episode(read_episode(p), scene=True)
        scene = log.scene
        room = scene_from_document(scene, str(p))
        s = summarize_log(log).to_dict()
        robot = log.config.get("robot", "?")
        reach = log.config.get("episode", {}).get("reach_m", 1.0)
        shortest = shortest_to_target(room, scene["target"], load_embodiment(robot).body.width, reach)
        spec = {"robot": robot, "room_seed": scene["room_seed"], "target": scene["target"],
                "planner": log.config.get("planner", "?"), "policy": log.config.get("policy", "paper")}
        rows.append(row_of(spec, s, shortest, 0.0, s["scorer"], str(log.config.get("depth", "?")), room))
    return rows


def draw_missing_pictures(rows: list[dict]) -> None:
    """The episode picture beside every logged episode of ``rows`` that has none (older logs)."""
    from cerlp_vln.app.episode_picture import draw_episode
    from cerlp_vln.app.replay_log import read_episode, trace_of

    for r in rows:
        log = Path(r.get("log") or "")
        if log.suffix == ".rrd" and log.is_file() and not log.with_suffix(".png").is_file():
            draw_episode(trace_of(read_episode(log)), log.with_suffix(".png"))
