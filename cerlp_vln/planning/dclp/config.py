"""The DCLP network's sizes and variants (``NetworkConfig``), apart from the torch modules that
``network.py`` builds from them: a training config or a weights JSON is read and checked
without importing torch (seconds)."""

from __future__ import annotations

from dataclasses import dataclass, field

from cerlp_vln.config import positive

# Bounds on the sizes (a weights JSON is untrusted input, and the network is built from it before
# its weights are read): far above DRL-DCLP's 128 x 4, far below what would exhaust memory.
MAX_WIDTH = 1024
MAX_LAYERS = 8
POINT_LAYERS = ("linear", "conv1d", "scan_conv")
SCAN_KERNEL = 5


@dataclass(frozen=True)
class NetworkConfig:
    """Sizes and variants of the DCLP networks; saved with the weights."""

    point_widths: tuple[int, ...] = (32, 64, 128)   # per-point MLP (DRL-DCLP)
    hidden: int = field(default=128, metadata={"min": 1, "max": MAX_WIDTH})   # width of the MLP after pooling
    n_hidden: int = field(default=4, metadata={"min": 1, "max": MAX_LAYERS})  # layers after pooling (DRL-DCLP: 4)
    # "linear" on [B,N,6] or "conv1d" (repo layout): the same per-point MLP (PointNet). "scan_conv"
    # (ours, an option): 1-D convolutions of SCAN_KERNEL sectors along the ordered scan (circular:
    # a 360 deg scan wraps around), so a point's features see its neighbours (a gap's two edges).
    point_layer: str = "linear"
    head: str = "gmm"                               # "gmm" or "gaussian"
    n_components: int = field(default=4, metadata={"min": 1, "max": 32})  # mixture components (gmm)
    beta_max: float = field(default=0.025, metadata=positive(max=1.0))    # beta < beta_max; keep below range_min_m
    shared_critic_encoder: bool = True              # one encoder for Q1 and Q2 (DRL-DCLP)
    history: int = field(default=1, metadata={"min": 1, "max": 4})  # scans per point (1: the paper's one frame)
    # How the points are pooled into one vector: "max" is PointNet's and the paper's; "mean_max"
    # (ours, an option) appends the mean, which also says how much of the scan is near.
    pooling: str = field(default="max", metadata={"choices": ("max", "mean_max")})

    def __post_init__(self) -> None:
        widths = self.point_widths
        if not (1 <= len(widths) <= MAX_LAYERS and all(isinstance(w, int) and 1 <= w <= MAX_WIDTH for w in widths)):
            raise ValueError(f"point_widths must be 1 to {MAX_LAYERS} widths of 1 to {MAX_WIDTH}, got {list(widths)}")
        if self.point_layer not in POINT_LAYERS:
            raise ValueError(f"point_layer must be one of {', '.join(POINT_LAYERS)}, got {self.point_layer!r}")
        if self.head not in ("gmm", "gaussian"):
            raise ValueError(f"head must be 'gmm' or 'gaussian', got {self.head!r}")
