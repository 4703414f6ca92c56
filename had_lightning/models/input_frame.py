"""Where a network sees the trackers: in the room (the protocol's world frame) or on the floor
around the head (``floor``), a switch of every network's config (``input_frame``).

The protocol's 54-d row gives each tracker's world position. A pose does not depend on where
in the room it happens, but a network can learn where the training takes stood: with every
CMU test take moved 3 m along the floor the two regressors lose 2.7-5.0 cm MPJPE and the
diffusion models at most 0.6 (RESULTS.md, "Where in the room"). ``floor`` subtracts, frame by
frame, the head's horizontal position from the three trackers' horizontal positions: the
head's becomes 0, each hand's is its offset from the head; the heights, the orientations and
both velocities (the head's path over the window) are the protocol's. So any take moved along
the floor gives the network the same input. Evaluation is unchanged (head-aligned): this is
the networks' input, not the protocol's.
"""

from __future__ import annotations

from enum import Enum

from torch import Tensor

from ..data.features import HORIZONTAL_AXES, SPARSE_POSITION
from ..geometry.skeleton import TRACKERS

HEAD = 0  # the trackers' order in the row: head, left hand, right hand


class InputFrame(str, Enum):
    world = "world"  # the protocol's row as it is
    floor = "floor"  # horizontal positions relative to the head's, frame by frame


def floor_relative(cond: Tensor) -> Tensor:
    """(..., 54) sparse rows -> the same rows with each tracker's horizontal position taken
    from the head's of the same frame (a new tensor; heights and every other channel kept)."""
    positions = cond[..., SPARSE_POSITION].unflatten(-1, (len(TRACKERS), 3))  # (..., 3 trackers, xyz)
    horizontal = positions[..., HORIZONTAL_AXES]  # (..., 3, 2)
    moved = positions.clone()
    moved[..., HORIZONTAL_AXES] = horizontal - horizontal[..., HEAD:HEAD + 1, :]
    out = cond.clone()
    out[..., SPARSE_POSITION] = moved.flatten(-2)
    return out


def network_input(cond: Tensor, frame: InputFrame | str) -> Tensor:
    """``cond`` as a network configured with ``input_frame = frame`` sees it."""
    return floor_relative(cond) if InputFrame(frame) is InputFrame.floor else cond
