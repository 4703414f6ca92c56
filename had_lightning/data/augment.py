"""Training-crop augmentation: new motion made from a real crop, trackers and targets alike.

Every transform acts on the crop's local rotations, root translation and skeleton, and
the sparse input, the 6D target and the joint positions are then made from the result
through forward kinematics exactly as ``features.sequence_features`` makes them from a
take. So the trackers always sit where the posed body puts them: no transform can teach a
model an input that its target contradicts. Off by default (``AugmentConfig()`` changes
nothing); each field switches one transform on:

- ``mirror``: probability of a left/right mirror. Global rotations become
  ``W G_{sigma(j)} M`` (``M`` reflects the rest frame's lateral axis, ``W`` a vertical world
  plane, ``sigma`` swaps each ``l_``/``r_`` joint with its twin), so local ones become
  ``M L_{sigma(j)} M`` and the root's ``W L_0 M``. Through a left/right-symmetric skeleton
  this is the exact mirror image; through the canonical one (the mean of real bodies) it is
  the mirrored pose on that body.
- ``yaw``: turn the crop about the up axis (world Z, protocol.md) through its first
  frame's pelvis, by an angle drawn from [0, 360) degrees (the protocol normalises no heading,
  so a model sees the studio's facing directions unless it is shown others).
- ``scale``: a body ``s`` times as large (skeleton and root path), ``s`` drawn from
  [1 - scale, 1 + scale]; the rotations (the target) are unchanged.
- ``time_warp``: play the crop ``r`` times as fast, ``r`` drawn from [1 - time_warp,
  1 + time_warp]: rotations slerped and the root path interpolated at the new times.
- ``tracker_noise_m`` / ``tracker_noise_deg``: per-frame Gaussian noise on the three
  trackers' positions (metres) and orientations (degrees, a random axis), as a real
  tracker jitters; velocities are made from the noisy samples. The target is unchanged.
- ``wrist_bend_deg``: each hand turned on its forearm for the whole crop, by an angle drawn
  from [0, wrist_bend_deg] degrees about a random axis (each wrist's local rotation
  post-multiplied, ``L_w R``): the hand tracker's orientation and the wrist's target row
  change together, every position stays (the wrists are leaves). bandai2's hands sit ~21 deg
  bent on the forearm, CMU's ~6 (``drift``): without it a model learns where the elbow is
  from one studio's hand posture (and a controller's grip is any user's).

``Augmenter.window`` draws one transform per crop from its ``rng``, so a crop's
augmentation is, like the crop, a pure function of (seed, epoch, index).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from ..geometry import (
    MOTION_DIM,
    TRACKERS,
    Joint,
    axis_angle_to_matrix,
    forward_kinematics,
    matrix_to_rot6d,
    rot6d_to_matrix,
    slerp_matrix,
)
from .features import SequenceFeatures, tracker_signal

#: World up (protocol.md: "World frame is Z-up").
UP_AXIS = 2
#: The horizontal world axis the mirror reflects (any vertical plane gives the same mirror
#: image up to a turn about the up axis).
WORLD_MIRROR_AXIS = 0


@dataclass
class AugmentConfig:
    mirror: float = 0.0  # probability of a left/right mirror, 0..1
    yaw: bool = False  # a turn about the up axis by a uniform angle
    scale: float = 0.0  # body scale drawn from [1 - scale, 1 + scale] (0: none)
    time_warp: float = 0.0  # speed drawn from [1 - time_warp, 1 + time_warp] (0: none)
    tracker_noise_m: float = 0.0  # std of the trackers' position noise, metres
    tracker_noise_deg: float = 0.0  # std of the trackers' orientation noise, degrees
    wrist_bend_deg: float = 0.0  # each hand turned on its forearm per crop by up to this many degrees

    @property
    def enabled(self) -> bool:
        return bool(self.mirror or self.yaw or self.scale or self.time_warp
                    or self.tracker_noise_m or self.tracker_noise_deg or self.wrist_bend_deg)

    def check(self) -> list[tuple[str, str]]:
        """(field, problem) for each value out of range."""
        problems = []
        if not 0.0 <= self.mirror <= 1.0:
            problems.append(("mirror", f"{self.mirror} is a probability: 0..1"))
        for name in ("scale", "time_warp"):
            value = getattr(self, name)
            if not 0.0 <= value < 1.0:
                problems.append((name, f"{value} must be in [0, 1): the factor is drawn from [1 - x, 1 + x]"))
        for name in ("tracker_noise_m", "tracker_noise_deg"):
            if getattr(self, name) < 0:
                problems.append((name, f"{getattr(self, name)} is a standard deviation: >= 0"))
        if not 0.0 <= self.wrist_bend_deg <= 180.0:
            problems.append(("wrist_bend_deg", f"{self.wrist_bend_deg} is an angle: 0..180 degrees"))
        return problems


def mirror_permutation() -> list[int]:
    """Joint index -> its left/right twin (itself for the spine, neck, head and pelvis)."""
    names = [j.name for j in Joint]
    twin = {"l_": "r_", "r_": "l_"}
    return [names.index(twin[n[:2]] + n[2:]) if n[:2] in twin else i for i, n in enumerate(names)]


def lateral_axis(offsets: torch.Tensor) -> int:
    """The rest frame's left/right axis: the one along which the two hips lie apart."""
    return int((offsets[Joint.l_hip] - offsets[Joint.r_hip]).abs().argmax())


