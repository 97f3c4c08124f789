"""``cerlp-vln replay``: summarise a logged episode from the file alone, or re-score its decisions."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cerlp_vln.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay", help="summarise a logged episode (.rrd); --rescore re-runs its high level",
                       description="Read an episode's rerun recording back (a log cut short by a crash is "
                                   "read up to its last whole message) and print the summary that `run` printed. "
                                   "--rescore re-runs the high-level planner on the logged frames with another "
                                   "scorer, prompts or thresholds and lists the decisions that change.")
    p.add_argument("log", type=Path, help="an .rrd written by `cerlp-vln run`")
    p.add_argument("--json", action="store_true", help="print JSON (the keys of `run --json`)")
    p.add_argument("--rescore", action="store_true", help="re-decide every logged decision")
    p.add_argument("--scorer", default="oracle", help="re-scoring scorer: oracle | clip:<model> (default: %(default)s)")
    p.add_argument("--clip-weights", help="open_clip pretrained tag or local checkpoint (clip scorers)")
    p.add_argument("--prompts", help="prompt set name or YAML path (default: the run's)")
    p.add_argument("--vln-config", default="default", help="configs/vln/NAME.yaml or a path (default: %(default)s)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a VLN config key, e.g. --set rules.s_turn=0.7 (repeatable)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cerlp_vln.app.replay_log import read_episode, summarize

    if args.log.is_dir():
        raise InputError(f"{args.log}: is a folder; replaying rosbag2 folders needs the ROS extra (not yet available)")
    log = read_episode(args.log)
    summary = summarize(log)
    if not args.rescore:
        if args.json:
            print(json.dumps(summary.to_dict()))
        else:
            d = summary.to_dict()
            print(f'{args.log}: "{log.instruction}" -> {d["outcome"].upper()}')
            print(f'  {d["steps"]} ticks, {d["sim_time_s"]:.1f} s, path {d["path_length_m"]:.2f} m, scorer: {d["scorer"]}')
            print(f"  {len(log.decisions)} high-level decisions; robot {log.config.get('robot', '?')}, "
                  f"planner {log.config.get('planner', '?')}")
        return 0

    from cerlp_vln.app.rescore import rescore
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.app.episode import scaled_embodiment
    from cerlp_vln.vln.config import load_vln_config
    from cerlp_vln.vln.high_level import HighLevelPlanner
    from cerlp_vln.vln.prompts import load_prompts
    from cerlp_vln.vln.scorer import make_scorer

    overrides = list(args.set) + ([f"prompts={args.prompts}"] if args.prompts else [])
    cfg = load_vln_config(args.vln_config, overrides)
    robot = log.config.get("robot")
    if not robot:
        raise InputError(f"{args.log}: the log names no robot (config document missing)")
    width = log.config.get("episode", {}).get("render_width")
    emb = load_embodiment(robot)
    emb = scaled_embodiment(emb, width) if width else emb
    cam = emb.camera(cfg.camera) if any(c.name == cfg.camera for c in emb.cameras) else emb.cameras[0]
    kw = {"fraction_scale": cfg.oracle.fraction_scale} if args.scorer == "oracle" else {"pretrained": args.clip_weights}
    scorer = make_scorer(args.scorer, **kw)
    diffs = rescore(log, HighLevelPlanner(cfg, cam, scorer, load_prompts(cfg.prompts)), cam.name)
    changed = [d for d in diffs if d.differs]
    if args.json:
        print(json.dumps({"log": str(args.log), "scorer": scorer.label, "decisions": len(diffs),
                          "changed": len(changed), "rows": [d.to_dict() for d in diffs]}))
        return 0
    print(f"re-scored {len(diffs)} decisions of {args.log} with {scorer.label}: {len(changed)} change")
    for d in diffs:
        mark = "*" if d.differs else " "
        print(f" {mark} tick {d.tick:4d}: {d.old:<26} -> {d.new:<26} "
              f"scores {tuple(round(v, 2) for v in d.old_scores)} -> {tuple(round(v, 2) for v in d.new_scores)}")
    return 0
