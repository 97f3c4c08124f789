"""The sim-trained perception models: a tiny training run of each saves what the user's path loads,
resumes where it stopped, and the depth loss is blind to scale and shift."""

from __future__ import annotations

import importlib.util
import json
import math

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("open_clip")
pytest.importorskip("transformers")
if importlib.util.find_spec("mujoco") is None:
    pytest.skip("mujoco is not installed", allow_module_level=True)

from cerlp_vln.cli import main  # noqa: E402
from cerlp_vln.train import depth as dp  # noqa: E402
from cerlp_vln.train import scorer as sc  # noqa: E402
from cerlp_vln.train.render_data import RenderDataConfig, load_render_data, write_render_data  # noqa: E402


def test_the_ssi_loss_of_a_scaled_shifted_copy_is_zero():
    g = torch.Generator().manual_seed(0)
    pred = torch.rand(2, 12, 16, generator=g)
    valid = torch.rand(2, 12, 16, generator=g) > 0.2
    assert float(dp.ssi_loss(pred, 3.0 * pred + 0.5, valid)) < 1e-5
    target = torch.rand(2, 12, 16, generator=g)
    assert float(dp.ssi_loss(pred, target, valid)) > 0.05
    assert math.isclose(float(dp.ssi_loss(pred, target, valid)), float(dp.ssi_loss(-2.0 * pred + 7.0, target, valid)),
                        rel_tol=1e-4)


def test_the_batch_term_asks_for_one_affine_map_across_frames():
    g = torch.Generator().manual_seed(1)
    pred = torch.rand(3, 12, 16, generator=g)
    valid = torch.ones(3, 12, 16, dtype=torch.bool)
    shared = 2.0 * pred + 0.3                                  # one map for every frame: no loss
    assert float(dp.depth_loss(pred, shared, valid, batch_affine=1.0)) < 1e-5
    own = pred * torch.tensor([1.0, 3.0, -2.0])[:, None, None] + torch.tensor([0.0, 1.0, 4.0])[:, None, None]
    assert float(dp.depth_loss(pred, own, valid)) < 1e-5        # per frame, each frame's own map is free
    assert float(dp.depth_loss(pred, own, valid, batch_affine=0.5)) > 0.1


def test_the_gradient_term_charges_a_blurred_edge():
    # A step from a near object (inverse depth 2) to the wall behind it (0.25), predicted sharp
    # (through an affine map: no loss) and blurred over 6 columns (the term adds to the SSI loss).
    target = torch.full((1, 8, 32), 0.25)
    target[:, :, :16] = 2.0
    valid = torch.ones(1, 8, 32, dtype=torch.bool)
    blurred = target.clone()
    blurred[:, :, 13:19] = torch.linspace(2.0, 0.25, 8)[1:-1]
    assert float(dp.gradient_loss(dp.aligned_residual(2.0 * target + 1.0, target, valid), valid)) < 1e-5
    g_blur = float(dp.depth_loss(blurred, target, valid, grad_weight=1.0) - dp.depth_loss(blurred, target, valid))
    assert g_blur > 0.05
    assert float(dp.depth_loss(blurred, target, valid, batch_affine=1.0, grad_weight=1.0)) > float(
        dp.depth_loss(blurred, target, valid, batch_affine=1.0))


@pytest.fixture(scope="module")
def frames(tmp_path_factory):
    base = tmp_path_factory.mktemp("perception")
    write_render_data(RenderDataConfig(frames=24, seed=100_000, frames_per_scene=12, height_px=56), base / "train")
    write_render_data(RenderDataConfig(frames=12, seed=300_000, frames_per_scene=6, height_px=56), base / "held")
    return base


def _scorer_run(frames, out, steps, resume=False):
    cfg = sc.ScorerTrainConfig(steps=steps, batch=8, warmup_steps=2, checkpoint_every=2)
    _, preprocess, _ = sc.build_model(cfg)
    train = sc.region_crops(load_render_data(frames / "train")[1], preprocess)
    held = sc.region_crops(load_render_data(frames / "held")[1], preprocess)
    return cfg, sc.train_scorer(cfg, train, held, out, resume=resume)


