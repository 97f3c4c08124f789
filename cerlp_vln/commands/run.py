"""``cerlp-vln run "find a chair"``: one VLN episode in the embedded simulator, logged to rerun."""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from cerlp_vln.commands.options import (add_decision_args, add_pedestrian_behaviour, add_perception_arg,
                                       add_safety_args, apply_perception, decision_timing, people_count, positive,
                                       safety_config)
from cerlp_vln.errors import CerlpError, InputError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "run", help='run a VLN episode in the simulator: cerlp-vln run "find a chair"',
        description="One episode: a seeded room (MuJoCo) holding the instruction's target among distractors, "
                    "the robot's cameras -> depth -> scale correction -> virtual scan -> local planner, "
                    "the CLIP (or oracle) high-level planner, everything recorded to a rerun .rrd.")
    p.add_argument("instruction", help='what to look for, e.g. "find a chair", "go to the sofa"')
    p.add_argument("--scene", default="0",
                   help="a room seed (an integer >= 0), or a scene YAML: kind (room | apartment), seed, appearance "
                        "(varied | fixed), and for apartments rooms (2-4) and door_width_m; the seed fixes the "
                        "whole scene (default: %(default)s)")
    p.add_argument("--robot", default="dmr1", help="robot config name or YAML (default: %(default)s)")
    p.add_argument("--scorer", default=None, choices=["auto", "clip", "oracle"],
                   help="auto: CLIP where its weights load, else the privileged oracle (default: auto)")
    p.add_argument("--clip-weights", help="open_clip pretrained tag or local checkpoint for the CLIP scorer")
    p.add_argument("--depth", default=None,
                   help="simulated | ground-truth | sim-trained (ours) | depth-anything-v2-small|base|large | "
                        "a local checkpoint folder (default: simulated)")
    add_perception_arg(p)
    p.add_argument("--planner", default="dclp", help="local planner: dclp | dwa (default: %(default)s)")
    p.add_argument("--planner-set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a planner config key (repeatable; dclp: weights=runs/x/policy.pt)")
    add_safety_args(p, "on")
    p.add_argument("--vln-config", default="default", help="configs/vln/NAME.yaml or a path (default: %(default)s)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a VLN config key, e.g. --set stop.k=4 (repeatable)")
    p.add_argument("--max-time", type=positive, default=90.0,
                   help="simulated seconds before timeout, > 0 (default: %(default)s)")
    p.add_argument("--pedestrians", type=people_count, default=0, metavar="N",
                   help="N people stepping into the robot's way (crossing in front, walking towards it, emerging "
                        "from behind furniture), seeded by the scene (default: %(default)s)")
    add_pedestrian_behaviour(p, "yielding")
    add_decision_args(p, "lockstep")
    p.add_argument("--out", type=Path, default=Path("logs"), help="folder for the .rrd recording (default: %(default)s)")
    p.add_argument("--no-log", action="store_true", help="do not record")
    p.add_argument("--log", choices=["lean", "full"], default="lean", dest="log_detail",
                   help="lean: camera frames, depth and segmentation on decision ticks (what replay and "
                        "--rescore need, ~0.1 MB per simulated second); full: every frame of every tick "
                        "(default: %(default)s)")
    p.add_argument("--serve-web", action="store_true", help="serve the live rerun web viewer on localhost:9090")
    p.add_argument("--json", action="store_true", help="print one JSON object (outcome, steps, sim_time_s, ...)")
    p.set_defaults(func=run)


def parse_scene(scene: str):
    """``--scene``: a room seed, or a scene YAML (``sim.scenes.SceneConfig``) -> SceneConfig."""
    from cerlp_vln.config import looks_like_path
    from cerlp_vln.sim.scenes import SceneConfig, load_scene_config

    text = scene.strip()
    if re.fullmatch(r"[+-]?[0-9]+", text):
        if len(text) > 100:
            raise InputError(f"--scene: a room seed of {len(text)} digits is not one")
        if int(text) < 0:
            raise InputError(f"--scene {scene}: a room seed must be an integer >= 0")
        return SceneConfig(seed=int(text))
    if not looks_like_path(text) and not Path(text).is_file():
        raise InputError(f"--scene {scene!r}: neither a room seed (an integer >= 0) nor a scene file")
    return load_scene_config(text)


