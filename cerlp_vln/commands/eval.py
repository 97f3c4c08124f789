"""``cerlp-vln eval barn | vln``: the benchmarks (``cerlp_vln/evaluation/``), printed and saved."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from pathlib import Path

from cerlp_vln.commands.eval_bodies import register_bodies
from cerlp_vln.commands.options import (add_decision_args, add_pedestrian_behaviour, add_perception_arg,
                                       add_safety_args, apply_perception, decision_timing, integer, non_negative,
                                       people_count, positive, positive_int, safety_config, scan_width, seed,
                                       trial_count)
from cerlp_vln.config import CONFIG_ROOT
from cerlp_vln.errors import CerlpError, InputError
from cerlp_vln.evaluation.resumable import Interrupted
from cerlp_vln.perception.depth import RENDERER_DEPTHS


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("eval", help="evaluate planners on benchmarks (barn, vln, bodies, student)")
    sub = p.add_subparsers(dest="benchmark", metavar="BENCHMARK")
    _register_barn(sub)
    _register_vln(sub)
    _register_student(sub)
    register_bodies(sub)
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])


def _register_barn(sub: argparse._SubParsersAction) -> None:
    b = sub.add_parser("barn", help="BARN worlds in the 2D simulator: SR / CR / TO and both metrics")
    b.add_argument("--barn-dir", required=True, help="a BARN download as published (world_files/, path_files/), or with cylinder_files/")
    b.add_argument("--worlds", default=None, help="1,7,13 or 1-50 (inclusive; default: every world in the folder)")
    b.add_argument("--runs", type=trial_count, default=1,
                   help="runs per world (differ by lidar noise) (default: %(default)s)")
    b.add_argument("--planner", default="dwa", help="local planner: dwa | dclp (default: %(default)s)")
    b.add_argument("--planner-set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a planner config key (repeatable)")
    b.add_argument("--robot", default="jackal", help="robot config name or ROBOT.yaml (default: %(default)s)")
    b.add_argument("--v-max", type=positive, default=0.5,
                   help="v_max of the run (m/s); metric_paper uses it (default: %(default)s)")
    add_safety_args(b, "off")
    b.add_argument("--sensor", default="lidar", choices=["lidar", "camera+lidar", "camera"],
                   help="what the planner sees: the lidar; the robot's cameras (rendered by MuJoCo, depth model, "
                        "scale correction, visual-to-scan) with the lidar outside their view; cameras only (default: %(default)s)")
    b.add_argument("--depth", default="simulated",
                   help="camera sensors: simulated | ground-truth | a depth model (default: %(default)s)")
    b.add_argument("--range-noise", type=non_negative, default=0.01,
                   help="lidar range noise std (m) (default: %(default)s)")
    b.add_argument("--seed", type=seed, default=0,
                   help="seed of the lidar noise and the people's walks, >= 0 (default: %(default)s)")
    b.add_argument("--pedestrians", type=people_count, default=0, metavar="N",
                   help="N people walking back and forth through every world (DynaBARN-style moving obstacles, "
                        "seeded per trial); collisions with them are counted apart (default: %(default)s)")
    add_pedestrian_behaviour(b, "blind")
    b.add_argument("--json", default=None, metavar="OUT.json",
                   help="per-trial rows and the summary (rows also stream to OUT.rows.jsonl as trials finish)")
    add_backend_args(b)
    b.add_argument("--plot", default=None, metavar="DIR", help="one PNG per trial")
    b.add_argument("--report", default=None, metavar="DIR",
                   help="a static HTML report in DIR (index.html: summary, plot, a thumbnail per trial; "
                        "results.json; trial pictures in DIR/trials unless --plot)")
    add_force_arg(b)
    b.set_defaults(func=_barn)


def _register_vln(sub: argparse._SubParsersAction) -> None:
    v = sub.add_parser("vln", help="goal-reach of the VLN application over seeded rooms (or logged episodes)")
    v.add_argument("--episodes", type=trial_count, default=12, help="episodes per robot (default: %(default)s)")
    v.add_argument("--seed", type=seed, default=0, help="room seed of the first episode, >= 0 (default: %(default)s)")
    v.add_argument("--robot", action="append", default=None, metavar="ROBOT", help="robot config (repeatable; default dmr1)")
    v.add_argument("--scorer", default=None, choices=["auto", "clip", "oracle"], help="(default: oracle)")
    v.add_argument("--clip-weights", help="open_clip pretrained tag or local checkpoint")
    v.add_argument("--planner", default="dclp", help="local planner (default: %(default)s)")
    v.add_argument("--planner-set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a planner config key (repeatable; dclp: weights=runs/x/policy.pt)")
    add_safety_args(v, "on")
    v.add_argument("--depth", default=None, help="simulated | ground-truth | sim-trained | a depth model "
                                                 "(default: simulated)")
    add_perception_arg(v)
    v.add_argument("--vln-config", default="default",
                   help="configs/vln/NAME.yaml or a path: default (the best measured), paper (the paper's rules), "
                        "look_around, explore (ours) (default: %(default)s)")
    v.add_argument("--policy", default=None, choices=["paper", "look_around", "explore"],
                   help="override the config's high-level policy")
    v.add_argument("--scene-kind", default="room", choices=["room", "apartment"],
                   help="the kind of every episode's scene: one room, or an apartment of 2-4 rooms joined by "
                        "doorways (default: %(default)s)")
    v.add_argument("--targets", type=integer(minimum=1, maximum=6), default=1, metavar="N",
                   help="targets per episode, in order: the episode's class, then N - 1 other classes its scene "
                        "holds (seeded by the scene), as one instruction ('find a chair, then a sofa'); reach = "
                        "every target reached, SPL over the whole errand (default: %(default)s)")
    add_decision_args(v, "lockstep")
    v.add_argument("--max-time", type=positive, default=90.0, help="simulated seconds per episode (default: %(default)s)")
    v.add_argument("--pedestrians", type=people_count, default=0, metavar="N",
                   help="N people per episode stepping into the robot's way: crossing in front, walking towards it, "
                        "emerging from behind furniture (seeded by the room); collisions with them are counted "
                        "apart (default: %(default)s)")
    add_pedestrian_behaviour(v, "yielding")
    v.add_argument("--scan-width", type=scan_width, default="auto", metavar="PX|auto|full",
                   help="render the scan's depth this wide (simulated depth only; a depth model reads the image): "
                        "auto = the least width that gives every scan bin a pixel, at least half the camera's "
                        "(DMR1: 221 of 320 px), full = the camera's width "
                        "(default: %(default)s)")
    v.add_argument("--log-dir", default=None, help="also record every episode (.rrd) here")
    v.add_argument("--logs", default=None, metavar="DIR", help="evaluate logged episodes in DIR instead of running")
    v.add_argument("--json", default=None, metavar="OUT.json",
                   help="per-episode rows and the summary (rows also stream to OUT.rows.jsonl as episodes finish)")
    add_backend_args(v)
    v.add_argument("--plot", default=None, metavar="OUT.png", help="outcomes per robot as a bar chart")
    v.add_argument("--report", default=None, metavar="DIR",
                   help="a static HTML report in DIR (index.html: summary per robot and class, the chart, a "
                        "thumbnail per episode linking its .rrd and picture; results.json; episodes are "
                        "recorded in DIR/episodes unless --log-dir or --logs)")
    add_force_arg(v)
    v.set_defaults(func=_vln)


def _register_student(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser("student", help="a DCLP policy against the teacher it imitates, on its own states: "
                                       "agreement and behaviour-cloning loss per situation")
    s.add_argument("--weights", default="v1", help="a shipped policy (v1, v2) or a policy.pt (default: %(default)s)")
    s.add_argument("--config", default=str(CONFIG_ROOT / "train" / "dclp_v2.yaml"),
                   help="training config whose teacher, worlds, sensors and last curriculum stage are used "
                        "(default: configs/train/dclp_v2.yaml)")
    s.add_argument("--episodes", type=integer(minimum=1, maximum=4096), default=64,
                   help="one episode per environment (default: %(default)s)")
    s.add_argument("--seed", type=seed, default=7_000_000,
                   help="episode seed; 7000000 is DAgger's held-out set, never a training seed (default: %(default)s)")
    s.add_argument("--json", default=None, metavar="OUT.json", help="also write the figures as JSON")
    s.set_defaults(func=_student)


def add_force_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true",
                   help="write --report into a folder that holds other files (by default only an empty folder "
                        "or an earlier report is written into, so no index.html of yours is overwritten)")


def add_backend_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=positive_int, default=1,
                   help="parallel processes (--backend ray without --ray-address: CPUs of the local Ray "
                        "instance) (default: %(default)s)")
    p.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="local: this machine's processes; ray: one Ray task per trial (pip install "
                        "'cerlp-vln[cluster]') (default: %(default)s)")
    p.add_argument("--ray-address", default=None, metavar="ADDR",
                   help="a running Ray cluster (HEAD_IP:6379 of `ray start --head`; 'auto': the one on this "
                        "machine); default: start a local Ray instance")
    p.add_argument("--resume", action="store_true",
                   help="go on from OUT.rows.jsonl of an interrupted run with the same options: its trials "
                        "are kept, only the others are run")


def _check_backend_args(args: argparse.Namespace) -> None:
    if args.ray_address is not None and args.backend != "ray":
        raise InputError("--ray-address needs --backend ray")
    if args.resume and not args.json:
        raise InputError("--resume needs --json OUT.json (the rows are resumed from OUT.rows.jsonl)")


def _backend(args: argparse.Namespace):
    """Where the trials run, made once the inputs are checked (so a refused run prints one line)."""
    from cerlp_vln.evaluation.backends import Backend

    workers = args.workers if args.ray_address else _capped_workers(args.workers)
    return Backend(args.backend, workers, args.ray_address)


def _capped_workers(workers: int) -> int:
    """``--workers``, at most this machine's CPUs (more processes only share them), said once."""
    cpus = os.cpu_count() or 1
    if workers <= cpus:
        return workers
    print(f"eval: --workers {workers}: this machine has {cpus} CPUs; using {cpus} workers", file=sys.stderr)
    return cpus


