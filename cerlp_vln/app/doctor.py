"""``cerlp-vln doctor``: what this machine has, and what follows for the offline defaults.

Each check is one line: the renderer (MuJoCo's offscreen GL backend and a frame's render time),
the CLIP and Depth Anything weights (found or not, and how to get them), rclpy, a GPU, and the
shipped DCLP weights' checksum. The offline defaults (``run`` / ``eval vln``: the simulator,
simulated depth, the oracle scorer, DCLP) need only the renderer and the DCLP weights; the rest
is optional and says what it unlocks.
"""

from __future__ import annotations

import importlib.util
import os
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class Check:
    name: str
    ok: bool
    detail: str
    required: bool          # the offline defaults cannot run without it


def check_renderer() -> Check:
    from cerlp_vln.app.episode import scaled_embodiment
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.sim.rooms import generate_room
    from cerlp_vln.sim.scene3d import Scene3D

    room = generate_room(0)
    cam = scaled_embodiment(load_embodiment("dmr1"), 320).cameras[0]
    with Scene3D(room.scene, cam.intrinsics.width, cam.intrinsics.height) as scene:
        scene.render(room.start_pose, cam)                 # the first frame compiles shaders
        t0, n = time.perf_counter(), 10
        for _ in range(n):
            scene.render(room.start_pose, cam, segmentation=False)
        ms = (time.perf_counter() - t0) / n * 1e3
    backend = os.environ.get("MUJOCO_GL", "?")
    return Check("renderer", True, f"MuJoCo offscreen, {backend.upper()}: {cam.intrinsics.width}x"
                 f"{cam.intrinsics.height} RGB + depth in {ms:.1f} ms", True)


def check_clip() -> Check:
    from cerlp_vln.vln.scorer import make_scorer

    tag = "laion2b_s34b_b79k"   # open_clip's ViT-B-32 tag (configs/vln: clip:ViT-B-32)
    try:
        make_scorer("clip:ViT-B-32", pretrained=tag)
    except Exception as exc:  # noqa: BLE001 (open_clip / hub errors of many kinds: "not found" is the answer)
        del exc
        return Check("CLIP weights", False, f"ViT-B-32 ({tag}) not found: the oracle scorer (privileged) stands in. "
                     "Get them on a connected machine: python -c \"import open_clip; open_clip."
                     f"create_model_and_transforms('ViT-B-32', pretrained='{tag}')\", then copy its Hugging Face "
                     "cache (HF_HOME) here, or pass the .bin as --clip-weights FILE", False)
    return Check("CLIP weights", True, f"ViT-B-32 ({tag}) loads: --scorer clip works", False)


def check_decision_rate(robot: str = "dmr1") -> Check:
    """What one high-level decision through the default config's CLIP model costs here (random
    weights: the same cost as trained ones) against the decision period: every camera of the
    default robot and the stop's two crops, as one batch. Over the period, lockstep decisions
    would hold the control loop that long."""
    from cerlp_vln.app.episode import EpisodeConfig, scaled_embodiment
    from cerlp_vln.embodiment import load_embodiment
    from cerlp_vln.vln.config import load_vln_config
    from cerlp_vln.vln.instruction import Target
    from cerlp_vln.vln.scorer import make_scorer

    cfg = load_vln_config("default")
    model = cfg.scorer if cfg.scorer.startswith("clip:") else "clip:ViT-B-32"
    emb = scaled_embodiment(load_embodiment(robot), EpisodeConfig().render_width)
    scorer = make_scorer(model, random_weights=True)
    k = emb.cameras[0].intrinsics
    images = [np.zeros((k.height, k.width, 3), np.uint8)] * (len(emb.cameras) + 2)
    scorer.score_targets(images, (Target("chair", "chair"),))          # warm-up: first-call paths
    t0 = time.perf_counter()
    scorer.score_targets(images, (Target("chair", "chair"),))
    cost_s, period_s = time.perf_counter() - t0, 1.0 / cfg.decision_rate_hz
    what = f"{model} decision ({emb.name}: {len(images)} images, {3 * len(images)} crops) takes {cost_s:.1f} s here"
    if cost_s <= period_s:
        return Check("decision rate", True, f"{what}, within the {period_s:g} s decision period", False)
    return Check("decision rate", False, f"{what}, over the {period_s:g} s decision period: keep the ROS node's "
                 "decisions: async (its default) so the control loop does not wait for it; lockstep "
                 f"(and run / eval) would hold each control tick that asks {cost_s:.1f} s", False)