def reflection(axis: int, dtype=torch.float64) -> torch.Tensor:
    """(3, 3) the reflection that negates ``axis``."""
    m = torch.eye(3, dtype=dtype)
    m[axis, axis] = -1.0
    return m


def yaw_matrix(angle: float, dtype=torch.float64) -> torch.Tensor:
    """(3, 3) rotation by ``angle`` radians about world Z."""
    c, s = math.cos(angle), math.sin(angle)
    return torch.tensor([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=dtype)


@dataclass
class Clip:
    """A crop before its features are made: local rotations (F, 22, 3, 3), root
    translation (F, 3), the skeleton's offsets (22, 3), float64. F = N + 1: the first frame
    only gives the second its velocities."""

    rotations: torch.Tensor
    translation: torch.Tensor
    offsets: torch.Tensor

    def root_positions(self) -> torch.Tensor:
        return self.offsets[0] + self.translation  # (F, 3)


def clip_from_features(seq: SequenceFeatures, offsets: torch.Tensor, rows: slice = slice(None)) -> Clip:
    """Rows of a take as a Clip (its cached frames: the take's first frame is already gone).
    ``offsets`` (22, 3): the skeleton its positions were made with."""
    offsets = offsets.double()
    rotations = rot6d_to_matrix(seq.rot6d[rows].double().unflatten(-1, (-1, 6)))
    return Clip(rotations, seq.positions[rows, 0].double() - offsets[0], offsets)


def sample_times(num_frames: int, length: int, speed: float, rng: np.random.Generator) -> torch.Tensor:
    """(length,) source times (frames) of a crop played ``speed`` times as fast, at a random
    start (a whole frame at speed 1: no interpolation); a take too short for it is
    front-padded (times before 0 read frame 0)."""
    room = num_frames - 1 - (length - 1) * speed
    if room < 0:
        start = room
    else:
        start = float(rng.integers(int(room) + 1)) if speed == 1.0 else rng.uniform(0.0, room)
    return (start + speed * torch.arange(length, dtype=torch.float64)).clamp(0.0, num_frames - 1)


def resample_clip(clip: Clip, times: torch.Tensor) -> Clip:
    """The clip at fractional frame ``times`` (F',): rotations slerped between their two
    neighbouring frames, the root path linear."""
    if torch.equal(times, times.round()):  # whole frames: no interpolation at all
        frames = times.long()
        return Clip(clip.rotations[frames], clip.translation[frames], clip.offsets)
    last = clip.rotations.shape[0] - 1
    lower = times.floor().long().clamp(0, max(last - 1, 0))
    upper = (lower + 1).clamp(max=last)
    w = (times - lower).clamp(0.0, 1.0)
    rotations = slerp_matrix(clip.rotations[lower], clip.rotations[upper], w[:, None].expand(-1, clip.rotations.shape[1]))
    translation = clip.translation[lower] * (1 - w[:, None]) + clip.translation[upper] * w[:, None]
    return Clip(rotations, translation, clip.offsets)


def mirror_clip(clip: Clip) -> Clip:
    """The left/right mirror image (module doc)."""
    m = reflection(lateral_axis(clip.offsets))
    w = reflection(WORLD_MIRROR_AXIS)
    rot = clip.rotations[:, mirror_permutation()]
    local = m @ rot @ m
    local[:, Joint.pelvis] = w @ rot[:, Joint.pelvis] @ m
    root = clip.root_positions() @ w.T
    return Clip(local, root - clip.offsets[0], clip.offsets)


def turn_clip(clip: Clip, angle: float) -> Clip:
    """The clip turned by ``angle`` radians about the up axis through its first frame's pelvis."""
    r = yaw_matrix(angle)
    root = clip.root_positions()
    pivot = root[0].clone()
    pivot[UP_AXIS] = 0.0
    rotations = clip.rotations.clone()
    rotations[:, Joint.pelvis] = r @ clip.rotations[:, Joint.pelvis]
    return Clip(rotations, (root - pivot) @ r.T + pivot - clip.offsets[0], clip.offsets)


def scale_clip(clip: Clip, factor: float) -> Clip:
    """A body ``factor`` times as large on a root path ``factor`` times as long."""
    return Clip(clip.rotations, clip.translation * factor, clip.offsets * factor)


def bend_wrists(clip: Clip, turns: torch.Tensor) -> Clip:
    """Each hand turned on its forearm: ``turns`` (2, 3, 3), left then right, post-multiply
    the wrists' local rotations for every frame."""
    rotations = clip.rotations.clone()
    for joint, turn in zip((Joint.l_wrist, Joint.r_wrist), turns):
        rotations[:, joint] = rotations[:, joint] @ turn
    return Clip(rotations, clip.translation, clip.offsets)


def random_turns(count: int, max_deg: float, rng: np.random.Generator) -> torch.Tensor:
    """(count, 3, 3): rotations by angles uniform in [0, max_deg] degrees about uniform random axes."""
    axes = rng.normal(size=(count, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    angles = np.radians(rng.uniform(0.0, max_deg, size=(count, 1)))
    return axis_angle_to_matrix(torch.from_numpy(axes * angles))


def clip_features(clip: Clip, rng: np.random.Generator | None = None, noise_m: float = 0.0,
                  noise_deg: float = 0.0) -> dict[str, torch.Tensor]:
    """A Clip of F frames -> the training sample's sparse (F-1, 54), motion (F-1, 132) and
    positions (F-1, 22, 3) (float32), as ``features.sequence_features`` makes them, with
    tracker noise when asked; and the skeleton ``offsets`` (22, 3) the positions used."""
    fk = forward_kinematics(clip.rotations, clip.offsets, clip.translation)
    tracker_pos = fk.positions[:, TRACKERS]  # (F, 3, 3)
    tracker_rot = fk.rotations[:, TRACKERS]  # (F, 3, 3, 3)
    if rng is not None and noise_m > 0:
        tracker_pos = tracker_pos + torch.from_numpy(rng.normal(0.0, noise_m, tuple(tracker_pos.shape)))
    if rng is not None and noise_deg > 0:
        axis_angle = torch.from_numpy(rng.normal(0.0, math.radians(noise_deg), tuple(tracker_pos.shape)))
        tracker_rot = tracker_rot @ axis_angle_to_matrix(axis_angle)
    return {
        "sparse": tracker_signal(tracker_rot, tracker_pos).float(),
        "motion": matrix_to_rot6d(clip.rotations[1:]).reshape(-1, MOTION_DIM).float(),
        "positions": fk.positions[1:].float(),
        "offsets": clip.offsets.float(),
    }


class Augmenter:
    """Draws and applies one augmentation per training crop (``AugmentConfig``)."""

    def __init__(self, config: AugmentConfig) -> None:
        problems = config.check()
        if problems:
            raise ValueError("; ".join(f"augment.{name}: {why}" for name, why in problems))
        self.config = config

    def window(self, seq: SequenceFeatures, offsets: torch.Tensor, length: int,
               rng: np.random.Generator) -> dict[str, torch.Tensor]:
        """A ``length``-frame sample of the take ``seq`` (posed through ``offsets`` (22, 3)):
        ``length`` + 1 of its frames (module doc), transformed as the config draws them."""
        c = self.config
        speed = rng.uniform(1 - c.time_warp, 1 + c.time_warp) if c.time_warp else 1.0
        times = sample_times(seq.num_frames, length + 1, speed, rng)
        first, last = int(times[0].floor()), min(int(times[-1].ceil()), seq.num_frames - 1)
        crop = resample_clip(clip_from_features(seq, offsets, slice(first, last + 1)), times - first)
        if c.mirror and rng.uniform() < c.mirror:
            crop = mirror_clip(crop)
        if c.yaw:
            crop = turn_clip(crop, rng.uniform(0.0, 2 * math.pi))
        if c.scale:
            crop = scale_clip(crop, rng.uniform(1 - c.scale, 1 + c.scale))
        if c.wrist_bend_deg:
            crop = bend_wrists(crop, random_turns(2, c.wrist_bend_deg, rng))
        return clip_features(crop, rng, c.tracker_noise_m, c.tracker_noise_deg)
