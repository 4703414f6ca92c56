"""This machine's matmul peak: a square matmul, the best case for every network here."""

from __future__ import annotations

import torch

from .timing import interleaved


def matmul_peaks(size: int = 2048, rounds: int = 5, dtypes: tuple[torch.dtype, ...] = (torch.float32, torch.bfloat16)
                 ) -> dict[str, float]:
    """GFLOP/s of a (size x size) @ (size x size) matmul per dtype ("fp32", "bf16"), median of
    ``rounds`` interleaved calls with the current thread count."""
    g = torch.Generator().manual_seed(0)
    mats = {_name(d): torch.randn(size, size, generator=g).to(d) for d in dtypes}
    with torch.inference_mode():
        timings = interleaved({name: (lambda a=a: a @ a) for name, a in mats.items()}, rounds=rounds, warmup=2)
    flops = 2 * size**3
    return {name: flops / t.median / 1e9 for name, t in timings.items()}


def _name(dtype: torch.dtype) -> str:
    return {torch.float32: "fp32", torch.bfloat16: "bf16"}[dtype]
