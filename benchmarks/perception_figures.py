"""The held-out figures of the shipped sim-trained perception models, as a results-page table.

Reads the weight cards (``cerlp_vln/weights/sim_clip.json``, ``sim_depth.json``: the held-out
report each training run wrote) and, if given, the JSON of ``calibrate --sim --perception learned
--out CAL.json``; writes a ``{"title", "rows"}`` file that ``benchmarks/results_page.py add`` takes:

    python benchmarks/perception_figures.py scorer OUT.json
    python benchmarks/perception_figures.py depth OUT.json [--calibration CAL.json]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cerlp_vln.weights_registry import shipped


def _pct(x: float) -> str:
    return f"{100 * x:.1f}%"


def scorer_rows() -> dict:
    card = shipped("sim", "clip").card
    h, cmd = card["held_out"], card["command"].split("&&")[-1].strip()   # the training step; the data: docs/perception.md
    frac = h["present_fraction"]
    rows = [[f"target-present AUROC, {r} region (a class present = it fills >= {100 * frac:g}% of the region)",
             f"{v:.3f}", cmd] for r, v in h["auroc_by_region"].items()]
    rows += [[f"AUROC, {c}", f"{v:.3f}", cmd] for c, v in h["auroc_by_class"].items()]
    for thr in ("0.65", "0.8"):
        rows.append([f"a score above {thr}: the class is there (precision) / found when there (recall)",
                     f"{_pct(h[f'precision_above_{thr}'])} / {_pct(h[f'recall_above_{thr}'])}", cmd])
    rows.append(["logit scale, set on the held-out scenes of even seeds", f"{card['training']['logit_scale']:.2f}", cmd])
    classes, conf = h["confusion"]["classes"], h["confusion"]["rows_true_cols_predicted"]
    for c, row in zip(classes, conf):
        n = sum(row)
        pred = ", ".join(f"{p} {_pct(k / n)}" for p, k in zip(classes, row) if k)
        rows.append([f"confusion: regions holding only a {c} ({n}), its best-scoring class", pred, cmd])
    for b in h["reliability"]:
        if b["n"]:
            rows.append([f"reliability: scores in {b['bin'][0]:.1f}-{b['bin'][1]:.1f} ({b['n']} region-class pairs)",
                         f"mean score {b['mean_score']:.2f}, present {_pct(b['fraction_present'])}", cmd])
    return {"title": f"The sim-trained CLIP scorer on held-out renders ({h['crops']} regions of scenes "
                     f"{card['training']['held_out_scene_seeds'][0]}-{card['training']['held_out_scene_seeds'][1]}, "
                     "odd seeds)", "rows": rows}


def depth_rows(calibration: Path | None) -> dict:
    card = shipped("sim-trained", "depth").card
    h, cmd = card["held_out"], card["command"].split("&&")[-1].strip()   # the training step; the data: docs/perception.md
    rows = [[f"depth MAE over {h['range_m'][0]:g}-{h['range_m'][1]:g} m after the best per-frame affine fit in "
             f"inverse depth ({h['frames']} held-out frames)", f"{h['mae_m_per_frame_fit']:.3f} m", cmd],
            ["median absolute error, same", f"{h['median_abs_m_per_frame_fit']:.3f} m", cmd],
            ["AbsRel, same", f"{h['abs_rel_per_frame_fit']:.3f}", cmd]]
    if calibration is not None:
        res = json.loads(calibration.read_text())
        lo, hi = res["eval_range_m"]
        for method, s in res["pooled"].items():
            rows.append([f"calibrate --sim --perception learned ({res['robot']}, unseen rooms, {lo:g}-{hi:g} m): "
                         f"{method}", f"MAE {s['mae_m']:.3f} m, RMSE {s['rmse_m']:.3f} m",
                         f"cerlp-vln calibrate --sim --perception learned --robot {res['robot']}"])
    return {"title": "The sim-trained depth model (Depth Anything V2's architecture, small) on held-out renders",
            "rows": rows}


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("model", choices=["scorer", "depth"])
    ap.add_argument("out", type=Path)
    ap.add_argument("--calibration", type=Path, default=None, help="depth: calibrate --sim --out JSON")
    a = ap.parse_args()
    doc = scorer_rows() if a.model == "scorer" else depth_rows(a.calibration)
    a.out.write_text(json.dumps(doc, indent=1))
    print(a.out)