ROWS_OPTION = "--json (its rows file)"


def _rows_file(args: argparse.Namespace, streams: bool = True) -> Path | None:
    """Check ``--json OUT.json``; the rows file its trials stream to (OUT.rows.jsonl, checked
    too), or None without --json or when the command ``streams`` no rows."""
    from cerlp_vln.fileio import check_output_file

    if not args.json:
        return None
    check_output_file(args.json, "--json")
    return check_output_file(Path(args.json).with_suffix(".rows.jsonl"), ROWS_OPTION) if streams else None


def _outputs(args: argparse.Namespace, rows_path: Path | None, report_writes: tuple[str, ...],
             plot_folder: bool) -> list:
    """Every output the options name, for ``check_outputs_apart``."""
    from cerlp_vln.fileio import Output

    out = [Output("--json", Path(args.json))] if args.json else []
    out += [Output(ROWS_OPTION, rows_path)] if rows_path else []
    out += [Output("--plot", Path(args.plot), plot_folder)] if args.plot else []
    out += [Output("--report", Path(args.report), True, report_writes)] if args.report else []
    return out


def _held(rows_path: Path | None):
    """The rows file held for this run alone (``fileio.exclusive_use``): a second evaluation
    writing it is refused before its first trial, not left to interleave its lines."""
    from cerlp_vln.fileio import exclusive_use

    return exclusive_use(rows_path, ROWS_OPTION) if rows_path else contextlib.nullcontext()


