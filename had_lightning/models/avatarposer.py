"""AvatarPoser (ECCV 2022), the transformer baseline.

Recipe from ``../shared/reference/protocol.md``: Linear 54 -> 256, a 3-layer transformer
encoder over the last 40 frames, the last token decoded by two heads. Like the original
it has no positional encoding (the velocities in the input carry the order) and runs
online: frame i sees frames i-39..i only.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from ..geometry.skeleton import MOTION_DIM, ROT6D_DIM, SPARSE_DIM
from .input_frame import InputFrame, network_input


@dataclass
class AvatarPoserConfig:
    sparse_dim: int = SPARSE_DIM  # 3 trackers x 18 (protocol input)
    motion_dim: int = MOTION_DIM  # 6D root orientation + 21 x 6D local rotations
    embed_dim: int = 256  # AvatarPoser's token width
    num_layers: int = 3  # AvatarPoser's encoder depth
    num_heads: int = 8  # AvatarPoser's attention heads
    ffn_dim: int = 2048  # PyTorch's default FFN, which AvatarPoser keeps
    dropout: float = 0.1  # PyTorch's default, which AvatarPoser keeps
    window: int = 40  # causal window: a frame and its 39 predecessors
    head_hidden: int = 256  # hidden width of both heads (Linear -> ReLU -> Linear)
    # Training supervises the newest `train_frames` frames of each crop, each from its own
    # full past window inside the crop (AvatarPoser trains on a window's newest frame):
    # B x train_frames windows a step, 64 crops x 4 = AvatarPoser's batch of 256 windows at
    # the main job's batch. All N frames at once is B*N windows: 64 x 196 took > 24 GB, and
    # 64 x 16 took ~6 min an epoch on 2 cores.
    train_frames: int = 4
    # Where the trackers' positions are seen from (input_frame.py); AvatarPoser's own: the room.
    input_frame: InputFrame = InputFrame.world


class AvatarPoser(nn.Module):
    """forward(cond (B, N, 54)) -> (B, N, 132), each frame from its own past window.

    The windows are unfolded from the sequence padded at the front by repeating its
    first frame (the protocol's padding rule) and run as one batch of B*N windows.
    """

    def __init__(self, cfg: AvatarPoserConfig):
        super().__init__()
        self.config = cfg
        d = cfg.embed_dim
        self.embed = nn.Linear(cfg.sparse_dim, d)
        layer = nn.TransformerEncoderLayer(d, cfg.num_heads, cfg.ffn_dim, cfg.dropout, batch_first=True)
        self.encoder = nn.TransformerEncoder(layer, cfg.num_layers, enable_nested_tensor=False)
        h = cfg.head_hidden
        self.global_head = nn.Sequential(nn.Linear(d, h), nn.ReLU(), nn.Linear(h, ROT6D_DIM))  # root 6D
        self.local_head = nn.Sequential(nn.Linear(d, h), nn.ReLU(), nn.Linear(h, cfg.motion_dim - ROT6D_DIM))

    def forward(self, cond: Tensor, last: int | None = None) -> Tensor:
        """cond (B, N, 54) -> (B, N, 132); with ``last = K``, only the newest K frames: (B, K, 132)."""
        b, n, c = cond.shape
        w = self.config.window
        padded = torch.cat([cond[:, :1].expand(b, w - 1, c), cond], dim=1)  # (B, N+w-1, C)
        windows = padded.unfold(1, w, 1).transpose(-1, -2)  # (B, N, w, C), frame i = rows i..i+w-1
        if last is not None:
            windows = windows[:, -last:]  # (B, K, w, C)
        k = windows.shape[1]
        return self.newest_pose(windows.reshape(b * k, w, c)).reshape(b, k, -1)

    def newest_pose(self, windows: Tensor) -> Tensor:
        """windows (B, w, C), oldest frame first -> (B, 132): the pose of each window's newest
        frame, root first as in joint order. Online use calls this with the last w frames."""
        tokens = self.encoder(self.embed(network_input(windows, self.config.input_frame)))  # (B, w, D)
        last = tokens[:, -1]  # (B, D): the window's own (newest) frame
        return torch.cat([self.global_head(last), self.local_head(last)], dim=-1)  # (B, 132)
