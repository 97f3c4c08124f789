"""``cerlp-vln train data | scorer``: the perception models' training renders and the sim-trained scorer.

``train data`` renders frames of training scenes (seeds 100000 and up, never a scene ``eval vln``
draws) into a folder; ``train scorer`` trains the open_clip scorer on one such folder and reports
on another (held-out scenes), then writes the weights ``--clip-weights`` takes.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path

from cerlp_vln.commands.options import integer, number, positive, positive_int, seed
from cerlp_vln.errors import InputError

# = train.render_data.TRAIN_SEED_MIN, not imported: render_data pulls in numba, which the CLI starts
# without (tests/test_imports.py).
TRAIN_SEED_MIN = 100_000


def register(sub: argparse._SubParsersAction) -> None:
    d = sub.add_parser("data", help="render training frames for the perception models (RGB, depth, segmentation, "
                                    "what is in each region) from training scenes only")
    d.add_argument("--out", required=True, help="folder to write (frames_*.npz shards and manifest.json)")
    d.add_argument("--frames", type=integer(minimum=1, maximum=200_000), default=12_000,
                   help="frames to render (default: 12000)")
    d.add_argument("--seed", type=integer(minimum=TRAIN_SEED_MIN), default=TRAIN_SEED_MIN,
                   help=f"seed of the first scene, >= {TRAIN_SEED_MIN} so that no scene is one eval vln draws "
                        "(0-9999); scenes count up from it (default: %(default)s)")
    d.add_argument("--frames-per-scene", type=positive_int, default=24, help="frames per scene (default: 24)")
    d.add_argument("--apartment-share", type=number(minimum=0.0, maximum=1.0), default=0.3,
                   help="share of scenes that are apartments, the rest rooms (default: 0.3)")
    d.add_argument("--board-share", type=number(minimum=0.0, maximum=1.0), default=0.0,
                   help="share of scenes that are ArUco calibration boards on an empty floor, as the depth "
                        "model meets them in calibrate --sim (default: 0)")
    d.add_argument("--height", type=integer(minimum=28, maximum=1024), default=180,
                   help="frame height in px; each camera's aspect is kept (default: 180)")
    d.add_argument("--force", action="store_true", help="replace a folder that already holds render data")
    d.set_defaults(func=_data)

    s = sub.add_parser("scorer", help="train the sim-trained CLIP scorer (open_clip, ClipLoss) on render data")
    s.add_argument("--data", required=True, action="append",
                   help="training render data (a folder `train data` wrote; repeatable)")
    s.add_argument("--held-out", required=True,
                   help="render data of other scenes (another --seed): the figures at the end, and the logit scale")
    s.add_argument("--out", default="runs/scorer", help="output folder (checkpoint.pt, metrics.csv, loss.png, "
                                                        "sim_clip.safetensors, held_out.json)")
    s.add_argument("--steps", type=positive_int, default=8000, help="optimiser steps (default: 8000)")
    s.add_argument("--batch", type=integer(minimum=2, maximum=4096), default=48,
                   help="crops per step, at most one per set of classes (default: 48)")
    s.add_argument("--seed", type=seed, default=0, help="seed of the weights and the batches (default: 0)")
    s.add_argument("--minutes", type=positive, default=None, help="stop (with a checkpoint) after this wall time")
    s.add_argument("--resume", action="store_true", help="continue from the checkpoint in --out")
    s.set_defaults(func=_scorer)

    d = sub.add_parser("depth", help="train the sim-trained depth model (a small U-Net, or Depth Anything V2's "
                                     "architecture; scale-and-shift-invariant loss) on render data")
    d.add_argument("--data", required=True, action="append",
                   help="training render data (a folder `train data` wrote; repeatable: e.g. rooms and boards)")
    d.add_argument("--held-out", required=True, help="render data of other scenes (another --seed): the figures")
    d.add_argument("--out", default="runs/depth", help="output folder (checkpoint.pt, metrics.csv, loss.png, "
                                                       "sim_depth/, held_out.json)")
    d.add_argument("--arch", choices=["depth-anything", "conv"], default="conv",
                   help="depth-anything: transformers' Depth Anything V2 at 1.2 M parameters; conv: a U-Net of "
                        "16-32-64-128 channels (ours), the shipped one (default: conv)")
    d.add_argument("--input-size", type=integer(minimum=16, maximum=1024), default=None,
                   help="the height the network sees, px (default: 128 for conv, 182 for depth-anything)")
    d.add_argument("--batch-affine", type=number(minimum=0.0, maximum=1.0), default=1.0,
                   help="share of the loss with one scale and shift per batch instead of per frame, so the "
                        "output's affine map is stable across frames as Alg. 1's per-camera calibration "
                        "assumes; 0: the per-frame SSI loss alone (default: 1)")
    d.add_argument("--grad-weight", type=number(minimum=0.0, maximum=10.0), default=0.0,
                   help="weight of MiDaS's multi-scale gradient matching term beside the SSI loss (MiDaS: 0.5), "
                        "so edges are not blurred toward the background (default: 0)")
    d.add_argument("--steps", type=positive_int, default=6000, help="optimiser steps (default: 6000)")
    d.add_argument("--batch", type=integer(minimum=1, maximum=256), default=8, help="frames per step (default: 8)")
    d.add_argument("--seed", type=seed, default=0, help="seed of the weights and the batches (default: 0)")
    d.add_argument("--minutes", type=positive, default=None, help="stop (with a checkpoint) after this wall time")
    d.add_argument("--resume", action="store_true", help="continue from the checkpoint in --out")
    d.set_defaults(func=_depth)


def _data(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from cerlp_vln.fileio import check_output_dir, umask
    from cerlp_vln.train.render_data import RenderDataConfig, write_render_data

    out = check_output_dir(args.out, "--out")
    if out.is_dir() and any(out.iterdir()):
        if not args.force:
            raise InputError(f"--out {out}: the folder is not empty (pass --force to replace render data there)")
        if not (out / "manifest.json").is_file():
            raise InputError(f"--out {out}: holds files that are not render data; --force replaces only a folder "
                             "`train data` wrote")
    cfg = RenderDataConfig(frames=args.frames, seed=args.seed, frames_per_scene=args.frames_per_scene,
                           apartment_share=args.apartment_share, board_share=args.board_share,
                           height_px=args.height)       # refuses scene seeds an evaluation draws
    out.parent.mkdir(parents=True, exist_ok=True)
    # Rendered beside the target and moved in when complete: an interrupted run leaves nothing half-written.
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        os.chmod(tmp, 0o777 & ~umask())      # mkdtemp makes it private; the result is an ordinary folder
        with tqdm(total=cfg.frames, desc="train data", unit="frame", file=sys.stderr) as bar:
            manifest = write_render_data(cfg, tmp, bar.update)
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp)
    shapes = sorted({tuple(s["shape"]) for s in manifest["shards"]})
    print(f"train data: {manifest['frames']} frames of scenes {manifest['scene_seeds'][0]}-"
          f"{manifest['scene_seeds'][1]} ({', '.join(f'{h}x{w}' for h, w in shapes)} px) -> {out}")
    return 0


def _check_training_inputs(args: argparse.Namespace) -> tuple[Path, list[Path], Path, list[list[int]], dict]:
    """--out, --data and --held-out, checked before torch loads: (out, data folders, held-out folder,
    the training scene ranges, the held-out manifest)."""
    from cerlp_vln.fileio import check_output_dir
    from cerlp_vln.train.render_data import read_manifest

    out = check_output_dir(args.out, "--out")
    data, held = [Path(d) for d in args.data], Path(args.held_out)
    ranges = [read_manifest(d)["scene_seeds"] for d in data]
    m_held = read_manifest(held)
    b = m_held["scene_seeds"]
    for d, a in zip(data, ranges):
        if a[0] <= b[1] and b[0] <= a[1]:
            raise InputError(f"--held-out {held}: its scenes {b[0]}-{b[1]} overlap those of --data {d} "
                             f"({a[0]}-{a[1]}; render it with another --seed)")
    if (out / "checkpoint.pt").exists() and not args.resume:
        raise InputError(f"--out {out}: holds a checkpoint; pass --resume to continue it, or another --out")
    if args.resume and not (out / "checkpoint.pt").is_file():
        raise InputError(f"--resume: {out / 'checkpoint.pt'} not found")
    return out, data, held, ranges, m_held


def _step_bar(total: int, desc: str):
    """A tqdm bar and the progress callback of ``supervised.run_steps`` that moves it."""
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit="step", file=sys.stderr)

    def progress(row: dict) -> None:
        bar.n = row["step"]
        bar.set_postfix(loss=f"{row['loss']:.3f}", refresh=False)
        bar.refresh()

    return bar, progress


def _scorer(args: argparse.Namespace) -> int:
    from cerlp_vln.fileio import atomic_write_json

    out, data, held, ranges, m_held = _check_training_inputs(args)
    import torch
    from tqdm import tqdm

    from cerlp_vln.train import scorer as sc
    from cerlp_vln.train.render_data import load_render_data
    from cerlp_vln.train.supervised import plot_loss

    torch.set_num_threads(max(1, torch.get_num_threads()))
    cfg = sc.ScorerTrainConfig(steps=args.steps, batch=args.batch, seed=args.seed)
    out.mkdir(parents=True, exist_ok=True)
    _, preprocess, _ = sc.build_model(cfg)
    shards = {"training": [s for d in data for s in load_render_data(d)[1]], "held-out": load_render_data(held)[1]}
    crops = {}
    for name, frames in shards.items():
        with tqdm(total=sum(len(s.rgb) for s in frames), desc=f"crops ({name})", unit="frame", file=sys.stderr) as bar:
            crops[name] = sc.region_crops(frames, preprocess, bar.update)
    # The held-out scenes split in two: even seeds set the logit scale, odd seeds give the figures.
    calib = crops["held-out"].subset(crops["held-out"].scene % 2 == 0)
    bar, progress = _step_bar(cfg.steps, "train scorer")
    with bar:
        done = sc.train_scorer(cfg, crops["training"], calib, out, args.resume, args.minutes, progress)
    if not done["finished"]:
        print(f"train scorer: stopped at step {done['step']} of {cfg.steps} (--minutes); continue with --resume")
        return 0
    report = sc.evaluate_weights(out / "sim_clip.safetensors", cfg, shards["held-out"], lambda s: s % 2 == 1)
    report.update(training={"config": cfg.__dict__, "data": [d.name for d in data], "held_out": held.name,
                            "scene_seeds": ranges, "held_out_scene_seeds": m_held["scene_seeds"],
                            "logit_scale": done["logit_scale"]})
    atomic_write_json(out / "held_out.json", report)
    plot_loss(out / "metrics.csv", out / "loss.png", "sim-trained CLIP scorer (ours)", "ClipLoss")
    print(json.dumps({k: report[k] for k in ("auroc_by_region", "auroc_by_class")}, indent=1))
    print(f"train scorer: {out / 'sim_clip.safetensors'} (logit scale {done['logit_scale']:.2f}); "
          f"held-out figures in {out / 'held_out.json'}; loss curve {out / 'loss.png'}")
    return 0


def _depth(args: argparse.Namespace) -> int:
    from cerlp_vln.fileio import atomic_write_json

    out, data, held, ranges, m_held = _check_training_inputs(args)
    import torch

    from cerlp_vln.train import depth as dp
    from cerlp_vln.train.render_data import load_render_data
    from cerlp_vln.train.supervised import plot_loss

    torch.set_num_threads(max(1, torch.get_num_threads()))
    size = args.input_size or (128 if args.arch == "conv" else 182)
    cfg = dp.DepthTrainConfig(arch=args.arch, input_size=size, steps=args.steps, batch=args.batch, seed=args.seed,
                              batch_affine=args.batch_affine, grad_weight=args.grad_weight)
    out.mkdir(parents=True, exist_ok=True)
    shards = [s for d in data for s in load_render_data(d)[1]]
    bar, progress = _step_bar(cfg.steps, "train depth")
    with bar:
        done = dp.train_depth(cfg, shards, out, args.resume, args.minutes, progress)
    if not done["finished"]:
        print(f"train depth: stopped at step {done['step']} of {cfg.steps} (--minutes); continue with --resume")
        return 0
    del shards
    report = dp.held_out_errors(out / "sim_depth", cfg, load_render_data(held)[1])
    report.update(training={"config": cfg.__dict__, "data": [d.name for d in data], "held_out": held.name,
                            "scene_seeds": ranges, "held_out_scene_seeds": m_held["scene_seeds"]})
    atomic_write_json(out / "held_out.json", report)
    plot_loss(out / "metrics.csv", out / "loss.png", "sim-trained depth (ours)", "SSI loss (inverse depth)")
    print(f"train depth: {out / 'sim_depth'}; held-out MAE {report['mae_m_per_frame_fit']:.3f} m over 0.5-6 m "
          f"with a per-frame affine fit ({report['frames']} frames); {out / 'held_out.json'}, {out / 'loss.png'}")
    return 0
