"""Forward kinematics over a parent list, stateless (as smplx's ``lbs.py``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import torch

from .skeleton import PARENTS


@dataclass
class FKResult:
    """Global rotations (..., J, 3, 3) and positions (..., J, 3) of every joint."""

    rotations: torch.Tensor
    positions: torch.Tensor


def forward_kinematics(
    local_rotations: torch.Tensor,
    offsets: torch.Tensor,
    root_translation: torch.Tensor | None = None,
    parents: Sequence[int] = PARENTS,
) -> FKResult:
    """Pose a skeleton.

    Args:
        local_rotations: (..., J, 3, 3); joint 0 holds the global root orientation.
        offsets: (J, 3) or (..., J, 3) rest offsets, each joint from its parent
            (the root's entry is its rest position).
        root_translation: (..., 3) added to the root position, or None for zero.
        parents: parent index per joint, parents before children, -1 for the root.

    Returns:
        FKResult with global rotations (..., J, 3, 3) and positions (..., J, 3).
    """
    num_joints = local_rotations.shape[-3]
    if len(parents) != num_joints:
        raise ValueError(f"{len(parents)} parents for {num_joints} joints")
    offsets = offsets.to(local_rotations).expand(*local_rotations.shape[:-2], 3)
    rotations: list[torch.Tensor] = []
    positions: list[torch.Tensor] = []
    for j in range(num_joints):
        parent = parents[j]
        if parent < 0:
            rotations.append(local_rotations[..., j, :, :])
            root = offsets[..., j, :]
            if root_translation is not None:
                root = root + root_translation
            positions.append(root)
            continue
        parent_rotation = rotations[parent]
        rotations.append(parent_rotation @ local_rotations[..., j, :, :])
        positions.append(positions[parent] + (parent_rotation @ offsets[..., j, :, None])[..., 0])
    return FKResult(rotations=torch.stack(rotations, dim=-3), positions=torch.stack(positions, dim=-2))


def global_to_local(global_rotations: torch.Tensor, parents: Sequence[int] = PARENTS) -> torch.Tensor:
    """(..., J, 3, 3) global rotations -> local ones (root keeps its global rotation)."""
    local = global_rotations.clone()
    for j, parent in enumerate(parents):
        if parent >= 0:
            local[..., j, :, :] = global_rotations[..., parent, :, :].transpose(-1, -2) @ global_rotations[..., j, :, :]
    return local


def rest_positions(offsets: torch.Tensor, parents: Sequence[int] = PARENTS) -> torch.Tensor:
    """(J, 3) offsets -> (J, 3) joint positions in the rest pose (all rotations identity)."""
    positions: list[torch.Tensor] = []
    for j, parent in enumerate(parents):
        positions.append(offsets[j] if parent < 0 else positions[parent] + offsets[j])
    return torch.stack(positions)


def offsets_from_positions(positions: torch.Tensor, parents: Sequence[int] = PARENTS) -> torch.Tensor:
    """(..., J, 3) rest joint positions -> (..., J, 3) offsets from each joint's parent."""
    offsets = positions.clone()
    for j, parent in enumerate(parents):
        if parent >= 0:
            offsets[..., j, :] = positions[..., j, :] - positions[..., parent, :]
    return offsets
