"""bf16 autocast only where the device computes bf16 natively (train.precision)."""

import pytest

torch = pytest.importorskip("torch")

from cerlp_vln.planning.dclp.config import NetworkConfig  # noqa: E402
from cerlp_vln.train.precision import native_bf16, use_bf16  # noqa: E402
from cerlp_vln.train.sac import Sac  # noqa: E402
from cerlp_vln.train.config import SacConfig  # noqa: E402


def test_bf16_follows_the_request_and_the_hardware():
    assert use_bf16(False, "cpu") is False
    assert use_bf16(True, "cpu") is native_bf16("cpu")
    if not torch.cuda.is_available():
        assert native_bf16("cuda") is False


def test_sac_autocasts_only_where_native():
    net = NetworkConfig(point_widths=(8,), hidden=8, n_hidden=1)
    assert Sac(net, SacConfig(bf16=True)).bf16 is native_bf16("cpu")
    assert Sac(net, SacConfig(bf16=False)).bf16 is False


def test_native_bf16_reads_the_cpu_flags_without_onednn(monkeypatch, tmp_path):
    """Where oneDNN's private test is missing, the CPU flags decide (AMX or AVX512-BF16)."""
    import builtins

    from cerlp_vln.train import precision

    class NoMkldnn:
        def __getattr__(self, name):
            raise AttributeError(name)

    cpuinfo = tmp_path / "cpuinfo"
    real_open = builtins.open
    monkeypatch.setattr(precision.torch.ops, "mkldnn", NoMkldnn(), raising=False)
    monkeypatch.setattr(builtins, "open", lambda p, *a, **k: real_open(cpuinfo if p == "/proc/cpuinfo" else p, *a, **k))
    for flags, expected in (("fpu avx2 fma", False), ("fpu avx512f amx_bf16 amx_tile", True)):
        cpuinfo.write_text(f"flags\t\t: {flags}\n")
        precision.native_bf16.cache_clear()
        assert precision.native_bf16("cpu") is expected
    precision.native_bf16.cache_clear()
