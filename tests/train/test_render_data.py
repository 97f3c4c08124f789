"""Training renders for the perception models: seeds kept apart, labels from the segmentation,
deterministic, and read back strictly."""

from __future__ import annotations

import importlib.util
import json

import numpy as np
import pytest

from cerlp_vln.cli import main
from cerlp_vln.errors import InputError
from cerlp_vln.train.render_data import (EVAL_SEEDS, LABELS, TRAIN_SEED_MIN, RenderDataConfig, check_training_seeds,
                                         load_render_data, read_manifest, region_fractions, write_render_data)
from cerlp_vln.vln.rules import region_columns

if importlib.util.find_spec("mujoco") is None:
    pytest.skip("mujoco is not installed", allow_module_level=True)


def test_training_scene_seeds_never_overlap_the_evaluations():
    # eval vln draws its rooms and apartments from EVAL_SEEDS; every training range starts above.
    assert TRAIN_SEED_MIN >= EVAL_SEEDS.stop
    assert RenderDataConfig().scenes.start >= EVAL_SEEDS.stop
    big = RenderDataConfig(frames=200_000, frames_per_scene=1)
    assert min(big.scenes) >= EVAL_SEEDS.stop
    check_training_seeds(big.scenes)
    for bad in (range(0, 10), range(9_990, 100_010), range(50_000, 50_010)):
        with pytest.raises(InputError, match="overlap"):
            check_training_seeds(bad)
    with pytest.raises(InputError, match="overlap"):
        RenderDataConfig(seed=5)


def test_region_fractions_count_each_regions_pixels_per_class():
    seg = np.full((4, 9), -1, np.int16)
    seg[:, 0:3] = 0          # left region: object 0 (a chair) everywhere
    seg[:2, 3:6] = 1         # center: object 1 (a wall) in half of it
    ids = np.array([LABELS.index("chair"), LABELS.index("wall")])
    f = region_fractions(seg, ids)
    assert [c for c in region_columns(9)] == [(0, 3), (3, 6), (6, 9)]
    assert f[0, LABELS.index("chair")] == 1.0
    assert f[1, LABELS.index("wall")] == 0.5
    assert f[2].sum() == 0.0


@pytest.fixture(scope="module")
def renders(tmp_path_factory):
    out = tmp_path_factory.mktemp("renders") / "data"
    cfg = RenderDataConfig(frames=30, seed=TRAIN_SEED_MIN + 7, frames_per_scene=15, shard_frames=10,
                           apartment_share=0.5, height_px=60)
    manifest = write_render_data(cfg, out)
    return cfg, out, manifest


def test_renders_hold_what_the_manifest_says_and_labels_match_the_segmentation(renders):
    cfg, out, manifest = renders
    m, shards = load_render_data(out)
    assert m == manifest and m["frames"] == 30 == sum(len(s.rgb) for s in shards)
    assert m["scene_seeds"] == [cfg.seed, cfg.seed + 1]
    for s in shards:
        assert s.rgb.dtype == np.uint8 and s.rgb.shape[1] == 60
        assert set(s.scene_seed) <= {cfg.seed, cfg.seed + 1}
        # The labels are the segmentation's: no class without pixels, each region's fractions sum to <= 1.
        assert np.all(s.fractions.astype(np.float32).sum(-1) <= 1.0 + 1e-2)
        assert np.all((s.segmentation >= 0).any(axis=(1, 2)) == (s.fractions.astype(np.float32).sum((1, 2)) > 0))
    seen = np.concatenate([s.fractions[:, :, :6].astype(np.float32).max(1) for s in shards]).max(0)
    assert (seen > 0).sum() >= 3      # aimed at furniture: several classes in view


def test_renders_are_deterministic_from_the_seed(renders, tmp_path):
    cfg, out, _ = renders
    again = tmp_path / "again"
    write_render_data(cfg, again)
    _, a = load_render_data(out)
    _, b = load_render_data(again)
    assert all(np.array_equal(x.rgb, y.rgb) and np.array_equal(x.depth_m, y.depth_m, equal_nan=True)
               for x, y in zip(a, b))


def test_a_forged_shard_is_refused_from_its_header_before_it_is_read(renders, tmp_path):
    _, out, manifest = renders
    forged = tmp_path / "forged"
    forged.mkdir()
    m = json.loads((out / "manifest.json").read_text())
    shard = m["shards"][0]
    np.savez(forged / shard["file"], rgb=np.zeros((1, 2, 2, 3), np.uint8))
    (forged / "manifest.json").write_text(json.dumps({**m, "shards": [shard]}))
    with pytest.raises(InputError, match="rgb"):
        load_render_data(forged)
    (forged / "manifest.json").write_text(json.dumps({**m, "shards": [{**shard, "file": "../x.npz"}]}))
    with pytest.raises(InputError, match="shards"):
        read_manifest(forged)
    (forged / "manifest.json").write_text(json.dumps({**m, "format": "something else"}))
    with pytest.raises(InputError, match="format"):
        read_manifest(forged)


def test_train_data_refuses_eval_seeds_and_a_folder_in_use(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["train", "data", "--out", str(tmp_path / "a"), "--seed", "5"])
    assert exc.value.code == 2 and "--seed" in capsys.readouterr().err
    used = tmp_path / "used"
    used.mkdir()
    (used / "keep.txt").write_text("mine")
    assert main(["train", "data", "--out", str(used), "--frames", "2"]) == 2
    assert "not empty" in capsys.readouterr().err
    assert main(["train", "data", "--out", str(used), "--frames", "2", "--force"]) == 2
    assert "not render data" in capsys.readouterr().err
    assert (used / "keep.txt").read_text() == "mine" and len(list(used.iterdir())) == 1
