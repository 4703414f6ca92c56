"""The two in-memory motion types every importer and converter passes around.

``SourceMotion`` is what a file says, on its own skeleton (any joint names, any
topology); ``Motion22`` is the same take retargeted to the protocol's 22-joint tree.

Frames and units, for both: metres; the *body* frame of the rest skeleton is
SMPL's (Y up, the body faces +Z, its left is +X) and identity rotations are the
source's T-pose rest. For ``Motion22`` the *world* is Z-up (AMASS, protocol.md): the
Y-up-to-Z-up turn sits in the root's global orientation and translation, exactly as
AMASS stores SMPL bodies.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class SourceSkeleton:
    """A source file's joint tree.

    ``offsets[j]`` is joint j's rest position relative to its parent, in metres, in
    the source's own axes (the root's entry is its rest position). End Sites are
    ordinary joints named ``<parent>_end`` with no rotation channels of their own.
    """

    names: list[str]
    parents: list[int]  # -1 for the root; parents come before children
    offsets: np.ndarray  # (J, 3) metres

    def index(self, name: str) -> int:
        return self.names.index(name)

    def __post_init__(self) -> None:
        if len(self.names) != len(self.parents) or self.offsets.shape != (len(self.names), 3):
            raise ValueError("skeleton names, parents and offsets disagree in length")


@dataclass
class SourceMotion:
    """A take as read from its file, before retargeting.

    ``local_rotations[t, j]`` rotates joint j's children (BVH semantics; an ASF bone's
    rotation is moved to the joint at the bone's start); the root's entry is its global
    orientation. ``up_axis`` says which source axis points up ("y" for all CMU files).

    ``joint_offsets`` (T, J, 3) metres: each joint's offset from its parent in every frame,
    for a take that translates a joint below the root (BVH position channels may sit on
    any joint); None when every frame uses ``skeleton.offsets``, the rest offsets. Its
    root entry is the root's rest position, as in ``skeleton.offsets``.
    """

    skeleton: SourceSkeleton
    local_rotations: np.ndarray  # (T, J, 3, 3) float64
    root_translation: np.ndarray  # (T, 3) metres, root position in the source world
    fps: float
    up_axis: str = "y"
    source_path: str = ""
    skeleton_kind: str = ""  # which retarget mapping applies: daz, mb, max, asf, amass, or a user name
    joint_offsets: np.ndarray | None = None  # (T, J, 3) metres, or None: the rest offsets every frame

    @property
    def num_frames(self) -> int:
        return int(self.local_rotations.shape[0])

    def frame_offsets(self) -> np.ndarray:
        """(T, J, 3) or (J, 3): the offsets forward kinematics uses (``joint_offsets`` if any)."""
        return self.skeleton.offsets if self.joint_offsets is None else self.joint_offsets


@dataclass
class Motion22:
    """A take on the protocol's 22-joint tree (``geometry.skeleton``), Z-up world, metres."""

    local_rotations: np.ndarray  # (T, 22, 3, 3); joint 0 = global root orientation
    root_translation: np.ndarray  # (T, 3) pelvis position in the world
    offsets: np.ndarray  # (22, 3) this take's own rest skeleton (body frame)
    fps: float
    source_path: str = ""
    meta: dict = field(default_factory=dict)

    @property
    def num_frames(self) -> int:
        return int(self.local_rotations.shape[0])


class MocapError(ValueError):
    """A file that cannot be read as motion. ``str()`` is one line naming file and fault."""

    def __init__(self, path: str, fault: str) -> None:
        super().__init__(f"{path}: {fault}")
        self.path = path
        self.fault = fault
