"""The protocol's 54-d sparse input and 132-d target (protocol.md, "Input", "Output")."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from ..geometry import MOTION_DIM, NUM_JOINTS, TRACKERS, forward_kinematics, matrix_to_rot6d, rot6d_to_matrix

# --- The 54-d row's layout (protocol.md "Input"): quantity first, then tracker -----------
SPARSE_ORIENTATION = slice(0, 18)  # global orientation, 6D, head | left hand | right hand
SPARSE_ROTATION_VELOCITY = slice(18, 36)  # R(t-1)^T R(t), 6D
SPARSE_POSITION = slice(36, 45)  # global position, metres
SPARSE_VELOCITY = slice(45, 54)  # p(t) - p(t-1), metres per frame
#: The world's horizontal axes (protocol.md: the world frame is Z-up).
HORIZONTAL_AXES = [0, 1]


@dataclass
class SequenceFeatures:
    """One take, ready for training and evaluation (first frame already dropped).

    name: the take id. sparse: (T, 54) the condition c. rot6d: (T, 132) the target x
    (local rotations in 6D, joint 0 = global root orientation). positions: (T, 22, 3)
    world joint positions in metres through the dataset's skeleton.
    """

    name: str
    sparse: torch.Tensor
    rot6d: torch.Tensor
    positions: torch.Tensor

    @property
    def num_frames(self) -> int:
        return int(self.sparse.shape[0])


def shifted(features: SequenceFeatures, metres: float) -> SequenceFeatures:
    """The same take ``metres`` further along both horizontal axes: the trackers' positions
    and the true joints move; orientations, velocities and the local rotations do not."""
    sparse, positions = features.sparse.clone(), features.positions.clone()
    trackers = sparse[:, SPARSE_POSITION].unflatten(-1, (len(TRACKERS), 3))  # (T, 3, 3)
    trackers[..., HORIZONTAL_AXES] += metres
    sparse[:, SPARSE_POSITION] = trackers.flatten(1)
    positions[..., HORIZONTAL_AXES] += metres
    return SequenceFeatures(features.name, sparse, features.rot6d, positions)


def sparse_signal(global_rotations: torch.Tensor, positions: torch.Tensor) -> torch.Tensor:
    """(T, 22, 3, 3) global rotations, (T, 22, 3) positions -> (T - 1, 54).

    Grouped quantity first, then tracker (head, left hand, right hand):
    global orientation 6D (18) | orientation velocity R(t-1)^T R(t) in 6D (18) |
    global position (9) | position velocity p(t) - p(t-1) in metres per frame (9).
    Frame 0 has no velocity and is dropped. Not normalised.
    """
    return tracker_signal(global_rotations[:, TRACKERS], positions[:, TRACKERS])


def tracker_signal(rot: torch.Tensor, pos: torch.Tensor) -> torch.Tensor:
    """:func:`sparse_signal` from the trackers alone: (T, 3, 3, 3) orientations, (T, 3, 3) positions -> (T - 1, 54)."""
    orientation = matrix_to_rot6d(rot[1:]).flatten(1)  # (T-1, 18)
    rot_velocity = matrix_to_rot6d(rot[:-1].transpose(-1, -2) @ rot[1:]).flatten(1)  # (T-1, 18)
    position = pos[1:].flatten(1)  # (T-1, 9)
    velocity = (pos[1:] - pos[:-1]).flatten(1)  # (T-1, 9)
    return torch.cat([orientation, rot_velocity, position, velocity], dim=-1)


def sequence_features(
    name: str, local_rotations: torch.Tensor, root_translation: torch.Tensor, offsets: torch.Tensor
) -> SequenceFeatures:
    """Local rotations (T, 22, 3, 3) + root translation (T, 3) through ``offsets`` (22, 3)."""
    fk = forward_kinematics(local_rotations, offsets, root_translation)
    rot6d = matrix_to_rot6d(local_rotations[1:]).reshape(-1, MOTION_DIM)  # (T-1, 132)
    return SequenceFeatures(
        name=name,
        sparse=sparse_signal(fk.rotations, fk.positions).float(),
        rot6d=rot6d.float(),
        positions=fk.positions[1:].float(),
    )


assert MOTION_DIM == NUM_JOINTS * 6


def trackers_from_sparse(sparse: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(..., 54) raw (not normalised) rows -> the trackers' positions (..., 3, 3) and global
    orientations (..., 3, 3, 3), in ``TRACKERS`` order (head, left hand, right hand)."""
    positions = sparse[..., SPARSE_POSITION].unflatten(-1, (len(TRACKERS), 3))
    rotations = rot6d_to_matrix(sparse[..., SPARSE_ORIENTATION].unflatten(-1, (len(TRACKERS), 6)))
    return positions, rotations