def _barn(args: argparse.Namespace) -> int:
    from cerlp_vln.evaluation import barn as ev
    from cerlp_vln.evaluation.report import check_report_dir
    from cerlp_vln.fileio import check_output_dir, check_outputs_apart

    _check_backend_args(args)
    # Every output is checked, and against the others, before the first trial.
    rows_path = _rows_file(args)
    if args.plot:
        check_output_dir(args.plot, "--plot")
    report_writes = ("index.html", "results.json", "worlds.png")
    if args.report:
        check_report_dir(args.report, "--report", args.force)
        report_writes += () if args.plot else ("trials",)
    check_outputs_apart(_outputs(args, rows_path, report_writes, plot_folder=True))
    if args.report and not args.plot:
        args.plot = str(Path(args.report) / "trials")
    specs = ev.prepare(args.barn_dir, args.worlds, args.runs, args.planner, args.robot, args.v_max, args.seed,
                       args.range_noise, args.plot, tuple(args.planner_set), args.sensor, args.depth,
                       safety_config(args), args.pedestrians, args.pedestrian_behaviour)
    with _held(rows_path):
        return _barn_run(args, ev, specs, rows_path, _backend(args))


def _barn_run(args: argparse.Namespace, ev, specs: list, rows_path: Path | None, backend) -> int:
    from cerlp_vln.fileio import atomic_write_json

    t0 = time.perf_counter()
    try:
        rows = ev.run_trials(specs, rows_path=rows_path, backend=backend, resume=args.resume)
    except Interrupted as stop:
        print(stop.message("eval barn"), file=sys.stderr)
        return 130
    wall_s = time.perf_counter() - t0
    summary = ev.summarize(rows)
    title = (f"eval barn: {args.planner} on {summary['n_worlds']} worlds x {args.runs} runs, robot {args.robot}, "
             f"v_max {args.v_max} m/s, {args.sensor}, safety {args.safety}, seed {args.seed}"
             f"{f', {args.pedestrians} {args.pedestrian_behaviour} pedestrians' if args.pedestrians else ''} ({wall_s:.0f} s wall, "
             f"{backend.describe()}{', resumed' if args.resume else ''})")
    print(ev.format_table(summary, title))
    if args.json:
        out = {"sr": summary["sr"], "cr": summary["cr"], "to": summary["to"],
               "metric_paper": summary["metric_paper"], "metric_barn": summary["metric_barn"],
               "summary": summary, "wall_s": wall_s, "config": ev.config_of(specs), "trials": rows}
        atomic_write_json(Path(args.json), out)
        print(f"wrote {args.json}")
    if args.report:
        from cerlp_vln.evaluation import report
        from cerlp_vln.evaluation.barn_plot import plot_worlds

        out_dir = Path(args.report)
        atomic_write_json(out_dir / "results.json", {"summary": summary, "wall_s": wall_s,
                                                     "config": ev.config_of(specs), "trials": rows})
        plot = plot_worlds(rows, out_dir / "worlds.png", title)
        page = report.write(report.barn_report(summary, rows, title, args.robot, Path(args.plot), [plot]), out_dir)
        print(f"report: {page}")
    return 0


