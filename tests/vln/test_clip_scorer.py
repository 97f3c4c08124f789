"""ClipScorer with seeded random weights of the real ViT-B-32 (no weights can be downloaded here)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from cerlp_vln.errors import CerlpError
from cerlp_vln.vln.instruction import Target
from cerlp_vln.vln.scorer import make_scorer

pytest.importorskip("open_clip")
CHAIR = Target("chair", "chair")


@pytest.fixture(scope="module")
def clip():
    return make_scorer("clip:ViT-B-32", random_weights=True, seed=0)


def image(seed: int = 0, h: int = 120, w: int = 180) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


def test_valid_confidence_vector(clip):
    r = clip.score(image(), CHAIR)
    assert r.scores.shape == (3,) and r.scores.dtype == np.float64
    assert np.all(np.isfinite(r.scores)) and np.all((r.scores >= 0) & (r.scores <= 1))
    assert r.label == "clip:ViT-B-32 (random weights)" and r.privileged is False
    # Free text works too (no known class needed).
    assert clip.score(image(), Target("unicorn", None)).scores.shape == (3,)


def test_scores_match_a_direct_computation(clip):
    # Reference: encode the three crops one by one, softmax over [target, background].
    import torch

    rgb = image(1)
    r = clip.score(rgb, CHAIR)
    text = clip.text_embeddings(CHAIR)                       # (1 + 4 background, D)
    assert text.shape[0] == 1 + len(clip.prompts.background)
    ref = []
    with torch.inference_mode():
        batch = clip.crops_tensor(rgb)
        for i in range(3):
            f = clip.model.encode_image(batch[i:i + 1]).float()
            f = f / f.norm(dim=-1, keepdim=True)
            ref.append(float((clip.model.logit_scale.exp() * f @ text.T).softmax(-1)[0, 0]))
    np.testing.assert_allclose(r.scores, ref, atol=1e-5)


def test_a_batch_of_cameras_scores_as_each_alone_in_one_forward_pass(clip, monkeypatch):
    # Three cameras (DMR1): nine crops through the image encoder once, the same scores as one by one.
    rgbs = [image(10), image(11), image(12)]
    alone = [clip.score(rgb, CHAIR).scores for rgb in rgbs]
    calls = []
    encode = clip.model.encode_image
    monkeypatch.setattr(clip.model, "encode_image", lambda x: (calls.append(x.shape[0]), encode(x))[1])
    batch = clip.score_batch(rgbs, CHAIR)
    assert calls == [9]
    for a, b in zip(alone, batch):
        np.testing.assert_allclose(b.scores, a, atol=1e-5)


def test_a_region_depends_on_its_own_pixels_only(clip):
    rgb = image(2)
    other = rgb.copy()
    other[:, 120:] = 255 - other[:, 120:]   # change the right third (columns 120-179) only
    a, b = clip.score(rgb, CHAIR).scores, clip.score(other, CHAIR).scores
    np.testing.assert_allclose(a[:2], b[:2], atol=1e-6)
    assert abs(a[2] - b[2]) > 1e-6


def test_text_embeddings_are_cached_per_target(clip):
    clip.clear_cache()
    first = clip.score(image(3), CHAIR).scores
    assert list(clip._cache) == ["chair"]
    cached = clip._cache["chair"]
    assert clip.score(image(3), CHAIR).scores.tolist() == first.tolist()
    assert clip._cache["chair"] is cached                  # reused, not recomputed
    clip.text_embeddings(Target("sofa", "sofa"))
    assert list(clip._cache) == ["chair", "sofa"]


@pytest.mark.slow
def test_same_seed_same_model_and_caller_rng_untouched(clip):
    import torch

    torch.manual_seed(123)
    expected = torch.rand(1)
    torch.manual_seed(123)
    again = make_scorer("clip:ViT-B-32", random_weights=True, seed=0)
    assert torch.rand(1).item() == expected.item()          # building did not consume the caller's RNG
    np.testing.assert_allclose(again.score(image(4), CHAIR).scores, clip.score(image(4), CHAIR).scores, atol=1e-6)


def test_weights_are_required_and_errors_say_how_to_supply_them(tmp_path):
    with pytest.raises(CerlpError, match="no weights for clip:ViT-B-32.*pretrained=<local checkpoint"):
        make_scorer("clip:ViT-B-32")
    with pytest.raises(CerlpError, match="not found.*local checkpoint"):
        make_scorer("clip:ViT-B-32", pretrained=str(tmp_path / "missing.bin"))
    with pytest.raises(CerlpError, match="unknown open_clip model"):
        make_scorer("clip:ViT-Q-99", random_weights=True)
    with pytest.raises(CerlpError, match="either"):
        make_scorer("clip:ViT-B-32", pretrained="openai", random_weights=True)


@pytest.mark.slow
def test_an_unreachable_tag_is_a_clear_error():
    # HF_HUB_OFFLINE makes the hub fail at once (online, here, it retries for ~45 s first).
    code = ("from cerlp_vln.vln.scorer import make_scorer\n"
            "from cerlp_vln.errors import CerlpError\n"
            "try:\n    make_scorer('clip:ViT-B-32', pretrained='laion2b_s34b_b79k')\n"
            "except CerlpError as e:\n    print('CERLP', e)\n")
    env = {**os.environ, "HF_HUB_OFFLINE": "1"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.stdout.startswith("CERLP cannot load weights 'laion2b_s34b_b79k'"), out.stdout + out.stderr
    assert "local checkpoint" in out.stdout
