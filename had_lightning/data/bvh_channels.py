"""The channels of a BVH file -> rest offsets, root positions and local rotations (see ``bvh``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from ..geometry.rotations import euler_to_matrix
from .motion import MocapError

#: Non-root position channels whose spread over the take is below this (file units,
#: relative to the bone's length, at least 1e-3 absolute) count as constant: print
#: rounding, not motion (bandai2's are constant to the last of their six decimals).
#: Beyond it the joint translates: its offset is given per frame.
CONSTANT_TOLERANCE: float = 1e-3
#: A rotation channel beyond this many degrees, or a position channel beyond this many
#: file units (10 km in millimetres), is not motion capture but a broken value (1e308).
MAX_ABS_DEGREES: float = 1e5
MAX_ABS_POSITION: float = 1e7
_AXIS_INDEX = {"X": 0, "Y": 1, "Z": 2}


@dataclass
class _Joint:
    """One ``ROOT``/``JOINT``/``End Site`` block as written in the file."""

    name: str
    parent: int
    offset: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) file units
    channels: list[str] = field(default_factory=list)  # e.g. ["Zrotation", "Xrotation", ...]
    first_column: int = 0  # column of its first channel in a MOTION row
    is_end_site: bool = False


def _check_magnitudes(joints: list[_Joint], values: np.ndarray, path: str) -> None:
    """Refuse absurd values (finite ones such as 1e308 overflow the kinematics to NaN)."""
    limits = np.empty(values.shape[1])
    for joint in joints:
        for k, channel in enumerate(joint.channels):
            limits[joint.first_column + k] = MAX_ABS_POSITION if channel[1:].lower() == "position" else MAX_ABS_DEGREES
    bad = np.abs(values) > limits
    if bad.any():
        frame, column = np.argwhere(bad)[0]
        joint = next(j for j in reversed(joints) if j.channels and j.first_column <= column)
        channel = joint.channels[column - joint.first_column]
        raise MocapError(
            path, f"absurd value {values[frame, column]:g} in frame {frame}, column {column} ({joint.name} {channel})"
        )


def _fold_dummy_root(joints: list[_Joint], values: np.ndarray, rotations: np.ndarray) -> tuple[list[_Joint], np.ndarray]:
    """Drop a root whose channels are all zero over the take and that carries one joint.

    Its child keeps its own channels and becomes the root; the dropped root's OFFSET
    (a constant shift) is added to the child's, so positions do not change.
    """
    root = joints[0]
    children = [j for j, joint in enumerate(joints) if joint.parent == 0]
    columns = slice(root.first_column, root.first_column + len(root.channels))
    if len(children) != 1 or joints[children[0]].is_end_site or not root.channels:
        return joints, rotations
    if np.abs(values[:, columns]).max() > 0.0:
        return joints, rotations
    pelvis = joints[children[0]]
    pelvis.offset = pelvis.offset + root.offset
    kept = joints[1:]
    for joint in kept:
        joint.parent -= 1
    pelvis.parent = -1
    return kept, rotations[:, 1:]


def _position_columns(joint: _Joint) -> dict[int, int]:
    """Axis index (0, 1, 2) -> MOTION column, for the joint's position channels."""
    return {
        _AXIS_INDEX[channel[0].upper()]: joint.first_column + k
        for k, channel in enumerate(joint.channels)
        if channel[1:].lower() == "position"
    }


def _root_position(root: _Joint, values: np.ndarray) -> np.ndarray:
    """(T, 3) root position in the file's units: its position channels, OFFSET on the axes without one."""
    position = np.broadcast_to(root.offset, (values.shape[0], 3)).copy()
    for axis, column in _position_columns(root).items():
        position[:, axis] = values[:, column]
    return position


def _joint_offsets(joints: list[_Joint], values: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """Rest offsets (J, 3) and, if a joint below the root translates, per-frame offsets (T, J, 3).

    A position channel replaces the OFFSET on its axis (as MotionBuilder and Blender read
    it). The rest offset takes its mean over the take; when its spread is beyond
    ``CONSTANT_TOLERANCE`` the joint moves, and every frame's offset is its channels'
    values there (forward kinematics applies them as the joint's local translation).
    """
    offsets = np.stack([joint.offset for joint in joints])  # (J, 3) file units
    moving: list[tuple[int, int, int]] = []  # (joint, axis, column)
    for j, joint in enumerate(joints[1:], start=1):
        columns = _position_columns(joint)
        if not columns:
            continue
        for axis, column in columns.items():
            offsets[j, axis] = values[:, column].mean()
        tolerance = max(CONSTANT_TOLERANCE, CONSTANT_TOLERANCE * float(np.linalg.norm(offsets[j])))
        moving += [(j, axis, column) for axis, column in columns.items() if float(np.ptp(values[:, column])) > tolerance]
    if not moving:
        return offsets, None
    per_frame = np.broadcast_to(offsets, (values.shape[0], *offsets.shape)).copy()  # (T, J, 3)
    for j, axis, column in moving:
        per_frame[:, j, axis] = values[:, column]
    return offsets, per_frame


def _local_rotations(joints: list[_Joint], values: np.ndarray) -> np.ndarray:
    """(T, J, 3, 3) float64 from the rotation channels, one Euler call per axis order."""
    num_frames = values.shape[0]
    rotations = np.broadcast_to(np.eye(3), (num_frames, len(joints), 3, 3)).copy()
    by_order: dict[str, tuple[list[int], list[list[int]]]] = {}
    for j, joint in enumerate(joints):
        order = "".join(c[0].upper() for c in joint.channels if c[1:].lower() == "rotation")
        if order:  # End Sites and channel-less joints keep the identity
            columns = [joint.first_column + k for k, c in enumerate(joint.channels) if c[1:].lower() == "rotation"]
            indices, column_lists = by_order.setdefault(order, ([], []))
            indices.append(j)
            column_lists.append(columns)
    for order, (indices, column_lists) in by_order.items():
        angles = torch.from_numpy(values[:, np.array(column_lists)])  # (T, J_order, len(order)) degrees
        rotations[:, indices] = euler_to_matrix(angles, order, degrees=True).numpy()
    return rotations
