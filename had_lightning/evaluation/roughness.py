"""Output roughness of a HAN's coarse prediction: |Δ³x| / |Δ¹x| over time (issue 13's TFP study).

A smooth signal has small third differences for its first differences (a sinusoid of
period P frames: (2π/P)² ≈ 0.001 at P = 200); frame-to-frame noise makes the ratio
large (white noise: 20/2 = 10 in mean-square terms, ~3.2 in mean-absolute). The ratio is
scale-free, so networks and the ground truth compare directly; jitter (the protocol's
metric) is |Δ³| of positions alone and so mixes roughness with amplitude.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor

from ..data.features import SequenceFeatures


def roughness_sums(x: Tensor) -> tuple[float, float]:
    """x: (..., T, F) -> (sum |Δ³x|, sum |Δ¹x| · (T-3)/(T-1)): the two sums whose ratio is
    the roughness, with Δ¹'s sum rescaled to Δ³'s count of frames so windows pool exactly."""
    d1 = x.diff(dim=-2)  # (..., T-1, F)
    d3 = d1.diff(n=2, dim=-2)  # (..., T-3, F)
    frames = x.shape[-2]
    return float(d3.abs().sum()), float(d1.abs().sum()) * (frames - 3) / (frames - 1)


def roughness(x: Tensor) -> float:
    """x: (..., T, F), T >= 4 -> mean |Δ³x| / mean |Δ¹x| over time and features."""
    third, first = roughness_sums(x)
    return third / first


@dataclass
class RoughnessRow:
    network: str
    step: int  # the diffusion step k of the noisy input the network denoised
    coarse: float  # roughness of the coarse x̂ (the SP/AP head's output)
    final: float  # roughness after HMR
    truth: float  # roughness of the ground truth x0 on the same windows


def windows_of(sequences: list[SequenceFeatures], window: int) -> tuple[Tensor, Tensor]:
    """Every take cut into non-overlapping ``window``-frame windows: sparse (W, N, 54), rot6d (W, N, 132)."""
    sparse, motion = [], []
    for seq in sequences:
        for start in range(0, seq.num_frames - window + 1, window):
            sparse.append(seq.sparse[start:start + window])
            motion.append(seq.rot6d[start:start + window])
    return torch.stack(sparse).float(), torch.stack(motion).float()


@torch.inference_mode()
def coarse_roughness(module, sequences: list[SequenceFeatures], steps: tuple[int, ...] = (999, 500, 100, 0),
                     batch: int = 32, seed: int = 0) -> list[RoughnessRow]:
    """Roughness of each HAN's x0 estimates of the val windows noised to each of ``steps``.

    module: a trained MotionModule (its networks, schedule and normalisation). The noise
    is seeded, the same for every network, so the rows compare like with like.
    """
    from ..models import HAN

    sparse, motion = windows_of(sequences, module.cfg.data.window)
    x0 = (motion - module.mean) / module.std  # (W, N, 132) normalised, as the networks see it
    g = torch.Generator().manual_seed(seed)
    noise = torch.randn(x0.shape, generator=g)
    rows = []
    for name, net in module.networks.items():
        if not isinstance(net, HAN):
            continue
        net.eval()
        for k in steps:
            sums = {"coarse": [0.0, 0.0], "final": [0.0, 0.0], "truth": [0.0, 0.0]}
            for i in range(0, len(x0), batch):
                clean = x0[i:i + batch]
                t = torch.full((len(clean),), k, dtype=torch.long)
                out = net(module.schedule.q_sample(clean, t, noise[i:i + batch]), t, sparse[i:i + batch])
                for key, value in (("coarse", out.coarse), ("final", out.final), ("truth", clean)):
                    third, first = roughness_sums(value)
                    sums[key][0] += third
                    sums[key][1] += first
            ratio = {key: a / b for key, (a, b) in sums.items()}
            rows.append(RoughnessRow(name, k, ratio["coarse"], ratio["final"], ratio["truth"]))
    return rows