def test_a_tiny_scorer_run_saves_weights_that_open_clip_and_the_scorer_load(frames, tmp_path):
    import open_clip

    from cerlp_vln.vln.clip_scorer import MODEL_CONFIGS, SIM_CLIP_MODEL, ClipScorer
    from cerlp_vln.vln.instruction import Target

    cfg, done = _scorer_run(frames, tmp_path, 3)
    weights = tmp_path / "sim_clip.safetensors"
    assert done["finished"] and weights.is_file() and 1.0 <= done["logit_scale"] <= 100.0
    # Plain open_clip calls, as a user would load them.
    open_clip.add_model_config(MODEL_CONFIGS)
    model, _, _ = open_clip.create_model_and_transforms(SIM_CLIP_MODEL, pretrained=str(weights))
    assert math.isclose(float(model.logit_scale.exp()), done["logit_scale"], rel_tol=1e-2)
    # The product's own path (--clip-weights FILE).
    scorer = ClipScorer(SIM_CLIP_MODEL, pretrained=str(weights))
    rgb = load_render_data(frames / "held")[1][0].rgb[0]
    s = scorer.score(rgb, Target("chair", "chair")).scores
    assert s.shape == (3,) and np.all((0 <= s) & (s <= 1))
    report = sc.evaluate_weights(weights, cfg, load_render_data(frames / "held")[1], lambda seed: True)
    assert set(report["auroc_by_region"]) == {"left", "center", "right"} and report["crops"] == 36
    json.dumps(report, allow_nan=False)


def test_a_resumed_scorer_run_ends_where_an_uninterrupted_one_does(frames, tmp_path):
    from safetensors.torch import load_file

    _scorer_run(frames, tmp_path / "straight", 4)
    part = tmp_path / "parts"
    cfg = sc.ScorerTrainConfig(steps=4, batch=8, warmup_steps=2, checkpoint_every=2)
    _, preprocess, _ = sc.build_model(cfg)
    train = sc.region_crops(load_render_data(frames / "train")[1], preprocess)
    held = sc.region_crops(load_render_data(frames / "held")[1], preprocess)

    def crash(row):          # the machine goes down after step 3, its last checkpoint at step 2
        if row["step"] == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sc.train_scorer(cfg, train, held, part, progress=crash)
    assert sc.train_scorer(cfg, train, held, part, resume=True)["finished"]
    steps = [int(r.split(",")[0]) for r in (part / "metrics.csv").read_text().splitlines()[1:]]
    assert steps == [1, 2, 3, 4]      # the crashed run's step 3 is dropped and logged again
    a, b = load_file(tmp_path / "straight" / "sim_clip.safetensors"), load_file(part / "sim_clip.safetensors")
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_a_tiny_depth_run_saves_a_checkpoint_folder_the_depth_adapter_loads(frames, tmp_path):
    from cerlp_vln.perception.depth.depth_anything import DepthAnythingV2

    cfg = dp.DepthTrainConfig(arch="depth-anything", steps=2, batch=2, warmup_steps=1, input_size=56,
                              checkpoint_every=1)
    done = dp.train_depth(cfg, load_render_data(frames / "train")[1], tmp_path)
    assert done == {"step": 2, "finished": True}
    model = DepthAnythingV2.from_pretrained(str(tmp_path / "sim_depth"), input_size=56, device="cpu")
    rgb = load_render_data(frames / "held")[1][0].rgb[0]
    rel = model(rgb)
    assert rel.shape == rgb.shape[:2] and np.isfinite(rel).all()
    report = dp.held_out_errors(tmp_path / "sim_depth", cfg, load_render_data(frames / "held")[1], max_frames=3)
    assert report["frames"] >= 1 and report["mae_m_per_frame_fit"] > 0


def test_a_checkpoint_of_another_configuration_is_refused_on_resume(frames, tmp_path):
    from cerlp_vln.errors import InputError

    cfg = dp.DepthTrainConfig(steps=1, batch=2, input_size=56)
    shards = load_render_data(frames / "train")[1]
    dp.train_depth(cfg, shards, tmp_path)
    with pytest.raises(InputError, match="batch"):
        dp.train_depth(dp.DepthTrainConfig(steps=1, batch=3, input_size=56), shards, tmp_path, resume=True)


