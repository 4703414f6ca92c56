"""Bring a take to the protocol's 60 fps."""

from __future__ import annotations

import math

import numpy as np
import torch

from ..geometry import slerp_matrix
from .motion import MocapError, Motion22

TARGET_FPS = 60.0
#: Below this a source is too coarse to invent 60 fps motion from (and is likely a
#: mistyped header); such a file is refused rather than interpolated.
MIN_SOURCE_FPS = 20.0
#: A rate within this relative distance of 60 or 120 fps counts as exactly that rate
#: (headers say 0.0083333 s).
_RATE_TOLERANCE = 1e-3


def resample(motion: Motion22, target_fps: float = TARGET_FPS) -> Motion22:
    """Motion22 at any rate -> Motion22 at ``target_fps``.

    120 fps sources keep every second frame (the protocol's rule); a source already at
    the target rate is returned as is; any other rate is slerped (rotations) and
    linearly interpolated (translation) onto the new time grid.
    """
    fps = float(motion.fps)
    if not math.isfinite(fps) or fps < MIN_SOURCE_FPS:
        raise MocapError(motion.source_path, f"frame rate {fps:g} fps cannot be resampled to {target_fps:g} fps "
                         f"(need at least {MIN_SOURCE_FPS:g}); override it with --fps if the header is wrong")
    if abs(fps - target_fps) <= _RATE_TOLERANCE * target_fps:
        return _with(motion, motion.local_rotations, motion.root_translation, target_fps)
    if abs(fps - 2 * target_fps) <= _RATE_TOLERANCE * 2 * target_fps:
        return _with(motion, motion.local_rotations[::2], motion.root_translation[::2], target_fps)
    if motion.num_frames < 2:
        raise MocapError(motion.source_path, "a single frame cannot be resampled")
    duration = (motion.num_frames - 1) / fps
    times = np.arange(0.0, duration + 1e-9, 1.0 / target_fps)
    position = times * fps
    lower = np.minimum(np.floor(position).astype(np.int64), motion.num_frames - 2)
    weight = position - lower
    rot = torch.from_numpy(motion.local_rotations)
    w = torch.from_numpy(weight)[:, None].expand(-1, rot.shape[1])
    new_rot = slerp_matrix(rot[lower], rot[lower + 1], w).numpy()
    trans = motion.root_translation
    new_trans = trans[lower] * (1 - weight[:, None]) + trans[lower + 1] * weight[:, None]
    return _with(motion, new_rot, new_trans, target_fps)


def _with(motion: Motion22, rotations: np.ndarray, translation: np.ndarray, fps: float) -> Motion22:
    return Motion22(
        local_rotations=np.ascontiguousarray(rotations),
        root_translation=np.ascontiguousarray(translation),
        offsets=motion.offsets,
        fps=fps,
        source_path=motion.source_path,
        meta={**motion.meta, "source_fps": motion.fps},
    )


def joint_jumps(rotations: np.ndarray) -> np.ndarray:
    """(T, J, 3, 3) local rotations -> (T - 1,) largest per-joint angle change (deg) per frame."""
    rel = np.einsum("tjba,tjbc->tjac", rotations[:-1], rotations[1:])
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1) / 2
    return np.degrees(np.arccos(np.clip(cos, -1, 1))).max(axis=1)


#: A first frame that jumps more than this to the second is not motion (degrees, per
#: frame at JUMP_REFERENCE_FPS or faster; a slower take's frames are further apart, so the
#: angles scale with the frame time: bandai2's wrists turn 18 deg per frame at 30 fps).
TPOSE_JUMP_DEG = 15.0
JUMP_REFERENCE_FPS = 60.0
#: The lead-in after such a frame ends where the jumps fall below this floor (degrees)
#: or below 4x the take's median jump, whichever is higher; at most MAX_LEAD_IN frames.
LEAD_IN_FLOOR_DEG = 5.0
MAX_LEAD_IN = 10


def drop_synthetic_tpose(motion: Motion22) -> Motion22:
    """Drop a synthetic first frame, and the blend out of it, when the take has one.

    Some CMU conversions start with a reference pose (data README, "Traps"): the
    MotionBuilder BVHs a fixed pose with a few round angles, the Daz BVHs a reference
    pose somewhere else in the room, after which the first ~4 frames blend into the
    take. Such a start is told apart by its first jump (more than ``TPOSE_JUMP_DEG``
    for some joint, scaled up for takes slower than ``JUMP_REFERENCE_FPS``); the frames
    are then dropped up to the first jump that looks like motion again.
    """
    if motion.num_frames < 3:
        return motion
    jumps = joint_jumps(motion.local_rotations[: int(2 * motion.fps) + 2])
    per_frame = max(1.0, JUMP_REFERENCE_FPS / motion.fps)  # 2 at 30 fps, 1 at 60 and 120 fps
    if jumps[0] <= TPOSE_JUMP_DEG * per_frame:
        return motion
    calm = max(LEAD_IN_FLOOR_DEG * per_frame, 4 * float(np.median(jumps)))
    first = 1
    while first < min(MAX_LEAD_IN, len(jumps)) and jumps[first] > calm:
        first += 1
    return Motion22(
        local_rotations=motion.local_rotations[first:], root_translation=motion.root_translation[first:],
        offsets=motion.offsets, fps=motion.fps, source_path=motion.source_path,
        meta={**motion.meta, "dropped_lead_in_frames": first},
    )
