"""The two kernel swaps behind the speed work, timed against what they replaced.

- BasicBlock's time mixing: the N->N kernel-1 Conv1d, now one batched matmul.
- HAN's part gathers and re-orderings: an index over the 132 features, now an
  index_select over the 22 joints (whole 6D blocks).
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

from ..geometry import MOTION_DIM, NUM_JOINTS, ROT6D_DIM
from .timing import interleaved


def kernel_swaps(batch: int, frames: int, width: int, rounds: int) -> dict[str, dict[str, float]]:
    """{"time_mix_<dtype>": {"conv1d_ms", "baddbmm_ms", "speedup"}, "reorder_<dtype>": {...}}
    at (batch, frames, width), the shapes of one BasicBlock / one HAN output."""
    g = torch.Generator().manual_seed(0)
    out = {}
    for dtype, tag in ((torch.float32, "fp32"), (torch.bfloat16, "bf16")):
        h = torch.randn(batch, frames, width, generator=g).to(dtype)
        weight = torch.randn(frames, frames, 1, generator=g).to(dtype)
        bias = torch.randn(frames, generator=g).to(dtype)
        motion = torch.randn(batch, frames, MOTION_DIM, generator=g).to(dtype)
        joints = torch.randperm(NUM_JOINTS, generator=g)
        features = (joints[:, None] * ROT6D_DIM + torch.arange(ROT6D_DIM)).flatten()
        with torch.inference_mode():
            t = interleaved({
                "conv1d": lambda: F.conv1d(h, weight, bias),
                "baddbmm": lambda: torch.baddbmm(bias[:, None], weight[..., 0].expand(batch, -1, -1), h),
                "feature_index": lambda: motion[..., features],
                "joint_index_select": lambda: torch.index_select(motion.unflatten(-1, (-1, ROT6D_DIM)), -2,
                                                                 joints).flatten(-2),
            }, rounds=rounds, warmup=2)
        ms = {k: v.median * 1e3 for k, v in t.items()}
        out[f"time_mix_{tag}"] = {"conv1d_ms": ms["conv1d"], "baddbmm_ms": ms["baddbmm"],
                                  "speedup": ms["conv1d"] / ms["baddbmm"]}
        out[f"reorder_{tag}"] = {"feature_index_ms": ms["feature_index"],
                                 "joint_index_select_ms": ms["joint_index_select"],
                                 "speedup": ms["feature_index"] / ms["joint_index_select"]}
    return out
