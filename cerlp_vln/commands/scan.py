"""``cerlp-vln scan``: one depth frame -> the robot's virtual laser scan (JSON and a picture)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cerlp_vln.commands.options import integer
from cerlp_vln.embodiment import MAX_SCAN_BINS
from cerlp_vln.errors import InputError
from cerlp_vln.fileio import check_picture_file, load_image_npy


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("scan", help="turn a depth image into the robot's virtual laser scan",
                       description="Metric depth (or relative depth + calibration) of one camera -> "
                                   "virtual scan in sensor_msgs/LaserScan fields (CeRLP Alg. 2).")
    p.add_argument("--robot", required=True, help="robot config: a shipped name (dmr1..dmr7, jackal) or a YAML path")
    p.add_argument("--camera", help="camera name in the robot config (default: the first)")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--depth", type=Path, help="metric depth (m) as an (H, W) .npy")
    src.add_argument("--rel-depth", type=Path, help="relative inverse depth as an (H, W) .npy (needs --calibration)")
    src.add_argument("--example", action="store_true",
                     help="a shipped synthetic corridor scene rendered for this robot's camera")
    p.add_argument("--calibration", type=Path, help="YAML written by `cerlp-vln calibrate` (s1, s2)")
    p.add_argument("--bins", type=integer(minimum=1, maximum=MAX_SCAN_BINS),
                   help=f"angular bins over the scan's field of view, 1..{MAX_SCAN_BINS} (default: the robot's scan.bins)")
    p.add_argument("--json", action="store_true", help="print the scan as one JSON object")
    p.add_argument("--plot", type=Path, help="draw the scan over the robot's footprint into this PNG")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.perception.scale import ScaleCorrection, load_calibration
    from cerlp_vln.perception.visual_to_scan import VisualToScan
    from cerlp_vln.scan import ScanGrid

    if args.calibration and not args.rel_depth:
        raise InputError("--calibration applies to --rel-depth only")
    if args.plot:
        check_picture_file(args.plot, "--plot")
    overrides = [f"scan.bins={args.bins}"] if args.bins is not None else []
    emb = load_embodiment(args.robot, overrides)
    if not emb.cameras:
        raise InputError(f"robot {emb.name} has no cameras")
    cam = emb.camera(args.camera) if args.camera is not None else emb.cameras[0]
    source = ""
    if args.example:
        from cerlp_vln.perception import synthetic_scenes as ex

        metric = ex.render_depth(cam, ex.EXAMPLE_BOXES)
        rel = ex.relative_from_metric(metric, ex.EXAMPLE_S1, ex.EXAMPLE_S2, noise_std=0.005)
        depth = ScaleCorrection(ex.EXAMPLE_S1, ex.EXAMPLE_S2).metric_depth(rel)
        source = "synthetic example scene (analytic render, simulated relative depth + its calibration)"
    elif args.depth:
        depth = load_image_npy(args.depth, "--depth")
        source = str(args.depth)
    else:
        if not args.calibration:
            raise InputError("--rel-depth needs --calibration CAL.yaml (from `cerlp-vln calibrate`)")
        depth = load_calibration(args.calibration).correction.metric_depth(load_image_npy(args.rel_depth, "--rel-depth"))
        source = f"{args.rel_depth} corrected by {args.calibration}"
    if not np.any(np.isfinite(depth) & (depth > 0)):
        print(f"cerlp-vln scan: warning: {source}: no valid depth pixel (every one NaN, infinite or <= 0): "
              "the scan sees nothing", file=sys.stderr)
    sc = emb.scan
    v2s = VisualToScan(emb, ScanGrid(sc.bins, np.deg2rad(sc.fov_deg), sc.range_min, sc.range_max))
    scan = v2s.camera_scan(cam, depth)
    if args.plot:
        from cerlp_vln.plots import plot_scan

        plot_scan(scan, emb.body, args.plot, title=f"{emb.name} / {cam.name}: {source}")
    if args.json:
        print(json.dumps(scan.to_laserscan_dict()))
        return 0
    hit = scan.ranges < scan.range_max
    print(f"robot {emb.name}, camera {cam.name} ({depth.shape[1]}x{depth.shape[0]}), depth: {source}")
    print(f"h_min {v2s.h_min:.2f} m < z < h_max {v2s.h_max:.2f} m; {scan.grid.bins} bins, {int(hit.sum())} with a return")
    if hit.any():
        k = int(np.argmin(scan.ranges))
        ang = np.rad2deg(scan.grid.angles()[k])
        print(f"nearest obstacle {scan.ranges[k]:.2f} m at {ang:+.1f} deg (left positive)")
    if args.plot:
        print(f"picture: {args.plot}")
    return 0
