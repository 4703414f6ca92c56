"""Forward kinematics of a ``SourceMotion`` on its own skeleton, in its own axes."""

from __future__ import annotations

import numpy as np
import torch

from ..geometry.kinematics import forward_kinematics
from .motion import SourceMotion


def source_forward_kinematics(motion: SourceMotion) -> tuple[np.ndarray, np.ndarray]:
    """Pose every joint of a source take.

    ``root_translation`` is the root's position in the world (the importers fold the
    root's rest offset into it), so the root's offset is not added a second time.

    Returns:
        Global rotations (T, J, 3, 3) and world positions (T, J, 3) in metres, float64,
        in the source's own axes (``motion.up_axis`` up).
    """
    offsets = torch.from_numpy(motion.frame_offsets().astype(np.float64, copy=True))  # (J, 3) or (T, J, 3)
    root = motion.skeleton.parents.index(-1)
    offsets[..., root, :] = 0.0
    result = forward_kinematics(
        torch.from_numpy(np.asarray(motion.local_rotations, dtype=np.float64)),  # (T, J, 3, 3)
        offsets,
        root_translation=torch.from_numpy(np.asarray(motion.root_translation, dtype=np.float64)),  # (T, 3)
        parents=motion.skeleton.parents,
    )
    return result.rotations.numpy(), result.positions.numpy()
