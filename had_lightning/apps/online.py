"""Online (streaming) reconstruction: push one tracking frame, get that frame's pose.

Causal by construction: the pose of frame t is the last row of the model's output on the
N frames ending at t (N = ``cfg.data.window``), front-padded by repeating the first row
until N frames exist, exactly the protocol's padding. Nothing after t is ever read. For
the diffusion methods every frame is a full sampler run (HAD at R = 8: 2·Rp + Ra = 10
network calls on one window).

What the stream does with the inputs (:class:`TrackerStream`):

* the first frame has no previous one: its velocities are zero (the protocol drops it;
  a stream cannot);
* a lost sample (NaN, or a zero quaternion) holds that tracker's last valid pose, so the
  model sees a tracker standing still; the frame it comes back has zero velocity (not a
  jump of the whole lost distance in one frame). A tracker never seen yet is put where a
  T-pose body under the head would have it. A frozen tracker (same numbers again) is valid
  input: the model sees a still hand;
* time stamps (optional, :class:`StreamingReconstructor`): a stamp that does not advance
  returns the previous pose without a model run; after a gap the next frame is used at once
  with zero velocities, nothing filled in, so no push runs the model more than once;
* noise (:class:`NoiseMode`): ``fixed`` starts every window's sampler from the same noise,
  so the pose is a smooth function of the input and consecutive frames agree;
  ``per_window`` is the protocol's per-window seed (``inference.predictor``'s default), which
  draws every frame's pose independently and shows as jitter.

:func:`online_predictions` computes the same poses for a whole take in batches (what
the measurements in ``online_eval`` use); the tests check it against frame-by-frame ``push``.
This module never imports ``reconstruct`` (the take-level flow imports it).
"""

from __future__ import annotations

import time as _time
from collections import deque
from dataclasses import dataclass, replace

import numpy as np
import torch

from ..data.features import SPARSE_ROTATION_VELOCITY, SPARSE_VELOCITY
from ..geometry import TRACKERS, Joint, rest_positions
from ..inference import Backend, NoiseMode, Predictor, default_method, predictor, resolve
from .device import MIN_QUATERNION_NORM, NUM_TRACKERS, Calibration, Convention, standing_rotation, to_model_world
from .model import pose_from_rot6d
from .tracking_io import MAX_POSITION_M, MAX_QUATERNION_NORM, hold_last_valid, sparse_from_trackers

# The 54-d row layout: data.features, SPARSE_* slices.
IDENTITY_6D = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)  # first two columns of the identity


# --- Predictions of a whole stream ---------------------------------------------------------


def causal_window_index(frames: torch.Tensor, window: int) -> torch.Tensor:
    """(F,) target frames -> (F, N) the rows of the window ending at each (front padding reads row 0)."""
    return (frames[:, None] + torch.arange(1 - window, 1)[None]).clamp_min(0)


def online_predictions(predictor: Predictor, rows: torch.Tensor, window: int, batch_size: int = 64,
                       frames: torch.Tensor | None = None) -> torch.Tensor:
    """rows (T, 54) as the stream built them -> (F, 132): each frame's pose from its causal
    window (``frames``: which ones, default all), batched. The same numbers as ``push``."""
    frames = torch.arange(rows.shape[0]) if frames is None else frames
    out = []
    with torch.no_grad():
        for first in range(0, len(frames), batch_size):
            index = causal_window_index(frames[first : first + batch_size], window)
            out.append(predictor(rows[index].float())[:, -1].double().cpu())  # (b, 132): the newest frame
    return torch.cat(out)


# --- Inputs, frame by frame ----------------------------------------------------------------


