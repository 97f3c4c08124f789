"""Assemble a Navigator for simulation from names (what the CLI's options say)."""

from __future__ import annotations

from cerlp_vln.app.navigator import Navigator
from cerlp_vln.embodiment import Embodiment
from cerlp_vln.errors import CerlpError

SCORERS = ("auto", "clip", "oracle")
DEPTHS_NOTE = "simulated | ground-truth | depth-anything-v2-small|base|large | a local checkpoint folder"


def build_scorer(choice: str, vln_cfg, clip_weights: str | None):
    """``auto``: CLIP where its weights load, else the (privileged) oracle; says which."""
    from cerlp_vln.vln.scorer import make_scorer

    if choice not in SCORERS:
        raise CerlpError(f"--scorer must be one of {', '.join(SCORERS)}, got {choice!r}")
    clip_key = vln_cfg.scorer if vln_cfg.scorer.startswith("clip:") else "clip:ViT-B-32"
    pretrained = clip_weights or vln_cfg.pretrained
    if choice in ("auto", "clip"):
        try:
            kw = vln_cfg.scorer_kwargs() if vln_cfg.scorer.startswith("clip:") else {}
            kw["pretrained"] = pretrained
            return make_scorer(clip_key, **kw), ""
        except CerlpError as exc:
            if choice == "clip":
                raise
            reason = str(exc).split(":")[0]
            oracle = make_scorer("oracle", fraction_scale=vln_cfg.oracle.fraction_scale)
            return oracle, f"CLIP weights did not load ({reason}); using the oracle"
    return make_scorer("oracle", fraction_scale=vln_cfg.oracle.fraction_scale), ""


def build_navigator(emb: Embodiment, planner_name: str, depth: str, scorer, vln_cfg, depth_noise: float = 0.01,
                    seed: int = 0, control_period_s: float = 0.1) -> tuple[Navigator, str]:
    """A Navigator for ``emb`` with the named planner and depth source; returns it and the depth label."""
    from cerlp_vln.app.episode import calibrate_in_sim
    from cerlp_vln.planning import make_planner
    from cerlp_vln.vln.high_level import HighLevelPlanner
    from cerlp_vln.vln.prompts import load_prompts

    planner = make_planner(planner_name)
    cam = emb.camera(vln_cfg.camera) if any(c.name == vln_cfg.camera for c in emb.cameras) else emb.cameras[0]
    hl = HighLevelPlanner(vln_cfg, cam, scorer, load_prompts(vln_cfg.prompts))
    period_s = 1.0 / vln_cfg.decision_rate_hz
    if depth == "ground-truth":
        return (Navigator(emb, planner, None, None, hl, period_s, control_period_s),
                "ground-truth metric depth from the renderer (no depth model)")
    from cerlp_vln.perception.depth import make_depth_model

    kw = {"noise_std": depth_noise, "seed": seed} if depth == "simulated" else {}
    model = make_depth_model(depth, **kw)
    corrections = calibrate_in_sim(emb, model)
    label = getattr(model, "label", depth) + "; scale calibrated in simulation (Alg. 1, near + far ArUco boards)"
    return Navigator(emb, planner, model, corrections, hl, period_s, control_period_s), label
