"""Training losses of the plain networks, each in one place (protocol.md, "The baselines' recipes"; Eqs. 3, 16)."""

from __future__ import annotations

from enum import Enum

import torch

from ..geometry import NUM_JOINTS, ROT6D_DIM


class DiffusionLoss(str, Enum):
    """The x0 loss of the diffusion networks (Eq. 3, and so Eq. 16's two terms)."""

    per_joint_l2 = "per_joint_l2"  # AGRoL's: the (non-squared) L2 norm of each joint's 6D error
    squared_l2 = "squared_l2"  # Eq. (3) as written: the squared L2 norm


def diffusion_loss(kind: DiffusionLoss | str, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """(B, N, 132) x 2 -> scalar, by ``kind`` (see DiffusionLoss)."""
    if DiffusionLoss(kind) is DiffusionLoss.per_joint_l2:
        return per_joint_l2(pred, target)
    return squared_l2(pred, target)


def squared_l2(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """(B, N, 132) x 2 -> scalar: mean over joints and frames of the squared L2 norm of each
    joint's 6D error, i.e. Eq. (3)'s ||x0 - x̂0||² per frame divided by the 22 joints."""
    diff = (pred - target).unflatten(-1, (NUM_JOINTS, ROT6D_DIM))  # (B, N, 22, 6)
    return diff.square().sum(-1).mean()


def per_joint_l2(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """(B, N, 132) x 2 -> scalar: mean over joints and frames of the (non-squared) L2 norm
    of each joint's 6D error, AGRoL's x0 loss in normalised space (Eq. 3 as the field runs it)."""
    diff = (pred - target).unflatten(-1, (NUM_JOINTS, ROT6D_DIM))  # (B, N, 22, 6)
    return torch.linalg.vector_norm(diff, dim=-1).mean()


def avatarposer_loss(
    pred_rot6d: torch.Tensor, gt_rot6d: torch.Tensor, pred_positions: torch.Tensor, gt_positions: torch.Tensor
) -> torch.Tensor:
    """L1 on rotations + L1 on FK joint positions + 0.02 x L1 on the global orientation."""
    rot = (pred_rot6d - gt_rot6d).abs().mean()
    pos = (pred_positions - gt_positions).abs().mean()
    root = (pred_rot6d[..., :ROT6D_DIM] - gt_rot6d[..., :ROT6D_DIM]).abs().mean()
    return rot + pos + 0.02 * root