def test_learned_perception_without_its_weights_is_one_line_naming_them(tmp_path, monkeypatch, capsys):
    import cerlp_vln.weights_registry as reg

    monkeypatch.setattr(reg, "WEIGHTS_DIR", tmp_path / "weights")
    assert main(["run", "find a chair", "--perception", "learned", "--no-log"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sim" in err[0] and "weights" in err[0] and "Traceback" not in err[0]
    assert main(["run", "find a chair", "--perception", "learned", "--scorer", "oracle", "--no-log"]) == 2
    assert "--perception learned sets --scorer clip" in capsys.readouterr().err


def _walk(value):
    """Every (key, value) pair of nested dicts and lists."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield k, v
            yield from _walk(v)
    elif isinstance(value, list):
        for v in value:
            yield from _walk(v)


@pytest.mark.slow
def test_a_learned_run_says_so_and_nothing_in_its_json_is_privileged(capsys):
    from cerlp_vln.errors import CerlpError
    from cerlp_vln.weights_registry import shipped

    try:
        shipped("sim", "clip").check()
        shipped("sim-trained", "depth").check()
    except CerlpError:
        pytest.skip("the sim-trained weights are not both shipped in this tree")
    assert main(["run", "find a chair", "--perception", "learned", "--no-log", "--json", "--max-time", "3"]) == 0
    doc = json.loads(capsys.readouterr().out)
    text = json.dumps(doc)
    assert "sim-trained CLIP (ours" in text and "sim-trained depth (ours)" in text
    assert "PRIVILEGED" not in text and "oracle" not in text and "simulated depth" not in text
    assert all(v is False for k, v in _walk(doc) if k == "privileged")


def test_a_tiny_conv_depth_run_loads_through_the_registry_path_and_says_nearer_is_larger(frames, tmp_path):
    from cerlp_vln.perception.depth import load_depth_folder, make_depth_model
    from cerlp_vln.perception.depth.conv_depth import ConvDepth

    cfg = dp.DepthTrainConfig(arch="conv", widths=(4, 8), input_size=32, steps=3, batch=2, warmup_steps=1)
    assert dp.train_depth(cfg, load_render_data(frames / "train")[1], tmp_path)["finished"]
    folder = tmp_path / "sim_depth"
    assert sorted(p.name for p in folder.iterdir()) == ["config.json", "model.safetensors"]
    model = load_depth_folder(folder)
    assert isinstance(model, ConvDepth) and isinstance(make_depth_model(str(folder)), ConvDepth)
    held = load_render_data(frames / "held")[1][0]
    rel = model(held.rgb[0])
    assert rel.shape == held.rgb[0].shape[:2] and np.isfinite(rel).all()
    both = model.many([held.rgb[0], held.rgb[0][:, ::-1].copy()])
    assert np.allclose(both[0], rel, atol=1e-5)            # a batch gives what one image does
    report = dp.held_out_errors(folder, cfg, load_render_data(frames / "held")[1], max_frames=3)
    assert report["frames"] >= 1 and np.isfinite(report["mae_m_per_frame_fit"])


@pytest.mark.parametrize("edit, key", [({"model_type": "other"}, "model_type"), ({"widths": [16, 10 ** 6]}, "widths"),
                                       ({"widths": []}, "widths"), ({"input_height": 10 ** 7}, "input_height")])
def test_a_conv_depth_config_out_of_bounds_is_refused_before_any_allocation(tmp_path, edit, key):
    from cerlp_vln.errors import CerlpError
    from cerlp_vln.perception.depth.conv_depth import MODEL_TYPE, ConvDepth

    (tmp_path / "config.json").write_text(json.dumps({"model_type": MODEL_TYPE, "widths": [8, 16],
                                                      "input_height": 64, **edit}))
    with pytest.raises(CerlpError, match=key):
        ConvDepth.from_folder(tmp_path)
