"""``cerlp-vln calibrate``: fit (s1, s2) of a camera + depth model from ArUco images (Alg. 1)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cerlp_vln.errors import InputError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "calibrate", help="fit the scale correction (s1, s2) from images of ArUco markers",
        description="Offline scale calibration (CeRLP Alg. 1): ArUco markers of known size at a near "
                    "and a far distance give metric depth at their corners; a ridge least-squares fit "
                    "maps the depth model's relative inverse depth onto it: 1/Z = s1 * rel + s2.")
    p.add_argument("--camera", type=Path, required=True, help="camera_info YAML (ROS camera_calibration format)")
    p.add_argument("--images", type=Path, required=True, help="folder of calibration images (.png/.jpg)")
    p.add_argument("--marker-size", type=float, required=True, help="marker side length in metres (black square)")
    p.add_argument("--dictionary", default="DICT_4X4_50", help="ArUco dictionary (default: %(default)s)")
    p.add_argument("--rel-depth", type=Path, required=True,
                   help="folder holding NAME.npy, the depth model's relative inverse depth, for each image NAME")
    p.add_argument("--ridge", type=float, default=1e-3, help="ridge lambda; 0 = plain least squares (default: %(default)s)")
    p.add_argument("--min-spread", type=float, default=0.5,
                   help="the marker depths must span at least this many metres (default: %(default)s)")
    p.add_argument("--out", type=Path, help="write the calibration YAML here (read by `scan --calibration`)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    p.set_defaults(func=run)


def _load_samples(images_dir: Path, rel_dir: Path):
    import cv2

    if not images_dir.is_dir():
        raise InputError(f"--images {images_dir}: not a folder")
    if not rel_dir.is_dir():
        raise InputError(f"--rel-depth {rel_dir}: not a folder")
    paths = sorted(p for p in images_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    if not paths:
        raise InputError(f"--images {images_dir}: no .png or .jpg images")
    samples = []
    for p in paths:
        image = cv2.imread(str(p), cv2.IMREAD_COLOR)
        if image is None:
            raise InputError(f"{p}: cannot be read as an image")
        rel_path = rel_dir / f"{p.stem}.npy"
        if not rel_path.is_file():
            raise InputError(f"{p.name}: its relative depth {rel_path} is missing")
        try:
            rel = np.load(rel_path, allow_pickle=False)
        except ValueError as exc:
            raise InputError(f"{rel_path}: not a .npy array ({exc})") from None
        if rel.ndim != 2:
            raise InputError(f"{rel_path}: must be an (H, W) array, got shape {rel.shape}")
        samples.append((p.name, image, rel.astype(np.float32)))
    return samples


def run(args: argparse.Namespace) -> int:
    from cerlp_vln.embodiment import load_camera_info
    from cerlp_vln.perception.calibration import MarkerDetector, calibrate
    from cerlp_vln.perception.scale import CalibrationFile, save_calibration

    intr = load_camera_info(args.camera)
    detector = MarkerDetector(intr, args.marker_size, args.dictionary)
    samples = _load_samples(args.images, args.rel_depth)
    for name, image, _ in samples:
        if image.shape[:2] != (intr.height, intr.width):
            raise InputError(f"{name}: image is {image.shape[1]}x{image.shape[0]} but {args.camera} says "
                             f"{intr.width}x{intr.height}")
    res = calibrate(samples, detector, ridge=args.ridge, min_depth_spread_m=args.min_spread)
    summary = res.summary()
    if args.out:
        save_calibration(args.out, CalibrationFile(
            s1=res.correction.s1, s2=res.correction.s2, camera=str(args.camera), depth_source=str(args.rel_depth),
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
