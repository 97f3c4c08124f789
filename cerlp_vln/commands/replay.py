"""``cerlp-vln replay``: summarise a logged episode from the file alone, or re-score its decisions."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cerlp_vln.commands.options import number
from cerlp_vln.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("replay", help="summarise a logged episode (.rrd), or run the pipeline on a rosbag2 folder",
                       description="Read an episode's rerun recording back (a log cut short by a crash is "
                                   "read up to its last whole message) and print the summary that `run` printed. "
                                   "--rescore re-runs the high-level planner on the logged frames with another "
                                   "scorer, prompts or thresholds and lists the decisions that change. "
                                   "A rosbag2 folder (MCAP or sqlite3, e.g. of a real robot) instead runs the "
                                   "node's pipeline on its messages and writes a rerun log of the scans and "
                                   "commands it would have produced (topics and parameters: --params-file).")
    p.add_argument("log", type=Path, help="an .rrd written by `cerlp-vln run`, or a rosbag2 folder")
    p.add_argument("--json", action="store_true", help="print JSON (the keys of `run --json`)")
    p.add_argument("--rescore", action="store_true", help="re-decide every logged decision")
    p.add_argument("--plot", nargs="?", const="", default=None, metavar="PNG",
                   help="draw the episode's top-down picture from the log alone (default: next to the log, .png)")
    p.add_argument("--scorer", help="re-scoring scorer: oracle | clip:<model> (default: oracle); "
                                    "for a bag: auto | clip | none (default: the params file's, else auto)")
    p.add_argument("--clip-weights", help="open_clip pretrained tag or local checkpoint (clip scorers)")
    p.add_argument("--prompts", help="prompt set name or YAML path (default: the run's)")
    p.add_argument("--vln-config", default=None,
                   help="configs/vln/NAME.yaml or a path (default: the config the log was recorded with, "
                        "else default)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a VLN config key, e.g. --set rules.s_turn=0.7 (repeatable)")
    bag = p.add_argument_group("rosbag2 replay (LOG is a folder)")
    bag.add_argument("--instruction",
                     help='VLN instruction, e.g. "find a chair" (default: the bag\'s instruction topic)')
    bag.add_argument("--goal", type=number(), nargs=2, metavar=("X", "Y"),
                     help="point-to-point goal in the odometry frame (default: the bag's goal topic)")
    bag.add_argument("--params-file", type=Path, help="the node's ROS parameters YAML (topics, robot, depth, ...)")
    bag.add_argument("--robot", help="robot config name or YAML")
    bag.add_argument("--planner", help="local planner: dclp | dwa")
    bag.add_argument("--depth", help="ground-truth | simulated | a depth model name / folder")
    bag.add_argument("--out", type=Path, default=Path("logs"), help="folder for the .rrd (default: %(default)s)")
    bag.add_argument("--no-log", action="store_true", help="do not write the rerun log")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cerlp_vln.app.replay_log import read_episode, require_episode, summarize

    if args.log.is_dir():
        return replay_bag_dir(args)
    picture = None
    if args.plot is not None:
        from cerlp_vln.fileio import check_picture_file

        picture = check_picture_file(args.plot or args.log.with_suffix(".png"), "--plot")
    log = require_episode(read_episode(args.log))
    summary = summarize(log)
    if picture is not None:
        from cerlp_vln.app.episode_picture import draw_episode
        from cerlp_vln.app.replay_log import trace_of

        draw_episode(trace_of(log), picture)
        if not args.json:
            print(f"picture: {picture}")
    if not args.rescore:
        if args.json:
            print(json.dumps(summary.to_dict()))
        else:
            _print_summary(args, log, summary)
        return 0

    from cerlp_vln.app.assembly import build_high_level
    from cerlp_vln.app.episode import scaled_embodiment
    from cerlp_vln.app.rescore import rescore, stops_by_target
    from cerlp_vln.config import overrides_blamed
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.vln.config import load_vln_config
    from cerlp_vln.vln.scorer import make_scorer

    overrides = list(args.set) + ([f"prompts={args.prompts}"] if args.prompts else [])
    logged = log.config.get("vln")
    with overrides_blamed(overrides):
        if args.vln_config is None and isinstance(logged, dict):
            # The decisions are reproduced with the config they were made with (the log's own).
            from cerlp_vln.config import apply_overrides, from_dict
            from cerlp_vln.vln.config import VlnConfig

            cfg = from_dict(VlnConfig, apply_overrides(logged, overrides) if overrides else logged,
                            f"{args.log} (config.vln)")
        else:
            cfg = load_vln_config(args.vln_config or "default", overrides)
    robot = log.config.get("robot")
    if not robot or not isinstance(robot, str):
        raise InputError(f"{args.log}: the log names no robot (config document missing or damaged)")
    episode = log.config.get("episode", {})
    width = episode.get("render_width") if isinstance(episode, dict) else None
    if width is not None and (isinstance(width, bool) or not isinstance(width, int) or not 0 < width <= 16384):
        raise InputError(f"{args.log}: the log's episode.render_width is {width!r}, not a width in pixels")
    emb = load_embodiment(robot)
    emb = scaled_embodiment(emb, width) if width else emb
    name = args.scorer or "oracle"
    kw = {"fraction_scale": cfg.oracle.fraction_scale} if name == "oracle" else {"pretrained": args.clip_weights}
    scorer = make_scorer(name, **kw)
    high_level = build_high_level(emb, cfg, scorer)
    from cerlp_vln.perception.visual_to_scan import VisualToScan

    diffs = rescore(log, high_level, high_level.camera.name, VisualToScan(emb).grid)
    changed = [d for d in diffs if d.differs]
    if args.json:
        print(json.dumps({"log": str(args.log), "scorer": scorer.label, "decisions": len(diffs),
                          "changed": len(changed), "targets": stops_by_target(diffs, high_level.targets),
                          "rows": [d.to_dict() for d in diffs]}))
        return 0
    print(f"re-scored {len(diffs)} decisions of {args.log} with {scorer.label}: {len(changed)} change")
    _print_diffs(diffs, high_level.targets)
    return 0


def _print_summary(args: argparse.Namespace, log, summary) -> None:
    d = summary.to_dict()
    print(f'{args.log}: "{log.instruction}" -> {d["outcome"].upper()}')
    print(f'  {d["steps"]} ticks, {d["sim_time_s"]:.1f} s, path {d["path_length_m"]:.2f} m, scorer: {d["scorer"]}')
    print(f"  {len(log.decisions)} high-level decisions; robot {log.config.get('robot', '?')}, "
          f"planner {log.config.get('planner', '?')}")
    for k, row in enumerate(summary.targets if len(summary.targets) > 1 else (), start=1):
        print(f"  target {k}. {row['text']!r} ({row['class']}): {row['outcome']}"
              + (f" after {row['time_s']:.1f} s, {row['path_m']:.2f} m" if row["outcome"] != "skipped" else ""))


def _print_diffs(diffs: list, targets) -> None:
    """Every re-scored decision (an errand's with the target it was for), then each target's stops."""
    from cerlp_vln.app.rescore import stops_by_target

    errand = len(targets) > 1
    for d in diffs:
        mark = "*" if d.differs else " "
        print(f" {mark} tick {d.tick:4d}: " + (f"[{d.target}] " if errand else "") + f"{d.old:<26} -> {d.new:<26} "
              f"scores {tuple(round(v, 2) for v in d.old_scores)} -> {tuple(round(v, 2) for v in d.new_scores)}")
    for k, row in enumerate(stops_by_target(diffs, targets) if errand else (), start=1):
        print(f"  target {k}. {row['text']!r}: stop at tick {row['old_stop_tick']} logged, "
              f"{row['new_stop_tick']} re-scored")


def replay_bag_dir(args: argparse.Namespace) -> int:
    """The node's pipeline over a rosbag2 folder, logged to rerun (``ros/bag_replay.py``)."""
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise InputError(f"{args.log}: replaying a rosbag2 folder needs rosbags "
                         "(pip install 'cerlp-vln[ros]')") from None
    from cerlp_vln.ros.bag_replay import replay_bag
    from cerlp_vln.ros.params import NodeConfig, load_params_file, with_overrides

    if not args.no_log:
        from cerlp_vln.fileio import check_output_dir

        check_output_dir(args.out, "--out")
    cfg = load_params_file(args.params_file, NodeConfig) if args.params_file else NodeConfig()
    cfg = with_overrides(cfg, robot=args.robot, planner=args.planner, depth=args.depth, scorer=args.scorer,
                         clip_weights=args.clip_weights)
    recorder = None

    def open_recorder():
        """The .rrd, opened only once the bag is read and its topics checked (a refused bag leaves none)."""
        nonlocal recorder
        from cerlp_vln.app.recorder import EpisodeRecorder, log_path
        from cerlp_vln.embodiment import load_embodiment

        config = {"bag": str(args.log), "robot": cfg.robot, "planner": cfg.planner, "depth": cfg.depth, "node": cfg,
                  "instruction": args.instruction or ""}
        emb = load_embodiment(cfg.robot)
        recorder = EpisodeRecorder(log_path(args.out, "replay", emb.name, args.log.name), emb, config,
                                   args.instruction or "")
        return recorder

    res = replay_bag(args.log, cfg, args.instruction, args.goal, open_recorder=None if args.no_log else open_recorder)
    d = res.summary.to_dict()
    if args.json:
        print(json.dumps({**d, "ticks_stopped": dict(res.stopped), "topics": res.topics, "notes": res.notes}))
        return 0
    moving = sum(1 for v, w in res.commands if v or w)
    print(f"{args.log}: {res.ticks} ticks ({d['sim_time_s']:.1f} s of bag time), {moving} with a non-zero command, "
          f"outcome {d['outcome']}")
    for reason, n in res.stopped.most_common():
        print(f"  {n:5d} ticks stopped: {reason}")
    print("  " + "; ".join(res.notes))
    if recorder is not None:
        print(f"  log: {recorder.path}   (view: rerun {recorder.path})")
    return 0