def check_depth_anything() -> Check:
    from cerlp_vln.perception.depth import make_depth_model

    try:
        make_depth_model("depth-anything-v2-small")
    except Exception as exc:  # noqa: BLE001
        from cerlp_vln.perception.depth.depth_anything import HUB_IDS

        del exc
        return Check("Depth Anything weights", False, "V2 Small not found: --depth simulated stands in. Get them on "
                     f"a connected machine: huggingface-cli download {HUB_IDS['depth-anything-v2-small']} "
                     "--local-dir DIR, copy DIR here, then --depth DIR", False)
    return Check("Depth Anything weights", True, "V2 Small loads: --depth depth-anything-v2-small works", False)


def check_rclpy() -> Check:
    found = importlib.util.find_spec("rclpy") is not None
    return Check("rclpy", found, "present: `cerlp-vln ros` and `sim-ros` run" if found else
                 "absent: no ROS 2 node (pip install 'cerlp-vln[ros]')", False)


def check_gpu() -> Check:
    try:
        import torch
    except ImportError:
        return Check("GPU", False, "torch is not installed (pip install 'cerlp-vln[ml]')", False)
    if torch.cuda.is_available():
        names = ", ".join(torch.cuda.get_device_name(i) for i in range(torch.cuda.device_count()))
        return Check("GPU", True, f"CUDA: {names} (CLIP and Depth Anything run there)", False)
    return Check("GPU", False, f"none (torch {torch.__version__} on {os.cpu_count()} CPU cores: models run on CPU)",
                 False)


def check_dclp_weights() -> Check:
    import hashlib
    import json

    from cerlp_vln.planning.dclp.policy import SHIPPED_WEIGHTS, config_path

    if not SHIPPED_WEIGHTS.is_file():
        return Check("DCLP weights", False, f"{SHIPPED_WEIGHTS} missing: reinstall cerlp-vln, or --planner dwa", True)
    digest = hashlib.sha256(SHIPPED_WEIGHTS.read_bytes()).hexdigest()
    try:
        meta = json.loads(config_path(SHIPPED_WEIGHTS).read_text())
        expected = meta.get("sha256")
    except (OSError, ValueError):
        expected = None
    if digest != expected:
        return Check("DCLP weights", False, f"{SHIPPED_WEIGHTS.name} SHA-256 {digest[:12]}... does not match "
                     f"{config_path(SHIPPED_WEIGHTS).name} ({str(expected)[:12]}...): reinstall, or --planner dwa",
                     True)
    trained = meta.get("trained", {})
    how = f", trained by {trained['phase']}" if isinstance(trained, dict) and trained.get("phase") else ""
    return Check("DCLP weights", True, f"{SHIPPED_WEIGHTS.name} SHA-256 {digest[:12]}... matches its config{how}",
                 True)


def check_learned_perception() -> Check:
    """The shipped sim-trained scorer and depth model: present and matching their cards' checksums."""
    from cerlp_vln.errors import CerlpError
    from cerlp_vln.weights_registry import shipped

    found = []
    for name, kind in (("sim", "clip"), ("sim-trained", "depth")):
        try:
            w = shipped(name, kind)
            w.check()
        except CerlpError as exc:
            return Check("learned perception", False, f"{exc}: --perception learned cannot run", False)
        found.append(f"{w.label} ({'--clip-weights' if kind == 'clip' else '--depth'} {name})")
    return Check("learned perception", True, "; ".join(found) + ": --perception learned works", False)


CHECKS: tuple[tuple[str, Callable[[], Check]], ...] = (
    ("renderer", check_renderer), ("DCLP weights", check_dclp_weights), ("CLIP weights", check_clip),
    ("learned perception", check_learned_perception),
    ("decision rate", check_decision_rate), ("Depth Anything weights", check_depth_anything), ("rclpy", check_rclpy),
    ("GPU", check_gpu))


def run_checks() -> list[Check]:
    """Every check; one that raises is a failed check naming the error, never a crash."""
    out = []
    for name, fn in CHECKS:
        try:
            out.append(fn())
        except Exception as exc:  # noqa: BLE001
            required = name in ("renderer", "DCLP weights")
            out.append(Check(name, False, " ".join(f"{type(exc).__name__}: {exc}".split()), required))
    return out
