"""Tracking input: the checks and repairs, 60 fps, the model's world.

The file formats (CSV, JSON, ``.npz``) are read and written by ``tracking_files``
(re-exported here: ``read_tracking``, ``write_tracking``, ``csv_columns``, ``RawTracking``).

What the numbers must mean, and the two coordinate conventions a file may be in, are
in :mod:`device` (``Convention``, ``Calibration``).

:func:`prepare_tracking` checks a take and brings it to 60 fps. Faults that cannot be
repaired raise :class:`TrackingError` (``str()`` is one line); repairs that are obvious
(renormalising quaternions, holding a lost tracker with ``fill_gaps``) are made and
listed in ``Tracking.notes``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ..data.features import tracker_signal
from ..geometry import TRACKER_NAMES, TRACKERS, forward_kinematics, matrix_to_quaternion, slerp_matrix
from .device import (MIN_QUATERNION_NORM, NUM_TRACKERS, Calibration, Convention, TrackingError, to_model_world,
                     tpose_calibration)
from .plausibility import QuatOrder, check_body
from .tracking_files import RawTracking, csv_columns, read_tracking, write_tracking  # noqa: F401 (re-exported)

TARGET_FPS = 60.0
#: Below this a take is too coarse to invent 60 fps motion from (as data.resample).
MIN_SOURCE_FPS = 20.0
#: Frame intervals within this share of 1/60 s of it count as 60 fps and are kept as they
#: are (headsets stamp frames with a little jitter); otherwise the take is resampled.
RATE_TOLERANCE = 0.05
#: A quaternion whose norm is off 1 by more than this is renormalised with a note.
QUATERNION_TOLERANCE = 1e-3
#: Plausible ranges: a tracker further than this from the origin (metres) is a unit or
#: encoding fault, a quaternion longer than this is not a rotation, a time stamp beyond
#: this (seconds; Unix time is ~1.8e9) is not a time.
MAX_POSITION_M = 1000.0
#: A take beyond ``MAX_POSITION_M`` whose numbers, read as millimetres, all lie within
#: this many metres of the origin (a room) is named as one in millimetres (``--unit mm``).
MAX_ROOM_M = 10.0
MM_TO_M = 0.001
#: ... and whose typical tracker is this many of them from the origin (not one bad value).
MIN_TYPICAL_MM = 100.0
MAX_QUATERNION_NORM = 1000.0
MAX_TIME_S = 1e11

#: Frames per block when a take is turned into the model's world.
PREPARE_BLOCK_FRAMES = 65536


@dataclass
class Tracking:
    """A checked take in the model's world (Z-up, body-frame orientations), at ``fps``.

    time: (T,) seconds. positions: (T, 3, 3) metres, [frame, tracker, xyz]. rotations:
    (T, 3, 3, 3) global orientations. Trackers in the order ``TRACKER_NAMES``.
    """

    time: torch.Tensor
    positions: torch.Tensor
    rotations: torch.Tensor
    fps: float = TARGET_FPS
    source: str = ""
    notes: list[str] = field(default_factory=list)

    @property
    def num_frames(self) -> int:
        return int(self.time.shape[0])

    def frames(self, lo: int, hi: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Frames lo .. hi - 1: time (n,), positions (n, 3, 3), rotations (n, 3, 3, 3) (as
        ``tracking_stream.StreamedTracking`` gives them: ``reconstruct`` reads either)."""
        return self.time[lo:hi], self.positions[lo:hi], self.rotations[lo:hi]

    def sparse(self) -> torch.Tensor:
        """(T - 1, 54) the protocol's input (first frame dropped: it has no velocity)."""
        return sparse_from_trackers(self.positions, self.rotations)

    def quaternions(self) -> torch.Tensor:
        """(T, 3, 4) the orientations as unit quaternions (x, y, z, w), model world."""
        return matrix_to_quaternion(self.rotations)


def sparse_from_trackers(positions: torch.Tensor, rotations: torch.Tensor) -> torch.Tensor:
    """(T, 3, 3) tracker positions, (T, 3, 3, 3) orientations -> (T - 1, 54), ``sparse_signal``'s
    numbers without the 22-joint arrays (``features.tracker_signal``)."""
    return tracker_signal(rotations, positions)


# --- Checking and 60 fps --------------------------------------------------------------


