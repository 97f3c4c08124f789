"""``cerlp-vln calibrate``: fit (s1, s2) of a camera + depth model from ArUco images (Alg. 1)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cerlp_vln.commands.options import integer, non_negative, number, seed
from cerlp_vln.errors import InputError
from cerlp_vln.fileio import check_output_file, load_image_npy, read_image

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")
# ArUco reads a marker's 4x4 cells and its border from about this many pixels a side; a board
# farther than that from a camera is never detected, and the fit would have nothing to fit.
MIN_MARKER_PX = 12.0


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate", help="fit the scale correction (s1, s2) from images of ArUco markers",
        description="Offline scale calibration (CeRLP Alg. 1): ArUco markers of known size at a near "
                    "and a far distance give metric depth at their corners; a ridge least-squares fit "
                    "maps the depth model's relative inverse depth onto it: 1/Z = s1 * rel + s2.")
    p.add_argument("--camera", type=Path, help="camera_info YAML (ROS camera_calibration format); required without --sim")
    p.add_argument("--images", type=Path, help="folder of calibration images (.png/.jpg); required without --sim")
    p.add_argument("--marker-size", type=number(minimum=0.005, maximum=5.0),
                   help="marker side length in metres (black square), 0.005-5; required without --sim "
                        "(default there: 0.5)")
    p.add_argument("--dictionary", default="DICT_4X4_50", help="ArUco dictionary (default: %(default)s)")
    p.add_argument("--rel-depth", type=Path,
                   help="folder holding NAME.npy, the depth model's relative inverse depth, for each image NAME")
    p.add_argument("--depth-model",
                   help="instead of --rel-depth: run this depth model on each image (depth-anything-v2-small|base|large "
                        "from the local cache, or a local checkpoint folder)")
    p.add_argument("--ridge", type=non_negative, default=1e-3,
                   help="ridge lambda, >= 0; 0 = plain least squares (default: %(default)s)")
    p.add_argument("--min-spread", type=non_negative, default=0.5,
                   help="the marker depths must span at least this many metres (default: %(default)s)")
    p.add_argument("--out", type=Path, help="write the calibration YAML here (read by `scan --calibration`); with --sim: the results as JSON")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    sim = p.add_argument_group("simulation (--sim): boards rendered by MuJoCo, simulated relative depth or a depth model, "
                               "then the Table I evaluation and the ablation on unseen room frames")
    sim.add_argument("--sim", action="store_true", help="calibrate the cameras of --robot in simulation")
    sim.add_argument("--perception", choices=["learned", "privileged"], default=None,
                     help="learned: the sim-trained depth model (ours) on the rendered images, as --depth-model "
                          "sim-trained; privileged: simulated depth (the renderer's, through a hidden map; the default)")
    sim.add_argument("--robot", default="dmr1", help="robot config whose cameras are calibrated (default: %(default)s)")
    # Bounds: a board beyond 100 m, a noise std above 100% or a blur wider than 50 px is no camera's.
    sim.add_argument("--near", type=number(above=0.0, maximum=100.0), default=1.0,
                     help="near board distance, m, (0, 100] (default: %(default)s)")
    sim.add_argument("--far", type=number(above=0.0, maximum=100.0), default=3.0,
                     help="far board distance, m, beyond --near, at most 100 (default: %(default)s)")
    sim.add_argument("--noise", type=number(minimum=0.0, maximum=1.0), default=0.01,
                     help="simulated depth: relative noise std of its output, 0-1 (default: %(default)s)")
    sim.add_argument("--edge-blur", type=number(minimum=0.0, maximum=50.0), default=1.0,
                     help="simulated depth: blur sigma at depth edges, px, 0-50 (default: %(default)s)")
    sim.add_argument("--test-rooms", type=integer(minimum=1, maximum=100), default=3,
                     help="rooms rendered for the evaluation (default: %(default)s)")
    sim.add_argument("--seed", type=seed, default=0, help="hidden maps, noise and rooms, >= 0 (default: %(default)s)")
    p.set_defaults(func=run)


def _load_samples(images_dir: Path, rel_dir: Path | None, depth_model=None):
    """(name, BGR image, relative inverse depth) per image: from NAME.npy in ``rel_dir``, or
    computed by ``depth_model`` (RGB in)."""
    if not images_dir.is_dir():
        raise InputError(f"--images {images_dir}: not a folder")
    if depth_model is None and not rel_dir.is_dir():
        raise InputError(f"--rel-depth {rel_dir}: not a folder")
    paths = sorted(p for p in images_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not paths:
        raise InputError(f"--images {images_dir}: no .png or .jpg images")
    samples = []
    for p in paths:
        image = read_image(p, "--images")
        if depth_model is not None:
            samples.append((p.name, image, depth_model(np.ascontiguousarray(image[..., ::-1]))))
            continue
        rel_path = rel_dir / f"{p.stem}.npy"
        if not rel_path.is_file():
            raise InputError(f"{p.name}: its relative depth {rel_path} is missing")
        samples.append((p.name, image, load_image_npy(rel_path, "relative depth")))
    return samples


def _check_depth_model(args: argparse.Namespace) -> None:
    """--depth-model names a model that runs on photographs, before any image is read: a known
    model or a local checkpoint folder; --sim calibrates simulated depth and takes none."""
    from cerlp_vln.perception.depth import DEPTH_MODELS

    if args.perception is not None and not args.sim:
        raise InputError("--perception applies to --sim (the robot's cameras in simulation)")
    if args.perception is not None:
        want = {"learned": "sim-trained", "privileged": None}[args.perception]
        if args.depth_model is not None and args.depth_model != want:
            raise InputError(f"--perception {args.perception} calibrates "
                             f"{want or 'simulated depth'}; drop --depth-model {args.depth_model} or --perception")
        args.depth_model = want
    name = args.depth_model
    if name is None:
        return
    photo_models = [m for m in DEPTH_MODELS if m != "simulated"]
    if name not in photo_models and not Path(name).expanduser().is_dir():
        raise InputError(f"--depth-model {name!r}: not a depth model that runs on photographs "
                         f"({', '.join(photo_models)}) or a local checkpoint folder")


def _check_board_distances(emb, near_m: float, far_m: float, marker_m: float) -> None:
    """--near and --far at which every camera of ``emb`` can see a whole marker and read it: one
    that no camera could detect would leave the fit with no corners (s1 = nan)."""
    for cam in emb.cameras:
        intr = cam.intrinsics
        far_px = intr.fx * marker_m / far_m
        if far_px < MIN_MARKER_PX:
            raise InputError(f"--far {far_m:g}: a {marker_m:g} m marker spans {far_px:.1f} px in camera {cam.name}, "
                             f"too few to be read (>= {MIN_MARKER_PX:g} px: --far at most "
                             f"{intr.fx * marker_m / MIN_MARKER_PX:.1f} m)")
        near_px = intr.fy * marker_m / near_m
        if near_px > min(intr.width, intr.height):
            raise InputError(f"--near {near_m:g}: a {marker_m:g} m marker spans {near_px:.0f} px in camera {cam.name}, "
                             f"more than its {intr.width}x{intr.height} image (--near at least "
                             f"{intr.fy * marker_m / min(intr.width, intr.height):.2f} m)")


def run(args: argparse.Namespace) -> int:
    _check_depth_model(args)
    if args.sim:
        return run_sim(args)
    missing = [flag for flag, v in (("--camera", args.camera), ("--images", args.images),
                                    ("--marker-size", args.marker_size)) if v is None]
    if (args.rel_depth is None) == (args.depth_model is None):
        missing.append("exactly one of --rel-depth / --depth-model")
    if missing:
        raise InputError(f"{', '.join(missing)} required (or --sim to calibrate simulated cameras)")
    if args.out:
        check_output_file(args.out, "--out")
    from cerlp_vln.embodiment import load_camera_info
    from cerlp_vln.perception.calibration import MarkerDetector, calibrate
    from cerlp_vln.perception.scale import CalibrationFile, save_calibration

    intr = load_camera_info(args.camera)
    detector = MarkerDetector(intr, args.marker_size, args.dictionary)
    model = None
    if args.depth_model:
        from cerlp_vln.perception.depth import make_depth_model

        model = make_depth_model(args.depth_model)
    samples = _load_samples(args.images, args.rel_depth, model)
    for name, image, _ in samples:
        if image.shape[:2] != (intr.height, intr.width):
            raise InputError(f"{name}: image is {image.shape[1]}x{image.shape[0]} but {args.camera} says "
                             f"{intr.width}x{intr.height}")
    res = calibrate(samples, detector, ridge=args.ridge, min_depth_spread_m=args.min_spread)
    summary = res.summary()
    if args.out:
        save_calibration(args.out, CalibrationFile(
            s1=res.correction.s1, s2=res.correction.s2, camera=str(args.camera), depth_source=str(args.depth_model or args.rel_depth),
            n_images=res.n_images, n_corners=res.n_corners, depth_min_m=res.depth_min_m,
            depth_max_m=res.depth_max_m, rmse_inv_depth=res.rmse_inv_depth, rmse_depth_m=res.rmse_depth_m,
            ridge=res.ridge))
        summary["out"] = str(args.out)
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"scale calibration from {res.n_images} images, {res.n_corners} marker corners "
          f"at {res.depth_min_m:.2f}-{res.depth_max_m:.2f} m")
    for p in res.per_image:
        print(f"  {p['image']}: {p['markers']} markers" + (f" at {p['depth_m']} m" if p["markers"] else ""),
              file=sys.stdout)
    print(f"s1 = {res.correction.s1:.6g}, s2 = {res.correction.s2:.6g}  (1/Z = s1 * rel + s2, ridge {res.ridge:g})")
    print(f"residuals: inverse depth RMSE {res.rmse_inv_depth:.4g} 1/m; depth RMSE {res.rmse_depth_m:.4f} m, "
          f"max |error| {res.max_abs_depth_error_m:.4f} m")
    if args.out:
        print(f"written: {args.out}")
    return 0


def run_sim(args: argparse.Namespace) -> int:
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.perception.depth.simulated import SimulatedRelativeDepth
    from cerlp_vln.app.assembly import SimCalibrationConfig
    from cerlp_vln.evaluation.sim_calibration import MAIN_FIT, run_sim_calibration

    if args.test_rooms < 1:
        raise InputError(f"--test-rooms must be >= 1, got {args.test_rooms}")
    if not args.far > args.near:
        raise InputError(f"--far ({args.far} m) must be beyond --near ({args.near} m)")
    if args.out:
        check_output_file(args.out, "--out")
    emb = load_embodiment(args.robot)
    _check_board_distances(emb, args.near, args.far, args.marker_size or 0.5)
    cfg = SimCalibrationConfig(marker_size_m=args.marker_size or 0.5, near_m=args.near, far_m=args.far,
                               ridge=args.ridge, test_rooms=args.test_rooms, dictionary=args.dictionary, seed=args.seed)
    if args.ridge < 0:
        raise InputError(f"--ridge must be >= 0, got {args.ridge}")
    if args.depth_model is not None:     # a depth model on the rendered images (--perception learned: ours)
        from cerlp_vln.perception.depth import make_depth_model

        model = make_depth_model(args.depth_model)
    else:
        model = SimulatedRelativeDepth(noise_std=args.noise, edge_blur_px=args.edge_blur, seed=args.seed)
    bar = None
    if sys.stderr.isatty() and not args.json:
        from tqdm import tqdm

        bar = tqdm(total=len(emb.cameras) + args.test_rooms, desc="calibrate --sim", file=sys.stderr)
    res = run_sim_calibration(emb, model, cfg, progress=(lambda msg: (bar.set_postfix_str(msg), bar.update(1)))
                              if bar else None)
    if bar:
        bar.close()
    if args.out:
        from cerlp_vln.fileio import atomic_write_json

        atomic_write_json(args.out, res)
    if args.json:
        print(json.dumps(res))
        return 0
    lo, hi = res["eval_range_m"]
    print(f"scale calibration in simulation: robot {res['robot']}, depth: {res['depth_source']}")
    for cam, r in res["cameras"].items():
        fit = r["fits"][MAIN_FIT]   # finite: run_sim_calibration refuses a camera without one
        hidden = (f"hidden s1 = {r['hidden_map'][0]:.4f}, s2 = {r['hidden_map'][1]:.4f};  "
                  if np.isfinite(r["hidden_map"][0]) else "")
        print(f"  {cam}: {hidden}fitted s1 = {fit['s1']:.4f}, s2 = {fit['s2']:.4f} from {fit['n_corners']} "
              f"corners at {fit['depth_min_m']:.2f}-{fit['depth_max_m']:.2f} m")
    print(f"metric depth on unseen room frames, ground truth in {lo:g}-{hi:g} m, all cameras pooled:")
    print(f"  {'method':48s} {'MAE (m)':>9s} {'RMSE (m)':>9s} {'valid':>7s}")
    for method, s in res["pooled"].items():
        print(f"  {method:48s} {s['mae_m']:9.4f} {s['rmse_m']:9.4f} {s['valid_fraction']:7.3f}")
    if args.out:
        print(f"written: {args.out}")
    return 0
