"""The kernel swaps behind the speed work, timed against what they replaced.

- BasicBlock's time mixing: the N->N kernel-1 Conv1d, now one batched matmul.
- HAN's part gathers and re-orderings: an index over the 132 features, now an
  index_select over the 22 joints (whole 6D blocks).
- TFP's Up (``interp_mlp``): ``F.interpolate`` to N frames then the per-frame MLP, now the
  MLP's first Linear on the ceil(N/s) frames, then the interpolation as one (N, M) matmul
  (they commute), then SiLU and the second Linear; timed alone and forward + backward.
"""

from __future__ import annotations

import copy
import types
from dataclasses import replace

import torch
from torch.nn import functional as F

from ...geometry import MOTION_DIM, NUM_JOINTS, ROT6D_DIM
from ...models.han import HAN, HANConfig, TemporalFeaturePyramid, TFPUpsample
from ..tools.timing import interleaved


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


def _interpolate_first_up(tfp: TemporalFeaturePyramid, mlp: torch.nn.Sequential, low: torch.Tensor) -> torch.Tensor:
    """TFP's Up as it was: F.interpolate to N frames, then the per-frame MLP."""
    high = F.interpolate(low.transpose(1, 2), size=tfp.frames, mode="linear", align_corners=False)
    return mlp(high.transpose(1, 2))


def tfp_up_swap(batch: int, frames: int, width: int, rounds: int, scale: int = 2) -> dict[str, dict[str, float]]:
    """{"tfp_up_<fp32|bf16>": {"interpolate_first_ms", "linear_first_ms", "speedup", and the same
    three with "train_" for forward + backward}} for one TFP scale ``s`` at (batch, frames, width)."""
    torch.manual_seed(0)
    tfp = TemporalFeaturePyramid(HANConfig(latent_dim=width, frames=frames, tfp_scales=(scale,),
                                           tfp_upsample=TFPUpsample.interp_mlp))
    mlp = tfp.upsample[0]
    low = torch.randn(batch, -(-frames // scale), width, requires_grad=True)

    def interpolate_first() -> torch.Tensor:  # what Up computed before
        return _interpolate_first_up(tfp, mlp, low)

    def linear_first() -> torch.Tensor:
        return tfp._up(mlp, low)

    def train(up) -> None:
        up().float().square().mean().backward()

    out = {}
    for tag, bf16 in (("fp32", False), ("bf16", True)):
        def under(call, grad):
            def run():
                with torch.set_grad_enabled(grad), torch.autocast("cpu", torch.bfloat16, enabled=bf16):
                    return call()
            return run
        t = interleaved({"interpolate_first": under(interpolate_first, False), "linear_first": under(linear_first, False),
                         "train_interpolate_first": under(lambda: train(interpolate_first), True),
                         "train_linear_first": under(lambda: train(linear_first), True)}, rounds=rounds, warmup=2)
        ms = {k: v.median * 1e3 for k, v in t.items()}
        out[f"tfp_up_{tag}"] = {**{f"{k}_ms": v for k, v in ms.items()},
                                "speedup": ms["interpolate_first"] / ms["linear_first"],
                                "train_speedup": ms["train_interpolate_first"] / ms["train_linear_first"]}
    return out


def han_tfp_swap(han_cfg: HANConfig, batch: int, rounds: int) -> dict[str, float]:
    """One whole HAN (``han_cfg``) with TFP's Up as it was against as it is, same weights, bf16
    autocast: {"call_before_ms", "call_after_ms", "call_speedup"} for one inference call on
    ``batch`` windows and the same with "train_" for forward + backward (the training step's
    network work, no optimiser)."""
    torch.manual_seed(0)
    after = HAN(replace(han_cfg, tfp_upsample=TFPUpsample.interp_mlp))
    before = copy.deepcopy(after)
    before.tfp._up = types.MethodType(_interpolate_first_up, before.tfp)
    n = han_cfg.frames
    g = torch.Generator().manual_seed(0)
    x, c = torch.randn(batch, n, han_cfg.motion_dim, generator=g), torch.randn(batch, n, han_cfg.sparse_dim, generator=g)
    t = torch.randint(0, 1000, (batch,), generator=g)

    def call(net):
        def run():
            with torch.inference_mode(), torch.autocast("cpu", torch.bfloat16):
                net(x, t, c)
        return run

    def train(net):
        def run():
            with torch.autocast("cpu", torch.bfloat16):
                out = net(x, t, c)
            (out.final.float().square().mean() + out.coarse.float().square().mean()).backward()
        return run

    timed = interleaved({"call_before": call(before), "call_after": call(after),
                         "train_before": train(before), "train_after": train(after)}, rounds=rounds, warmup=2)
    ms = {k: v.median * 1e3 for k, v in timed.items()}
    return {**{f"{k}_ms": v for k, v in ms.items()}, "call_speedup": ms["call_before"] / ms["call_after"],
            "train_speedup": ms["train_before"] / ms["train_after"]}