def tracker_validity(positions: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
    """(T, 3) bool: the sample has finite numbers and a quaternion that is not zero."""
    finite = np.isfinite(positions).all(-1) & np.isfinite(quaternions).all(-1)
    norms = np.linalg.norm(np.where(np.isfinite(quaternions), quaternions, 0.0), axis=-1)
    return finite & (norms > MIN_QUATERNION_NORM)


def check_plausible(time: np.ndarray, positions: np.ndarray, quaternions: np.ndarray, source: str = "",
                    first_frame: int = 0) -> None:
    """One TrackingError line for the first finite number out of its plausible range
    (``MAX_TIME_S``, ``MAX_POSITION_M``, ``MAX_QUATERNION_NORM``); NaN is a lost sample, not checked here.
    ``first_frame``: the take's frame number of row 0 (a block of a longer take)."""
    big_time = np.abs(time) > MAX_TIME_S
    if big_time.any():
        i = int(np.argmax(big_time))
        raise TrackingError(source, f"frame {first_frame + i}: time stamp {time[i]:.6g} s is beyond {MAX_TIME_S:g} s "
                            "(seconds expected)")
    with np.errstate(invalid="ignore"):
        far = (np.abs(positions) > MAX_POSITION_M) & np.isfinite(positions)  # (T, 3, 3)
        norms = np.linalg.norm(np.where(np.isfinite(quaternions), quaternions, 0.0) / MAX_QUATERNION_NORM, axis=-1)
    if far.any():
        i, k, _ = (int(v) for v in np.argwhere(far)[0])
        value = positions[i, k][np.abs(positions[i, k]) > MAX_POSITION_M][0]
        finite = np.where(np.isfinite(positions), positions, np.nan)
        with np.errstate(all="ignore"):  # 1e300 overflows the norm: it is not millimetres anyway
            typical = float(np.nanmedian(np.linalg.norm(finite, axis=-1)))  # NaN rows stay NaN: not counted
            reach = float(np.nanmax(np.abs(finite)))
        in_mm = typical >= MIN_TYPICAL_MM and reach * MM_TO_M <= MAX_ROOM_M
        hint = ": the positions look like millimetres: pass --unit mm" if in_mm else ""
        raise TrackingError(source, f"frame {first_frame + i}: {TRACKER_NAMES[k]} position {value:.6g} is beyond +-{MAX_POSITION_M:g} m "
                            f"(metres expected){hint}")
    long = norms > 1.0
    if long.any():
        i, k = (int(v) for v in np.argwhere(long)[0])
        raise TrackingError(source, f"frame {first_frame + i}: {TRACKER_NAMES[k]} quaternion has length {float(norms[i, k]) * MAX_QUATERNION_NORM:.6g}, "
                            f"beyond {MAX_QUATERNION_NORM:g}: not a rotation")


def hold_last_valid(values: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """(T, K, ...) values, (T, K) valid -> each invalid sample replaced by the last valid one
    of its tracker (the first valid one before any). A tracker never valid is left as is."""
    frames = np.arange(values.shape[0])[:, None]
    last = np.maximum.accumulate(np.where(valid, frames, -1), axis=0)  # (T, K)
    first = np.argmax(valid, axis=0)  # (K,) first valid frame
    source = np.where(last < 0, first[None], last)
    return values[source, np.arange(values.shape[1])[None]]


def prepare_tracking(
    raw: RawTracking,
    convention: Convention = Convention.amass,
    fill_gaps: bool = False,
    calibration: Calibration | None = None,
    fps: float = TARGET_FPS,
) -> Tracking:
    """Check a take, turn it into the model's world and bring it to ``fps``.

    Faults (one line each, :class:`TrackingError`): no frames, time not finite or not
    increasing, a lost sample (NaN or a zero quaternion) unless ``fill_gaps`` holds the
    tracker's last valid pose, a take slower than ``MIN_SOURCE_FPS``. Repairs (noted):
    quaternions off unit length are renormalised; gaps filled; other rates resampled.
    """
    src = raw.source
    if raw.num_frames == 0:
        raise TrackingError(src, "no frames")
    time, positions, quats = (np.asarray(a, dtype=np.float64) for a in (raw.time, raw.positions, raw.quaternions))
    notes: list[str] = []
    if not np.isfinite(time).all():
        bad = int(np.argmin(np.isfinite(time)))
        raise TrackingError(src, f"frame {bad}: the time stamp is not a number")
    check_plausible(time, positions, quats, src)
    steps = np.diff(time)
    if (steps <= 0).any():
        i = int(np.argmax(steps <= 0)) + 1
        how = "goes backwards" if steps[i - 1] < 0 else "repeats"
        raise TrackingError(src, f"time {how} at frame {i} ({time[i]:.4f} s after {time[i - 1]:.4f} s)")

    valid = tracker_validity(positions, quats)
    for k, name in enumerate(TRACKER_NAMES):
        lost = ~valid[:, k]
        if lost.all():
            raise TrackingError(src, f"{name} has no valid sample")
        if lost.any():
            first = int(np.argmax(lost))
            if not fill_gaps:
                raise TrackingError(src, f"{name} is lost in {int(lost.sum())} frame(s) (NaN or a zero quaternion; "
                                    f"first at frame {first}, t = {time[first]:.3f} s); pass --fill-gaps to "
                                    "hold its last valid pose")
            notes.append(f"{name}: held the last valid pose over {int(lost.sum())} lost frame(s)")
    if not valid.all():
        positions, quats = hold_last_valid(positions, valid), hold_last_valid(quats, valid)

    norms = np.linalg.norm(quats, axis=-1, keepdims=True)  # (T, 3, 1)
    off = np.abs(norms - 1.0)
    if off.max() > QUATERNION_TOLERANCE:
        notes.append(f"renormalised {int((off > QUATERNION_TOLERANCE).sum())} quaternion(s) that were off unit "
                     f"length by up to {float(off.max()):.3g}")
    quats = quats / norms

    # In blocks of frames: a 10-hour take holds only its result, not every intermediate of it.
    pos = torch.empty(positions.shape, dtype=torch.float64)
    rot = torch.empty((*positions.shape[:2], 3, 3), dtype=torch.float64)
    for first in range(0, len(time), PREPARE_BLOCK_FRAMES):
        block = slice(first, first + PREPARE_BLOCK_FRAMES)
        p, r = to_model_world(torch.from_numpy(positions[block]), torch.from_numpy(quats[block]), convention)
        if calibration is not None:
            p, r = calibration.apply(p, r)
        pos[block], rot[block] = p, r
    del positions, quats
    t = torch.from_numpy(time)
    t, pos, rot, note = resample_tracking(t, pos, rot, fps, src)
    if note:
        notes.append(note)
    return Tracking(time=t, positions=pos, rotations=rot, fps=fps, source=src, notes=notes)


def resample_tracking(time: torch.Tensor, positions: torch.Tensor, rotations: torch.Tensor, fps: float = TARGET_FPS,
                      source: str = "") -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, str]:
    """Bring (T,), (T, 3, 3), (T, 3, 3, 3) to a uniform ``fps`` grid from the first stamp.

    Intervals within ``RATE_TOLERANCE`` of 1/fps are kept as they are. Otherwise positions
    are interpolated linearly and orientations by slerp. Returns the note to show, or "".
    """
    frames = time.shape[0]
    if frames < 2:
        return time, positions, rotations, ""
    steps = torch.diff(time)
    if bool(((steps * fps - 1).abs() <= RATE_TOLERANCE).all()):
        return time, positions, rotations, ""
    rate = 1.0 / float(steps.median())
    if rate < MIN_SOURCE_FPS:
        raise TrackingError(source, f"frames come at {rate:.3g} fps; at least {MIN_SOURCE_FPS:g} fps is needed "
                            f"to resample to {fps:g} fps")
    grid = time[0] + torch.arange(0, int(math.floor(float(time[-1] - time[0]) * fps + 1e-6)) + 1, dtype=torch.float64) / fps
    lower = (torch.searchsorted(time, grid, right=True) - 1).clamp(0, frames - 2)  # (T',)
    w = ((grid - time[lower]) / (time[lower + 1] - time[lower])).clamp(0, 1)  # (T',)
    pos = positions[lower] + w[:, None, None] * (positions[lower + 1] - positions[lower])
    rot = slerp_matrix(rotations[lower], rotations[lower + 1], w[:, None].expand(-1, rotations.shape[1]))
    return grid, pos, rot, f"resampled from {rate:.4g} fps to {fps:g} fps ({frames} -> {len(grid)} frames)"


def load_tracking(path: str | Path, convention: Convention = Convention.amass, fill_gaps: bool = False,
                  calibration: Calibration | None = None, tpose_frame: int | None = None) -> Tracking:
    """read_tracking + prepare_tracking + :func:`load_calibration_frame` + the ``plausibility`` checks."""
    raw = read_tracking(path)
    tracking = load_calibration_frame(prepare_tracking(raw, convention, fill_gaps, calibration), tpose_frame)
    check_body(tracking, raw.positions, raw.quaternions, convention, QuatOrder.xyzw, calibration)
    return tracking


def load_calibration_frame(tracking: Tracking, tpose_frame: int | None) -> Tracking:
    """``tpose_frame`` (a 60 fps frame index, or None: nothing) calibrates the orientations
    from a T-pose there, after any calibration file's fix."""
    if tpose_frame is None:
        return tracking
    if not 0 <= tpose_frame < tracking.num_frames:
        raise TrackingError(tracking.source, f"--tpose-frame {tpose_frame} is outside the {tracking.num_frames} frames")
    try:
        fix = tpose_calibration(tracking.positions[tpose_frame], tracking.rotations[tpose_frame])
    except TrackingError as err:
        raise TrackingError(tracking.source, f"frame {tpose_frame}: {err.fault}") from None
    tracking.positions, tracking.rotations = fix.apply(tracking.positions, tracking.rotations)
    tracking.notes.append(f"calibrated the orientations from the T-pose at frame {tpose_frame}")
    return tracking


# --- From motion capture ----------------------------------------------------------------


def trackers_from_motion(local_rotations: torch.Tensor, root_translation: torch.Tensor, offsets: torch.Tensor,
                         fps: float = TARGET_FPS, source: str = "") -> tuple[Tracking, torch.Tensor, torch.Tensor]:
    """A 22-joint take -> (its trackers, world positions (T, 22, 3), global rotations (T, 22, 3, 3)).

    local_rotations (T, 22, 3, 3), root_translation (T, 3), offsets (22, 3): the skeleton
    the positions are measured on (the protocol's: the model's canonical one).
    """
    fk = forward_kinematics(local_rotations, offsets, root_translation)
    trackers = list(TRACKERS)
    frames = local_rotations.shape[0]
    tracking = Tracking(time=torch.arange(frames, dtype=torch.float64) / fps, positions=fk.positions[:, trackers],
                        rotations=fk.rotations[:, trackers], fps=fps, source=source)
    return tracking, fk.positions, fk.rotations