class TrackerStream:
    """Tracker frames in, 54-d rows out, causally (the rules in the module doc).

    offsets (22, 3): the model's skeleton, for where a tracker never seen yet would be.
    """

    def __init__(self, offsets: torch.Tensor):
        rest = rest_positions(offsets.double())  # (22, 3) body frame, T-pose
        self.rest_from_head = rest[list(TRACKERS)] - rest[Joint.head]  # (3, 3)
        self.rest_head_height = float(rest[Joint.head, 1] - rest[:, 1].min())
        self.reset()

    def reset(self) -> None:
        self.last_pos: torch.Tensor | None = None  # (3, 3) the pose used at the previous frame
        self.last_rot: torch.Tensor | None = None
        self.seen = torch.zeros(NUM_TRACKERS, dtype=torch.bool)
        self.held = torch.zeros(NUM_TRACKERS, dtype=torch.bool)

    def restart(self) -> None:
        """The next frame follows a gap in time: it gets zero velocities, as after a loss."""
        self.held = torch.ones(NUM_TRACKERS, dtype=torch.bool)

    def _unseen(self, pos: torch.Tensor, rot: torch.Tensor, known: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Fill trackers in ``~known`` from a T-pose body under the head (or standing at the origin)."""
        if known[0]:
            left = rot[0][:, 0]  # the head's left (SMPL +X)
            head = pos[0]
        else:
            left = torch.tensor([1.0, 0.0, 0.0], dtype=pos.dtype)  # AMASS's rest: facing -Y, left +X
            head = torch.tensor([0.0, 0.0, self.rest_head_height], dtype=pos.dtype)
        body = standing_rotation(left)
        guess_pos = head + self.rest_from_head.to(pos) @ body.T  # (3, 3)
        guess_rot = body.expand(NUM_TRACKERS, 3, 3)
        mask = ~known
        return torch.where(mask[:, None], guess_pos, pos), torch.where(mask[:, None, None], guess_rot, rot)

    def push(self, positions: torch.Tensor, rotations: torch.Tensor, valid: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """positions (3, 3), rotations (3, 3, 3) model world, valid (3,) -> (row (54,), held (3,))."""
        if self.last_pos is None:
            pos, rot = positions.clone(), rotations.clone()
        else:
            pos = torch.where(valid[:, None], positions, self.last_pos)
            rot = torch.where(valid[:, None, None], rotations, self.last_rot)
        self.seen |= valid
        if not bool(self.seen.all()):
            pos, rot = self._unseen(pos, rot, self.seen)
        restart = valid & self.held  # back after a loss: no velocity across the gap
        previous_pos = pos if self.last_pos is None else self.last_pos
        previous_rot = rot if self.last_rot is None else self.last_rot
        row = sparse_from_trackers(torch.stack([previous_pos, pos]), torch.stack([previous_rot, rot]))[0]  # (54,)
        for k in torch.nonzero(restart).flatten().tolist():
            row[SPARSE_ROTATION_VELOCITY.start + 6 * k : SPARSE_ROTATION_VELOCITY.start + 6 * k + 6] = torch.tensor(IDENTITY_6D)
            row[SPARSE_VELOCITY.start + 3 * k : SPARSE_VELOCITY.start + 3 * k + 3] = 0.0
        self.last_pos, self.last_rot = pos, rot
        self.held = ~valid
        return row, ~valid


def stream_sparse(positions: torch.Tensor, rotations: torch.Tensor, valid: torch.Tensor | None = None,
                  offsets: torch.Tensor | None = None) -> torch.Tensor:
    """A whole take through :class:`TrackerStream`: (T, 3, 3), (T, 3, 3, 3), valid (T, 3) -> (T, 54).

    Without losses this is the protocol's rows with one zero-velocity row for frame 0 in
    front, computed at once; with losses, frame by frame (``offsets`` then needed only if
    a tracker is lost from the very first frame)."""
    if valid is None or bool(valid.all()):
        first = sparse_from_trackers(positions[[0, 0]], rotations[[0, 0]])  # (1, 54): zero velocity
        return torch.cat([first, sparse_from_trackers(positions, rotations)])
    stream = TrackerStream(offsets if offsets is not None else torch.zeros(22, 3, dtype=torch.float64))
    safe_pos = torch.where(valid[..., None], positions, torch.zeros_like(positions))
    safe_rot = torch.where(valid[..., None, None], rotations, torch.eye(3, dtype=rotations.dtype).expand_as(rotations))
    return torch.stack([stream.push(p, r, v)[0] for p, r, v in zip(safe_pos, safe_rot, valid)])


def held_positions(positions: torch.Tensor, valid: torch.Tensor) -> torch.Tensor:
    """(T, 3, 3) with each lost sample replaced by its tracker's last valid one (what the stream uses)."""
    return torch.from_numpy(hold_last_valid(positions.numpy(), valid.numpy()))


# --- The streaming reconstructor ------------------------------------------------------------

#: A frame stamped more than this many frame intervals after the previous one follows a gap.
GAP_TOLERANCE = 1.5


@dataclass
class StreamPose:
    """One frame's pose: local_rotations (22, 3, 3) (joint 0 global), root_translation (3,),
    positions (22, 3) world metres, held (3,) which trackers were held, seconds the push took.

    ``gap_frames``: frames missing before this one by the time stamps (none is made up: the
    frame gets zero velocities, as after a loss, and costs one model run like any other);
    ``repeated``: the time stamp did not advance, so this is the previous pose again (no
    model run); ``calls``: model runs this push made (0 or 1: the latency bound).
    """

    local_rotations: torch.Tensor
    root_translation: torch.Tensor
    positions: torch.Tensor
    held: torch.Tensor
    seconds: float
    time: float | None = None
    gap_frames: int = 0
    repeated: bool = False
    calls: int = 1


class StreamingReconstructor:
    """``push(positions (3, 3), quaternions (3, 4), time=None)`` at 60 fps -> :class:`StreamPose` of that frame.

    Trackers in the order head, left hand, right hand; quaternions x, y, z, w in
    ``convention``; NaN, a zero quaternion or a position beyond ``MAX_POSITION_M`` marks a
    lost sample (held). ``calibration`` as in ``tracking_io``. ``time`` (seconds, optional):
    a stamp that does not advance returns the previous pose; one after a gap is used at
    once, with zero velocities (nothing is filled in, so no push ever runs the model twice).
    ``backend``: what runs the networks (``inference.Backend``: eager PyTorch, or ONNX Runtime,
    ~2.5x faster on one small window; ``auto`` picks ONNX Runtime where it is installed).
    ``arm_ik``: each wrist put on its hand tracker by the arm IK (``geometry.arm_ik``).
    ``had_lightning.Stream`` is this class.
    """

    def __init__(self, module, method: str | None = None, noise: NoiseMode = NoiseMode.fixed,
                 convention: Convention = Convention.amass, calibration: Calibration | None = None,
                 fps: float = 60.0, backend: Backend | str = Backend.eager, arm_ik: bool = False):
        self.method = method or default_method(module)
        self.arm_ik = arm_ik  # each wrist put on its hand tracker (geometry.arm_ik)
        self.window = int(module.cfg.data.window)
        self.backend = resolve(backend) if module.is_diffusion else Backend.eager
        self.predictor = predictor(module.eval(), self.method, noise=noise, backend=self.backend)
        self.offsets = module.offsets.detach().double().cpu()
        self.convention = Convention(convention)
        self.calibration = calibration
        self.fps = float(fps)
        self.trackers = TrackerStream(self.offsets)
        self.rows: deque[torch.Tensor] = deque(maxlen=self.window)
        self.last_time: float | None = None
        self.last_pose: StreamPose | None = None

    def reset(self) -> None:
        self.trackers.reset()
        self.rows.clear()
        self.last_time, self.last_pose = None, None

    def _valid(self, pos: torch.Tensor, quat: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        norms = torch.linalg.norm(torch.nan_to_num(quat, posinf=0.0, neginf=0.0), dim=-1)
        valid = (torch.isfinite(pos).all(-1) & torch.isfinite(quat).all(-1) & (norms > MIN_QUATERNION_NORM)
                 & (norms < MAX_QUATERNION_NORM) & (torch.nan_to_num(pos).abs() <= MAX_POSITION_M).all(-1))
        return valid, norms

    def push(self, positions, quaternions, time: float | None = None) -> StreamPose:
        start = _time.perf_counter()
        gap = 0
        if time is not None and self.last_time is not None and self.last_pose is not None:
            if not time > self.last_time:  # repeated (or NaN, or earlier): nothing new to show
                return replace(self.last_pose, seconds=_time.perf_counter() - start, time=float(time), gap_frames=0,
                               repeated=True, calls=0)
            gap = max(0, int(round((time - self.last_time) * self.fps)) - 1) \
                if (time - self.last_time) * self.fps > GAP_TOLERANCE else 0
        pos = torch.as_tensor(np.asarray(positions, dtype=np.float64)).reshape(NUM_TRACKERS, 3)
        quat = torch.as_tensor(np.asarray(quaternions, dtype=np.float64)).reshape(NUM_TRACKERS, 4)
        valid, norms = self._valid(pos, quat)
        pos = torch.where(valid[:, None], pos, torch.zeros_like(pos))
        quat = torch.where(valid[:, None], quat / norms.clamp_min(MIN_QUATERNION_NORM)[:, None],
                           torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=quat.dtype))
        pos, rot = to_model_world(pos, quat, self.convention)
        if self.calibration is not None:
            pos, rot = self.calibration.apply(pos, rot)
        if gap:
            self.trackers.restart()  # no velocity across the gap
        row, held = self.trackers.push(pos, rot, valid)
        self.rows.append(row)
        rows = list(self.rows)
        window = torch.stack([rows[0]] * (self.window - len(rows)) + rows)  # (N, 54) front-padded
        with torch.no_grad():
            rot6d = self.predictor(window[None].float())[0, -1:].double().cpu()  # (1, 132)
        head = self.trackers.last_pos[0:1]  # (1, 3) the head actually used (held if lost)
        hands = (self.trackers.last_pos[None, 1:], self.trackers.last_rot[None, 1:]) if self.arm_ik else None
        local, root, joints = pose_from_rot6d(rot6d, self.offsets, head, hands)
        if time is not None and time == time:
            self.last_time = float(time)
        self.last_pose = StreamPose(local_rotations=local[0], root_translation=root[0], positions=joints[0], held=held,
                                    seconds=_time.perf_counter() - start, time=None if time is None else float(time),
                                    gap_frames=gap)
        return self.last_pose
