"""The two building blocks every network here shares: the step embedding and AGRoL's MLP block.

Both follow AGRoL (``../shared/reference/protocol.md``, "The baselines' recipes"); HAN
(``han.py``) reuses them so that HAN and AGRoL differ only in how blocks are wired.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor, nn


def sinusoidal_embedding(t: Tensor, dim: int, max_period: float = 10_000.0) -> Tensor:
    """t: (B,) step indices (any dtype) -> (B, dim) float32.

    improved-diffusion's ``timestep_embedding`` (the one AGRoL calls): cosines then sines
    of geometrically spaced frequencies from 1 down to 1/max_period.
    """
    half = dim // 2
    freqs = torch.exp(-math.log(max_period) * torch.arange(half, device=t.device, dtype=torch.float32) / half)
    args = t.float()[:, None] * freqs[None]  # (B, half)
    emb = torch.cat([torch.cos(args), torch.sin(args)], dim=-1)  # (B, 2*half)
    if dim % 2:
        emb = torch.cat([emb, torch.zeros_like(emb[:, :1])], dim=-1)  # (B, dim)
    return emb


class TimestepEmbedder(nn.Module):
    """t: (B,) long -> f_t: (B, dim). Sinusoid, optionally followed by Linear -> SiLU -> Linear.

    AGRoL's published size (7.48 M parameters, protocol.md "about 7.5 M") is reached
    exactly *without* the MLP (with it: 8.01 M), so the networks here default to the plain
    sinusoid; every BasicBlock has its own learned projection of f_t anyway. The MLP
    (MDM's ``TimestepEmbedder``) is kept as an option.
    """

    def __init__(self, dim: int, mlp: bool = False):
        super().__init__()
        self.dim = dim
        self.mlp = nn.Sequential(nn.Linear(dim, dim), nn.SiLU(), nn.Linear(dim, dim)) if mlp else None

    def forward(self, t: Tensor) -> Tensor:
        emb = sinusoidal_embedding(t, self.dim)  # (B, D)
        return emb if self.mlp is None else self.mlp(emb)


class BasicBlock(nn.Module):
    """AGRoL's MLP block. x: (B, N, in_dim), emb: (B, emb_dim) or None -> (B, N, dim).

    x <- in_proj(x) + Linear(SiLU(emb))             (step embedding, broadcast over frames)
    x <- x + SiLU(Conv1d_{N->N, k=1}(LN(x)))        (mixes the N frames; fixes N)
    x <- x + SiLU(Linear_{D->D}(LN(x)))             (mixes the features of each frame)

    ``in_dim`` different from ``dim`` adds the input projection (AGRoL's first block,
    2D -> D). ``emb_dim=None`` builds the block without the embedding (AGRoL-MLP).
    ``dropout`` p > 0 drops each branch's output before it is added (not in AGRoL or HAD:
    issue 22 §3's regulariser for new motion); it has no parameters, so a checkpoint loads
    into the block with or without it.
    """

    def __init__(self, dim: int, frames: int, in_dim: int | None = None, emb_dim: int | None = None,
                 dropout: float = 0.0):
        super().__init__()
        if not 0.0 <= dropout < 1.0:
            raise ValueError(f"dropout must lie in [0, 1), got {dropout}")
        self.frames = frames
        in_dim = dim if in_dim is None else in_dim
        self.in_proj = nn.Linear(in_dim, dim) if in_dim != dim else nn.Identity()
        self.emb_proj = nn.Sequential(nn.SiLU(), nn.Linear(emb_dim, dim)) if emb_dim is not None else None
        self.norm_time = nn.LayerNorm(dim)
        self.mix_time = nn.Conv1d(frames, frames, kernel_size=1)  # frames are the channels
        self.norm_feat = nn.LayerNorm(dim)
        self.mix_feat = nn.Linear(dim, dim)
        self.act = nn.SiLU()
        self.drop = nn.Dropout(dropout) if dropout > 0 else nn.Identity()

    def forward(self, x: Tensor, emb: Tensor | None = None) -> Tensor:
        if x.shape[-2] != self.frames:
            raise ValueError(f"BasicBlock built for {self.frames} frames got {x.shape[-2]} (x: {tuple(x.shape)})")
        if (emb is None) != (self.emb_proj is None):
            raise ValueError("pass emb exactly when the block was built with emb_dim")
        x = self.in_proj(x)  # (B, N, D)
        if self.emb_proj is not None:
            x = x + self.emb_proj(emb)[:, None, :]  # (B, 1, D) over all frames
        x = x + self.drop(self.act(self._mix_time(self.norm_time(x))))
        x = x + self.drop(self.act(self.mix_feat(self.norm_feat(x))))
        return x

    def _mix_time(self, h: Tensor) -> Tensor:
        """The N->N kernel-1 Conv1d, (B, N, D) -> (B, N, D), as one batched matmul W (N, N) @ h.

        The same map as ``self.mix_time(h)`` (the Conv1d keeps the parameters, so
        checkpoints are unchanged) but 2x faster in fp32 and ~3x in bf16 on CPU, where
        oneDNN runs a kernel-1 convolution of this shape far below matmul speed
        (``python -m had_lightning bench``, "Speed" in the README).
        """
        return time_matmul(self.mix_time.weight[..., 0], self.mix_time.bias, h)


def time_matmul(weight: Tensor, bias: Tensor, h: Tensor) -> Tensor:
    """weight (N, M) @ h (B, M, D) + bias (N,) over the frames: -> (B, N, D), one baddbmm.

    Under autocast the (N, M) weight is cast once, before it is expanded over the batch:
    autocast itself would cast the expanded view, i.e. write B copies of it.
    """
    if torch.is_autocast_enabled(h.device.type):
        dtype = torch.get_autocast_dtype(h.device.type)
        weight, bias, h = weight.to(dtype), bias.to(dtype), h.to(dtype)
    return torch.baddbmm(bias[:, None], weight.expand(h.shape[0], -1, -1), h)  # (B, N, D)
