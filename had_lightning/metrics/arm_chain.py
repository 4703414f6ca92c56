"""Where a wrist's error comes from: the torso that carries the shoulder, or the arm itself.

Diagnostic metrics, not the protocol's (no table of the paper has them): per sequence, in
cm, the mean over frames and both arms of

* ``shoulder_pe``, ``elbow_pe``, ``wrist_pe``: each joint's position error (head-aligned,
  as every protocol error; ``wrist_pe`` is the protocol's ``hand_pe``);
* ``wrist_from_shoulder_pe``: |(W - S)_pred - (W - S)_gt|, the wrist error the arm's own
  rotations (shoulder and elbow) make, as if the shoulder were exact; ``wrist_pe`` minus it
  is roughly what the torso chain (pelvis to collar) adds.

``test --out`` writes them per take in ``per_take.json`` (``compare --metric`` takes them).
"""

from __future__ import annotations

import torch

from ..geometry.skeleton import Joint
from .functional import CM_PER_M, MetricInfo

SHOULDERS = (Joint.l_shoulder, Joint.r_shoulder)
ELBOWS = (Joint.l_elbow, Joint.r_elbow)
WRISTS = (Joint.l_wrist, Joint.r_wrist)

ARM_CHAIN_INFO: dict[str, MetricInfo] = {
    "shoulder_pe": MetricInfo("Shoulder PE", "cm"),
    "elbow_pe": MetricInfo("Elbow PE", "cm"),
    "wrist_pe": MetricInfo("Wrist PE", "cm"),
    "wrist_from_shoulder_pe": MetricInfo("Wrist-from-shoulder PE", "cm"),
}


def _error(pred: torch.Tensor, gt: torch.Tensor) -> float:
    return float((pred - gt).norm(dim=-1).mean()) * CM_PER_M


def arm_chain_errors(pred_positions: torch.Tensor, gt_positions: torch.Tensor) -> dict[str, float]:
    """(T, 22, 3) head-aligned predicted and true positions (m) of one sequence -> ``ARM_CHAIN_INFO`` keys, cm."""
    p, g = pred_positions, gt_positions
    s, e, w = list(SHOULDERS), list(ELBOWS), list(WRISTS)
    return {
        "shoulder_pe": _error(p[:, s], g[:, s]),
        "elbow_pe": _error(p[:, e], g[:, e]),
        "wrist_pe": _error(p[:, w], g[:, w]),
        "wrist_from_shoulder_pe": _error(p[:, w] - p[:, s], g[:, w] - g[:, s]),
    }
