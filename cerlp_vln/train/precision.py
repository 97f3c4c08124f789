"""Whether bfloat16 autocast pays on a device: only where the hardware computes it natively.

Measured on this project's 2-core machines (``benchmarks/bench_policy.py``, one BC step of the
actor at batch 256): a Xeon with AMX ran it in 75 ms with bf16 against 100 ms in float32; an AMD
EPYC (Zen 3: AVX2, no AVX-512) in 404 ms with bf16 against 73 ms in float32, because oneDNN
emulates bf16 there. So ``bf16: true`` in a training config means "where native".
"""

from __future__ import annotations

import functools

import torch


@functools.cache
def native_bf16(device: str) -> bool:
    """True if bfloat16 matmuls run natively on ``device`` ("cpu" or "cuda[:i]")."""
    if device.startswith("cuda"):
        return bool(torch.cuda.is_available() and torch.cuda.is_bf16_supported())
    try:   # oneDNN's own test (AVX512-BF16 / AMX); a private op, so fall back to the CPU flags
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        try:
            with open("/proc/cpuinfo") as f:
                flags = f.read()
        except OSError:
            return False
        return "amx_bf16" in flags or "avx512_bf16" in flags


def use_bf16(requested: bool, device: str) -> bool:
    """The config's ``bf16`` on ``device``: requested and native (see the module docstring)."""
    return bool(requested) and native_bf16(device)