def _vln_outputs(args: argparse.Namespace) -> Path | None:
    """Check every output before the first episode (not found unwritable, or overwriting
    another, after the last); returns the rows file (None with --logs or without --json)."""
    from cerlp_vln.evaluation.report import check_report_dir
    from cerlp_vln.fileio import Output, check_output_dir, check_outputs_apart, check_picture_file

    rows_path = _rows_file(args, streams=not args.logs)
    if args.plot:
        check_picture_file(args.plot, "--plot")
    report_writes = ("index.html", "results.json", "outcomes.png")
    episodes_in_report = bool(args.report) and not args.logs and not args.log_dir
    if args.report:
        check_report_dir(args.report, "--report", args.force)
        report_writes += ("episodes",) if episodes_in_report else ()
    outputs = _outputs(args, rows_path, report_writes, plot_folder=False)
    if args.log_dir and not args.logs:
        check_output_dir(args.log_dir, "--log-dir")
        outputs.append(Output("--log-dir", Path(args.log_dir), True))
    check_outputs_apart(outputs)
    if episodes_in_report:
        args.log_dir = str(Path(args.report) / "episodes")
    return rows_path


def _vln(args: argparse.Namespace) -> int:
    from cerlp_vln.app.preflight import check_sim_command
    from cerlp_vln.evaluation import vln as ev

    _check_backend_args(args)
    apply_perception(args, {"scorer": "oracle", "clip_weights": None, "depth": "simulated"})
    if args.logs and (args.resume or args.backend != "local"):
        raise InputError("--logs reads logged episodes: --resume and --backend do not apply")
    if args.scan_width != "auto" and args.depth not in RENDERER_DEPTHS:
        raise InputError(f"--scan-width applies to simulated or ground-truth depth; --depth {args.depth} reads the "
                         "image, and the scan's depth has its size")
    rows_path = _vln_outputs(args)
    t0 = time.perf_counter()
    if args.logs:
        if not Path(args.logs).is_dir():
            raise InputError(f"--logs {args.logs}: no such folder")
        rows = ev.rows_from_logs(args.logs)
        return _vln_results(args, ev, rows, f"{len(rows)} logged episodes in {args.logs}", t0, _backend(args))
    robots = args.robot or ["dmr1"]
    # The targets, prompts, weights, safety and depth names: checked in milliseconds, before any episode.
    check_sim_command(robots, [f"find a {t}" for t in ev.TARGETS], args.vln_config,
                      [f"policy={args.policy}"] if args.policy else [], args.planner, args.planner_set, args.depth,
                      safety_config(args))
    specs = ev.episode_specs(args.episodes, args.seed, robots, planner=args.planner, scorer=args.scorer,
                             depth=args.depth, policy=args.policy, vln_config=args.vln_config,
                             max_time_s=args.max_time, scene_kind=args.scene_kind, scan_width=args.scan_width,
                             pedestrians=args.pedestrians, pedestrian_behaviour=args.pedestrian_behaviour,
                             log_dir=args.log_dir, clip_weights=args.clip_weights, safety=safety_config(args),
                             planner_overrides=tuple(args.planner_set), targets=args.targets,
                             decisions=decision_timing(args).mode, decision_latency_s=args.decision_latency_s)
    backend = _backend(args)
    with _held(rows_path):
        try:
            rows = _vln_episodes(args, ev, specs, rows_path, backend)
        except Interrupted as stop:
            print(stop.message("eval vln"), file=sys.stderr)
            return 130
        from cerlp_vln.vln.config import describe_vln_config, load_vln_config

        vln_cfg = load_vln_config(args.vln_config, [f"policy={args.policy}"] if args.policy else [])
        what = (f"{args.episodes} {args.scene_kind}s x {len(robots)} robots, seed {args.seed}, planner {args.planner}, "
                + (f"{args.targets} targets each, " if args.targets > 1 else "") +
                f"{describe_vln_config(args.vln_config, vln_cfg)}"
                f", depth {args.depth}, safety {args.safety}")
        return _vln_results(args, ev, rows, what, t0, backend)


