"""AGRoL (CVPR 2023), the diffusion baseline, and AGRoL-MLP, its non-diffusion twin.

Recipes from ``../shared/reference/protocol.md`` ("The baselines' recipes"). Both stack
``BasicBlock``s; only the inputs and the step embedding differ.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from ..geometry.skeleton import MOTION_DIM, SPARSE_DIM
from .blocks import BasicBlock, TimestepEmbedder
from .input_frame import InputFrame, network_input


@dataclass
class AGRoLConfig:
    motion_dim: int = MOTION_DIM  # 22 x 6D local rotations (protocol output)
    sparse_dim: int = SPARSE_DIM  # 3 trackers x 18 (protocol input)
    frames: int = 196  # N: AGRoL's window; the blocks' time convs fix it
    latent_dim: int = 512  # AGRoL's width
    num_blocks: int = 12  # AGRoL's depth
    # AGRoL's 7.48 M parameters are met by a plain sinusoid (blocks.TimestepEmbedder);
    # True adds a 2-layer MLP (+0.53 M). Unused by AGRoL-MLP, which has no step.
    time_mlp: bool = False
    # Where the trackers' positions are seen from (input_frame.py); AGRoL's own: the room.
    input_frame: InputFrame = InputFrame.world
    # Dropout on every block's two branches (blocks.BasicBlock); AGRoL has none (0). Issue 22 §3.
    dropout: float = 0.0


class AGRoL(nn.Module):
    """forward(x_t (B, N, 132), t (B,) long, cond (B, N, 54)) -> x0 estimate (B, N, 132)."""

    def __init__(self, cfg: AGRoLConfig):
        super().__init__()
        self.config = cfg
        d = cfg.latent_dim
        self.embed = TimestepEmbedder(d, mlp=cfg.time_mlp)
        self.motion_in = nn.Linear(cfg.motion_dim, d)
        self.sparse_in = nn.Linear(cfg.sparse_dim, d)
        # The first block maps the concatenation 2D -> D.
        self.blocks = nn.ModuleList(
            BasicBlock(d, cfg.frames, in_dim=2 * d if i == 0 else d, emb_dim=d, dropout=cfg.dropout)
            for i in range(cfg.num_blocks)
        )
        self.out = nn.Linear(d, cfg.motion_dim)

    def forward(self, x_t: Tensor, t: Tensor, cond: Tensor) -> Tensor:
        emb = self.embed(t).to(x_t.dtype)  # (B, D); the sinusoid is fp32: follow the data (bf16 inference)
        cond = network_input(cond, self.config.input_frame)
        f = torch.cat([self.sparse_in(cond), self.motion_in(x_t)], dim=-1)  # (B, N, 2D)
        for block in self.blocks:
            f = block(f, emb)  # (B, N, D)
        return self.out(f)  # (B, N, 132)


class AGRoLMLP(nn.Module):
    """forward(cond (B, N, 54)) -> motion (B, N, 132): the same blocks, no diffusion, no step."""

    def __init__(self, cfg: AGRoLConfig):
        super().__init__()
        self.config = cfg
        d = cfg.latent_dim
        self.sparse_in = nn.Linear(cfg.sparse_dim, d)
        self.blocks = nn.ModuleList(BasicBlock(d, cfg.frames, dropout=cfg.dropout) for _ in range(cfg.num_blocks))
        self.out = nn.Linear(d, cfg.motion_dim)

    def forward(self, cond: Tensor) -> Tensor:
        f = self.sparse_in(network_input(cond, self.config.input_frame))  # (B, N, D)
        for block in self.blocks:
            f = block(f)  # (B, N, D)
        return self.out(f)  # (B, N, 132)
