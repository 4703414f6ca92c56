"""Training losses of the plain networks, each in one place (protocol.md, "The baselines' recipes"; Eqs. 3, 16)."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

import torch

from ..geometry import HANDS, NUM_JOINTS, ROT6D_DIM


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


@dataclass
class PositionLossConfig:
    """An FK position term beside the 6D loss of HAD's HANs, AGRoL and AGRoL-MLP.

    Not in the paper (Eq. 3/16 supervise the rotations alone, as AGRoL does); AvatarPoser's
    recipe has one (``avatarposer_loss``). The predicted x0's joints are placed by FK
    through the crop's skeleton and moved so the head sits on the true head, exactly as
    evaluation places them (protocol.md "Evaluation"), so the term is the crop's
    head-aligned MPJPE in metres and ``hand_weight``'s is its Hand PE: the wrists, which
    the hand trackers locate, are what 6D losses leave 10-20 cm off on new motion.
    The default is the wrists' term alone (``hand_weight`` 10, ``configs/remedy/hands.yaml``):
    on the default data it took HAD's test MPJPE from 4.28 to 3.73 cm and its hand PE from
    8.3 to 5.2 (CMU takes: 13.6 -> 12.4, 21.2 -> 14.9), and on the CMU -> bandai2 fold from
    10.9 to 10.1 (RESULTS.md "The hands"); the every-joint ``weight`` cost the legs 3 cm
    there. ``experiment=paper_literal`` turns it off (the paper has no such term); 0 and 0
    add nothing and cost nothing.
    """

    weight: float = 0.0  # x the mean over 22 joints and the frames of the position error (m)
    hand_weight: float = 10.0  # x the same over the two wrists (added to the above); 0: off

    @property
    def enabled(self) -> bool:
        return self.weight > 0 or self.hand_weight > 0


def position_losses(cfg: PositionLossConfig, pred_positions: torch.Tensor,
                    gt_positions: torch.Tensor) -> dict[str, torch.Tensor]:
    """(B, N, 22, 3) head-aligned predicted and true positions (m) -> the weighted terms
    {"position": ..., "hand": ...} that ``cfg`` turns on (mean Euclidean distances)."""
    error = torch.linalg.vector_norm(pred_positions - gt_positions, dim=-1)  # (B, N, 22)
    terms = {}
    if cfg.weight > 0:
        terms["position"] = cfg.weight * error.mean()
    if cfg.hand_weight > 0:
        terms["hand"] = cfg.hand_weight * error[..., list(HANDS)].mean()
    return terms


def avatarposer_loss(
    pred_rot6d: torch.Tensor, gt_rot6d: torch.Tensor, pred_positions: torch.Tensor, gt_positions: torch.Tensor
) -> torch.Tensor:
    """L1 on rotations + L1 on FK joint positions + 0.02 x L1 on the global orientation."""
    rot = (pred_rot6d - gt_rot6d).abs().mean()
    pos = (pred_positions - gt_positions).abs().mean()
    root = (pred_rot6d[..., :ROT6D_DIM] - gt_rot6d[..., :ROT6D_DIM]).abs().mean()
    return rot + pos + 0.02 * root