def _vln_episodes(args: argparse.Namespace, ev, specs: list, rows_path: Path | None, backend) -> list[dict]:
    from cerlp_vln.evaluation.resumable import count_rows

    if rows_path:
        rows_path.parent.mkdir(parents=True, exist_ok=True)
    try:
        return ev.run_all(specs, args.workers, rows_path, progress=sys.stderr.isatty(), backend=backend,
                          resume=args.resume)
    except CerlpError:
        # Refused in the first episode (a depth model that does not load, say): leave no rows file
        # without rows (unless resuming: the earlier rows stay).
        if rows_path and not args.resume and rows_path.is_file() and count_rows(rows_path) == 0:
            rows_path.unlink()
        raise


def _vln_results(args: argparse.Namespace, ev, rows: list[dict], what: str, t0: float, backend) -> int:
    """The table, and the --plot, --json and --report of an evaluation's rows."""
    from cerlp_vln.fileio import atomic_write_json

    wall_s = time.perf_counter() - t0
    summary = ev.summarize(rows)
    title = f"eval vln: {what} ({wall_s:.0f} s wall, {backend.describe()}{', resumed' if args.resume else ''})"
    print(ev.format_table(summary, title))
    if args.plot:
        print(f"picture: {ev.plot_summary(summary, args.plot, title)}")
    out = {k: summary.get(k) for k in ("goal_reach", "spl", "cr", "to", "wrong_object")}
    results = {**out, "summary": summary, "wall_s": wall_s, "episodes": rows}
    if args.json:
        atomic_write_json(Path(args.json), results)
        print(f"wrote {args.json}")
    if args.report:
        from cerlp_vln.evaluation import report

        out_dir = Path(args.report)
        if args.logs:   # logs of an older run may have no picture beside them yet
            ev.draw_missing_pictures(rows)
        atomic_write_json(out_dir / "results.json", results)
        chart = ev.plot_summary(summary, out_dir / "outcomes.png", title)
        page = report.write(report.vln_report(summary, rows, title, [chart]), out_dir)
        print(f"report: {page}")
    return 0


def _student(args: argparse.Namespace) -> int:
    """``eval student``: the inputs checked first, then ``train.diagnose`` and its table."""
    from cerlp_vln.fileio import atomic_write_json, check_output_file
    from cerlp_vln.planning.dclp.registry import weights_path
    from cerlp_vln.train.config import load_train_config

    cfg = load_train_config(args.config)
    path = weights_path(args.weights, "--weights")
    if args.json:
        check_output_file(args.json, "--json")
    from cerlp_vln.planning.dclp.policy import load_actor
    from cerlp_vln.train.diagnose import SITUATIONS, diagnose
    from cerlp_vln.train.imitation import expert_env_kw

    actor, pcfg, _ = load_actor(path)
    env_kw = dict(allow_reverse=pcfg.allow_reverse, features=pcfg.features, margin_m=cfg.imitation.margin_m,
                  history=pcfg.network.history, **expert_env_kw(cfg.imitation))
    t0 = time.perf_counter()
    out = diagnose(actor, cfg.curriculum.stages[-1], args.episodes, args.seed, **env_kw)
    e = out["episodes"]
    print(f"eval student: {args.weights} on {args.episodes} episodes of {cfg.curriculum.stages[-1].name} ({args.config}), "
          f"seed {args.seed}: success {e['success']:.1%}, collision {e['collision']:.1%}, timeout {e['timeout']:.1%}; "
          f"{out['states']} states ({time.perf_counter() - t0:.0f} s)")
    print(f"{'situation':<10} {'share':>6} {'agree':>6} {'|dv|':>6} {'|dw|':>6} {'BC loss':>8}")
    for name in (*SITUATIONS, "all"):
        r = out["situations"][name] if name != "all" else out["all"]
        print(f"{name:<10} {r['share']:>6.1%} {r['agreement']:>6.1%} {r['dv']:>6.3f} {r['dw']:>6.3f} {r['bc_loss']:>8.3f}")
    if args.json:
        atomic_write_json(args.json, {"command": "cerlp-vln " + " ".join(sys.argv[1:]), "weights": args.weights,
                                      "config": args.config, "seed": args.seed, **out})
    return 0

