"""Depth models: the simulated model's algebra, and Depth Anything V2's real architecture (random weights)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cerlp_vln.errors import CerlpError
from cerlp_vln.perception.depth import list_depth_models, make_depth_model
from cerlp_vln.perception.depth.base import DepthModel
from cerlp_vln.perception.depth.depth_anything import input_shape
from cerlp_vln.perception.depth.simulated import LABEL, SimulatedRelativeDepth

RGB = np.zeros((40, 60, 3), np.uint8)


def test_simulated_is_the_hidden_affine_map_without_noise():
    depth = np.full((40, 60), 2.0, np.float32)
    depth[:, 30:] = 4.0
    m = SimulatedRelativeDepth(maps={"front": (0.4, 0.05)}, noise_std=0.0, edge_blur_px=0.0)
    rel = m(RGB, depth_m=depth, camera="front")
    # rel = (1/Z - s2) / s1: (0.5 - 0.05) / 0.4 = 1.125 and (0.25 - 0.05) / 0.4 = 0.5
    assert rel.dtype == np.float32 and rel.shape == (40, 60)
    np.testing.assert_allclose(rel[:, :30], 1.125, rtol=1e-6)
    np.testing.assert_allclose(rel[:, 30:], 0.5, rtol=1e-6)
    assert isinstance(m, DepthModel) and m.label == LABEL and "not a depth model" in m.label


def test_simulated_noise_edge_blur_and_per_camera_maps():
    depth = np.full((40, 60), 2.0, np.float32)
    depth[:, 30:] = 4.0
    m = SimulatedRelativeDepth(noise_std=0.02, edge_blur_px=2.0, seed=1)
    assert m.hidden_map("left") != m.hidden_map("right")           # one hidden map per camera
    assert SimulatedRelativeDepth(seed=1).hidden_map("left") == m.hidden_map("left")  # from the seed
    s1, s2 = m.hidden_map("left")
    rel = m(RGB, depth_m=depth, camera="left")
    exact = (1.0 / depth - s2) / s1
    far_from_edge = rel[:, :20] / exact[:, :20] - 1.0
    assert abs(far_from_edge.std() - 0.02) < 0.003                 # multiplicative noise of 2 %
    # At the edge (columns 29 | 30) the blur mixes both sides: column 29 lies strictly between.
    col29 = np.median(rel[:, 29])
    assert exact[0, 30] < col29 < exact[0, 29] * 0.98
    with pytest.raises(CerlpError, match="ground-truth depth_m"):
        m(RGB)


def _simulated_numpy(depth_m, s1, s2, noise_std, edge_blur_px, rng):
    """The simulated model as numpy array operations (the code before the fused kernels)."""
    import cv2

    inv = np.where(np.isfinite(depth_m) & (depth_m > 0), 1.0 / np.maximum(depth_m, 1e-6), 0.0).astype(np.float32)
    if edge_blur_px > 0:
        ref = np.maximum(inv, 1e-3)
        jump = np.zeros(inv.shape, bool)
        jump[:, 1:] |= np.abs(np.diff(inv, axis=1)) > 0.1 * ref[:, 1:]
        jump[1:, :] |= np.abs(np.diff(inv, axis=0)) > 0.1 * ref[1:, :]
        r = max(1, int(np.ceil(2 * edge_blur_px)))
        band = cv2.dilate(jump.astype(np.uint8), np.ones((2 * r + 1, 2 * r + 1), np.uint8)) > 0
        inv = np.where(band, cv2.GaussianBlur(inv, (0, 0), edge_blur_px), inv)
    rel = (inv - np.float32(s2)) / np.float32(s1)
    if noise_std > 0:
        rel = rel * (1.0 + rng.normal(0.0, noise_std, rel.shape)).astype(np.float32)
    return rel.astype(np.float32, copy=False)


@pytest.mark.parametrize("noise_std, blur_px", [(0.01, 1.0), (0.0, 0.0), (0.03, 2.5), (0.0, 1.0)])
def test_simulated_equals_its_numpy_formulation_bit_for_bit(noise_std, blur_px):
    # Every earlier result was made by the numpy formulation: the fused kernels must not move a bit.
    rng = np.random.default_rng(5)
    depth = rng.uniform(0.3, 9.0, (48, 64)).astype(np.float32)
    depth[:, 20:40] = 1.5                                       # a flat object: clean edges
    depth[rng.random(depth.shape) < 0.05] = np.inf               # nothing hit
    depth[0, :5] = (np.nan, 0.0, -1.0, 1e-9, np.float32(3e38))   # invalid, tiny and huge
    m = SimulatedRelativeDepth(noise_std=noise_std, edge_blur_px=blur_px, seed=3)
    m.reseed_noise(11)
    got = [m(None, depth_m=depth, camera="front") for _ in range(2)]   # the stream advances alike
    ref_rng = np.random.default_rng(11)
    want = [_simulated_numpy(depth, *m.hidden_map("front"), noise_std, blur_px, ref_rng) for _ in range(2)]
    for g, w in zip(got, want):
        assert g.dtype == np.float32
        np.testing.assert_array_equal(g.view(np.uint32), w.view(np.uint32))


def test_registry_and_missing_weights_say_how_to_supply_them(tmp_path):
    assert {"simulated", "depth-anything-v2-small", "depth-anything-v2-large"} <= set(list_depth_models())
    with pytest.raises(CerlpError, match="unknown depth model"):
        make_depth_model("midas")
    with pytest.raises(CerlpError, match="huggingface-cli download depth-anything/Depth-Anything-V2-Small-hf"):
        make_depth_model(str(tmp_path / "no_such_folder"))


def test_input_shape_keeps_aspect_in_multiples_of_14():
    # 480x640 at 518: 518/480 = 1.0792; 640 * 1.0792 / 14 = 49.3 -> 49 * 14 = 686; 480 -> 518 = 37 * 14
    assert input_shape(480, 640, 518) == (518, 686)
    # 240x320 at 70: 70/240 * 320 = 93.3 -> 6.67 patches -> 7 -> 98
    assert input_shape(240, 320, 70) == (70, 98)


@pytest.mark.slow
def test_depth_anything_small_architecture_random_weights(tmp_path):
    pytest.importorskip("transformers")
    torch = pytest.importorskip("torch")
    from cerlp_vln.perception.depth.depth_anything import DepthAnythingV2, small_config

    torch.manual_seed(0)
    model = DepthAnythingV2.from_config(small_config(), input_size=70, device="cpu")
    assert sum(p.numel() for p in model.model.parameters()) == 24_785_089  # V2 Small, as published (24.8 M)
    rgb = np.random.default_rng(0).integers(0, 255, (60, 80, 3), dtype=np.uint8)
    out = model(rgb)
    assert out.shape == (60, 80) and out.dtype == np.float32 and np.all(np.isfinite(out))
    # The real loading path: a checkpoint folder as `huggingface-cli download --local-dir` leaves it.
    model.model.save_pretrained(tmp_path)
    again = make_depth_model(str(tmp_path), input_size=70, device="cpu")
    np.testing.assert_allclose(again(rgb), out, rtol=1e-4, atol=1e-4)
    with pytest.raises(CerlpError, match="uint8 RGB"):
        model(rgb.astype(np.float32))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(CerlpError, match="--local-dir DIR"):
        make_depth_model(str(empty))  # a folder without a checkpoint


def test_cameras_of_one_size_go_through_the_network_as_one_batch_with_the_same_output():
    pytest.importorskip("transformers")
    torch = pytest.importorskip("torch")
    from cerlp_vln.perception.depth.depth_anything import DepthAnythingV2
    from cerlp_vln.train.depth import small_sim_config

    torch.manual_seed(0)
    model = DepthAnythingV2.from_config(small_sim_config(), input_size=42, device="cpu")
    rng = np.random.default_rng(1)
    imgs = [rng.integers(0, 255, shape, dtype=np.uint8) for shape in ((30, 40, 3), (30, 40, 3), (24, 48, 3))]
    calls = []
    forward = model.model.forward
    model.model.forward = lambda *a, **k: (calls.append(k["pixel_values"].shape[0]), forward(*a, **k))[1]
    batched = model.many(imgs)
    assert sorted(calls) == [1, 2]          # the two 30x40 images together, the 24x48 one alone
    for img, out in zip(imgs, batched):
        assert out.shape == img.shape[:2]
        np.testing.assert_allclose(out, model(img), rtol=1e-4, atol=1e-5)


@pytest.mark.slow
def test_calibrate_runs_a_depth_model_on_the_images(tmp_path, capsys):
    """`calibrate --depth-model DIR`: the model (real architecture, random weights: the fit is
    meaningless, the wiring is not) runs on every image instead of reading --rel-depth."""
    pytest.importorskip("transformers")
    torch = pytest.importorskip("torch")
    import cv2

    from cerlp_vln.cli import main
    from cerlp_vln.config import CONFIG_ROOT
    from cerlp_vln.embodiment import load_camera_info
    from cerlp_vln.perception.depth.depth_anything import DepthAnythingV2, small_config
    from cerlp_vln.aruco_boards import board_facing_camera
    from cerlp_vln.perception.synthetic_scenes import render_aruco_view

    torch.manual_seed(0)
    DepthAnythingV2.from_config(small_config(), input_size=70, device="cpu").model.save_pretrained(tmp_path / "da")
    cam = CONFIG_ROOT / "cameras" / "flea3_75deg.yaml"
    intr = load_camera_info(cam)
    (tmp_path / "img").mkdir()
    for i, z in enumerate([0.8, 2.5]):
        img, _ = render_aruco_view(intr, [board_facing_camera(0, 0.3, 0.0, 0.0, z)])
        cv2.imwrite(str(tmp_path / "img" / f"v{i}.png"), img)
    rc = main(["calibrate", "--camera", str(cam), "--images", str(tmp_path / "img"), "--marker-size", "0.3",
               "--depth-model", str(tmp_path / "da"), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["n_images"] == 2 and out["n_corners"] == 8 and np.isfinite(out["s1"])