def run(args: argparse.Namespace) -> int:
    from cerlp_vln.app.assembly import sim_navigator, sim_scorer
    from cerlp_vln.app.episode import EpisodeConfig, run_vln_episode, scaled_embodiment
    from cerlp_vln.app.preflight import check_sim_command
    from cerlp_vln.config import overrides_blamed
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.vln.config import describe_vln_config

    apply_perception(args, {"scorer": "auto", "clip_weights": None, "depth": "simulated"})
    scene = parse_scene(args.scene)
    seed = scene.seed
    if not args.no_log:
        from cerlp_vln.fileio import check_output_dir

        check_output_dir(args.out, "--out")
    decisions = decision_timing(args)
    cfg = EpisodeConfig(max_time_s=args.max_time, pedestrians=args.pedestrians,
                        pedestrian_behaviour=args.pedestrian_behaviour)
    emb = scaled_embodiment(load_embodiment(args.robot), cfg.render_width)
    if not emb.cameras:
        raise InputError(f"--robot {args.robot}: robot {emb.name} has no cameras; a VLN episode needs one")
    from cerlp_vln.sim.scenes import check_body_fits

    check_body_fits(scene, emb.body.width, emb.name, args.scene)
    vln_cfg = check_sim_command([args.robot], [args.instruction], args.vln_config, args.set, args.planner,
                                args.planner_set, args.depth, safety_config(args))
    scorer, note = sim_scorer(args.scorer, vln_cfg, args.clip_weights)
    say = (lambda *a: print(*a, file=sys.stderr)) if args.json else print
    say(describe_vln_config(args.vln_config, vln_cfg))
    say(f"scorer: {scorer.label}" + (f"  [{note}]" if note else ""))
    with overrides_blamed(args.planner_set, "--planner-set"):
        nav, depth_label = sim_navigator(emb, args.planner, args.depth, scorer, vln_cfg, seed=seed,
                                         safety=safety_config(args), planner_overrides=tuple(args.planner_set),
                                         decisions=decisions)
    say(f"depth: {depth_label}")
    say(f"robot {emb.name}, planner {args.planner}, safety {args.safety}, {scene.kind} seed {seed}, "
        f"cameras at {cfg.render_width} px wide" + (f", {args.pedestrians} pedestrians" if args.pedestrians else ""))

    recorder = _recorder(args, emb, scene, scorer, depth_label, cfg, vln_cfg, say)
    from cerlp_vln.commands.status_line import StatusLine

    bar = StatusLine(sys.stdout, args.max_time)
    progress = bar.update if bar.enabled and not args.json else None
    try:
        res = run_vln_episode(args.instruction, scene, emb, nav, cfg, recorder, scorer.label, progress)
    except CerlpError:
        if recorder is not None and not recorder._trajectory:   # refused before its first tick: no log
            recorder.rec.disconnect()                            # of an episode that never ran
            recorder.path.unlink(missing_ok=True)
        raise
    finally:
        bar.close()
    s = res.summary
    picture = str(recorder.picture_path) if recorder is not None and recorder.picture_path else None
    out = {**s.to_dict(), "picture": picture, "scorer": scorer.label, "depth": depth_label, "target": res.target,
           "scene_kind": res.scene_kind, "safety": safety_config(args),
           "recoveries": res.extra.get("recoveries", 0), "wall_time_s": round(res.wall_time_s, 2),
           **({"pedestrians": res.extra["pedestrians"], "hit": res.extra["hit"]} if "hit" in res.extra else {})}
    if args.json:
        print(json.dumps(out))
    else:
        _print_summary(args, res, scorer.label, recorder, picture)
    return 0


def _recorder(args: argparse.Namespace, emb, scene, scorer, depth_label: str, cfg, vln_cfg, say):
    """The episode's rerun recorder (None with ``--no-log``); its config is what ``replay`` reads back."""
    if args.no_log:
        return None
    from cerlp_vln.app.recorder import EpisodeRecorder, log_path

    config = {"instruction": args.instruction, "robot": emb.name, "room_seed": scene.seed, "scene": scene,
              "planner": args.planner, "planner_overrides": list(args.planner_set),
              "safety": safety_config(args), "decisions": decision_timing(args),
              "scorer": scorer.label, "depth": depth_label, "episode": cfg, "vln": vln_cfg}
    name = scene.seed if scene.kind == "room" else f"{scene.kind}-{scene.seed}"
    recorder = EpisodeRecorder(log_path(args.out, "run", emb.name, name), emb, config, args.instruction,
                               serve_web=args.serve_web, detail=args.log_detail)
    if args.serve_web:
        say("live viewer: http://localhost:9090 (Ctrl-C ends the episode; the log stays readable)")
    return recorder


def _print_summary(args: argparse.Namespace, res, scorer_label: str, recorder, picture: str | None) -> None:
    """The one-screen summary of a finished episode."""
    s = res.summary
    rt = s.sim_time_s / res.wall_time_s if res.wall_time_s > 0 else float("nan")
    hit = f" (with a {res.extra['hit'] if res.extra['hit'] == 'person' else 'scene object'})" if res.extra.get("hit") else ""
    if len(s.targets) > 1:
        print(f'"{args.instruction}" -> {len(s.targets)} targets: {s.outcome.upper()}{hit}')
        for k, row in enumerate(s.targets, start=1):
            print(f"  {k}. {row['text']!r} ({row['class']}): {row['outcome']}"
                  + (f" after {row['time_s']:.1f} s, {row['path_m']:.2f} m" if row["outcome"] != "skipped" else ""))
    else:
        print(f'"{args.instruction}" -> target {res.target!r}: {s.outcome.upper()}{hit}')
    print(f"  {s.steps} ticks, {s.sim_time_s:.1f} s simulated in {res.wall_time_s:.1f} s wall ({rt:.1f}x real time), "
          f"path {s.path_length_m:.2f} m")
    print(f"  scorer: {scorer_label}")
    if recorder is not None:
        size = recorder.path.stat().st_size / 1e6 if recorder.path.is_file() else 0.0
        print(f"  log: {recorder.path}  ({size:.1f} MB, {args.log_detail}; view: rerun {recorder.path})")
        if picture:
            print(f"  picture: {picture}")
