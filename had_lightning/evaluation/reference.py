"""The reference rows every results table carries: the ground truth and the mean pose.

* :func:`evaluate_ground_truth` is the "GT" row: the ground truth scored against
  itself, so every error is exactly 0 and its jitters are the data's own. A predictor
  sees only the sparse signal and cannot return the ground truth, so this row is not
  run through ``evaluate``: it calls ``protocol_metrics(gt, gt)`` per sequence, which
  is what ``evaluate`` would give a perfect predictor up to float round-off.
* :class:`MeanPosePredictor` is the floor any model must beat: the training set's mean
  local pose, with its root turned to face where the tracked head faces.
"""

from __future__ import annotations

from typing import Iterable

import torch

from ..geometry.rotations import heading_rotation, matrix_to_rot6d, rot6d_to_matrix
from ..geometry.skeleton import MOTION_DIM, NUM_JOINTS, ROT6D_DIM, TRACKERS, Joint
from ..metrics.functional import DEFAULT_FPS, protocol_metrics
from .loop import EvalResult, EvalSequence, check_sequences

#: The head's global orientation in the sparse signal: the first 6D of the orientation group.
HEAD_ORIENTATION = slice(TRACKERS.index(Joint.head) * ROT6D_DIM, (TRACKERS.index(Joint.head) + 1) * ROT6D_DIM)


def evaluate_ground_truth(
    sequences: Iterable[EvalSequence], fps: float = DEFAULT_FPS, method: str = "GT"
) -> EvalResult:
    """The ground truth against itself: zero errors, and its jitter in every jitter key."""
    per_sequence = {}
    for seq in check_sequences(sequences):
        rot6d = seq.rot6d.unflatten(-1, (NUM_JOINTS, ROT6D_DIM))  # (T, 22, 6)
        per_sequence[seq.name] = protocol_metrics(seq.positions, seq.positions, rot6d, rot6d, fps=fps)
    return EvalResult.from_per_sequence(method, per_sequence)


class MeanPosePredictor:
    """The training set's mean local pose, its root turned to the head's heading.

    Body joints 1..21 get the mean local rotation (the mean 6D, made a rotation by
    Gram-Schmidt) in every frame. The root gets the mean root orientation with its own
    heading taken out and the head's heading put in:

        R_root(t) = H(R_head(t)) @ H(R_mean)^T @ R_mean

    where ``H`` (``geometry.heading_rotation``) is the yaw about world Z (up) that turns
    world +X to the ground projection of the body's forward axis (SMPL body frame +Z).
    ``H(R_mean)^T R_mean`` keeps the mean root's lean and roll, facing +X; turning it by
    the head's yaw makes the body face where the head faces, so ``H(R_root) = H(R_head)``.
    ``R_head(t)`` is the head's global orientation, the sparse signal's first 6 numbers.
    """

    def __init__(self, mean_rot6d: torch.Tensor) -> None:
        """mean_rot6d: (132,) the mean over training frames of the real (unnormalised) 6D."""
        if mean_rot6d.shape != (MOTION_DIM,):
            raise ValueError(f"mean_rot6d must be (132,), got {tuple(mean_rot6d.shape)}")
        local = rot6d_to_matrix(mean_rot6d.unflatten(-1, (NUM_JOINTS, ROT6D_DIM)))  # (22, 3, 3)
        root = local[Joint.pelvis]
        self.local_rotations = local
        self.root_facing_x = heading_rotation(root).transpose(-1, -2) @ root  # (3, 3) heading removed

    @classmethod
    def from_frames(cls, rot6d: torch.Tensor) -> MeanPosePredictor:
        """From training frames (..., 132) of real 6D: their mean."""
        return cls(rot6d.reshape(-1, MOTION_DIM).mean(dim=0))

    def __call__(self, sparse: torch.Tensor) -> torch.Tensor:
        """(B, N, 54) sparse -> (B, N, 132) protocol 6D local rotations (valid rotations)."""
        head = rot6d_to_matrix(sparse[..., HEAD_ORIENTATION])  # (B, N, 3, 3)
        root = heading_rotation(head) @ self.root_facing_x.to(head)  # (B, N, 3, 3)
        local = self.local_rotations.to(head).expand(*sparse.shape[:-1], NUM_JOINTS, 3, 3).clone()
        local[..., Joint.pelvis, :, :] = root  # (B, N, 22, 3, 3)
        return matrix_to_rot6d(local).flatten(-2)  # (B, N, 132)
