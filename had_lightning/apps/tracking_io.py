"""Tracking input: the file schema, the checks and repairs, 60 fps.

A take is, per frame, a time stamp (seconds) and the position (metres) and orientation
(unit quaternion ``x, y, z, w``) of the three trackers ``TRACKER_NAMES``: head, left
hand, right hand. Three file formats hold the same numbers:

* CSV: a header row, then one row per frame with the columns :func:`csv_columns`
  (``time, head_px, head_py, head_pz, head_qx, head_qy, head_qz, head_qw, left_hand_px,
  ...``) in any order; extra columns are ignored, rows starting with ``#`` skipped, an
  empty cell or ``nan`` is a lost sample;
* JSON: ``{"frames": [{"time": t, "head": {"position": [x, y, z], "rotation": [x, y, z, w]},
  "left_hand": {...}, "right_hand": {...}}, ...]}`` (``null`` for a lost value);
* ``.npz``: ``time`` (T,), ``positions`` (T, 3, 3), ``quaternions`` (T, 3, 4), trackers in
  the order head, left hand, right hand.

What the numbers must mean, and the two coordinate conventions a file may be in, are
in :mod:`device` (``Convention``, ``Calibration``).

:func:`prepare_tracking` checks a take and brings it to 60 fps. Faults that cannot be
repaired raise :class:`TrackingError` (``str()`` is one line); repairs that are obvious
(renormalising quaternions, holding a lost tracker with ``fill_gaps``) are made and
listed in ``Tracking.notes``.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch

from ..data.features import sparse_signal
from ..geometry import NUM_JOINTS, TRACKER_NAMES, TRACKERS, forward_kinematics, matrix_to_quaternion, slerp_matrix
from .device import NUM_TRACKERS, Calibration, Convention, TrackingError, to_model_world, tpose_calibration

TARGET_FPS = 60.0
#: Below this a take is too coarse to invent 60 fps motion from (as data.resample).
MIN_SOURCE_FPS = 20.0
#: Frame intervals within this share of 1/60 s of it count as 60 fps and are kept as they
#: are (headsets stamp frames with a little jitter); otherwise the take is resampled.
RATE_TOLERANCE = 0.05
#: A quaternion whose norm is off 1 by more than this is renormalised with a note.
QUATERNION_TOLERANCE = 1e-3
#: A quaternion shorter than this carries no orientation: the sample counts as lost.
MIN_QUATERNION_NORM = 1e-6

POSITION_FIELDS = ("px", "py", "pz")
QUATERNION_FIELDS = ("qx", "qy", "qz", "qw")


def csv_columns() -> list[str]:
    """The CSV header: ``time`` then, per tracker, position and quaternion (x, y, z, w)."""
    return ["time"] + [f"{name}_{f}" for name in TRACKER_NAMES for f in POSITION_FIELDS + QUATERNION_FIELDS]


@dataclass
class RawTracking:
    """A file's numbers as written: time (T,) s, positions (T, 3, 3), quaternions (T, 3, 4) x y z w."""

    time: np.ndarray
    positions: np.ndarray
    quaternions: np.ndarray
    source: str = ""

    @property
    def num_frames(self) -> int:
        return int(self.time.shape[0])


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

    def sparse(self) -> torch.Tensor:
        """(T - 1, 54) the protocol's input (first frame dropped: it has no velocity)."""
        return sparse_from_trackers(self.positions, self.rotations)

    def quaternions(self) -> torch.Tensor:
        """(T, 3, 4) the orientations as unit quaternions (x, y, z, w), model world."""
        return matrix_to_quaternion(self.rotations)


def sparse_from_trackers(positions: torch.Tensor, rotations: torch.Tensor) -> torch.Tensor:
    """(T, 3, 3) tracker positions, (T, 3, 3, 3) orientations -> (T - 1, 54) by ``sparse_signal``."""
    frames = positions.shape[0]
    all_rot = torch.eye(3, dtype=rotations.dtype).repeat(frames, NUM_JOINTS, 1, 1)  # (T, 22, 3, 3)
    all_pos = torch.zeros(frames, NUM_JOINTS, 3, dtype=positions.dtype)
    all_rot[:, list(TRACKERS)] = rotations
    all_pos[:, list(TRACKERS)] = positions
    return sparse_signal(all_rot, all_pos)


# --- Reading --------------------------------------------------------------------------


def read_tracking(path: str | Path) -> RawTracking:
    """Read a ``.csv``, ``.json`` or ``.npz`` tracking file (schema: module doc)."""
    path = Path(path)
    if not path.is_file():
        raise TrackingError(str(path), "no such file")
    suffix = path.suffix.lower()
    readers = {".csv": _read_csv, ".json": _read_json, ".npz": _read_npz}
    if suffix not in readers:
        raise TrackingError(str(path), f"unsupported tracking format {suffix!r} (use .csv, .json or .npz)")
    raw = readers[suffix](path)
    raw.source = str(path)
    return raw


def _from_table(table: np.ndarray, source: str) -> RawTracking:
    """(T, 22) columns in ``csv_columns`` order -> RawTracking."""
    per_tracker = table[:, 1:].reshape(-1, NUM_TRACKERS, 7)  # (T, 3, px py pz qx qy qz qw)
    return RawTracking(time=table[:, 0].copy(), positions=per_tracker[..., :3].copy(),
                       quaternions=per_tracker[..., 3:].copy(), source=source)


def _read_csv(path: Path) -> RawTracking:
    with open(path, newline="", encoding="utf-8", errors="replace") as f:
        rows = [(n, row) for n, row in enumerate(csv.reader(f), start=1)
                if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")]
    if not rows:
        raise TrackingError(str(path), "empty file")
    header = [h.strip() for h in rows[0][1]]
    wanted = csv_columns()
    missing = [c for c in wanted if c not in header]
    if missing:
        shown = ", ".join(missing[:6]) + (f" and {len(missing) - 6} more" if len(missing) > 6 else "")
        raise TrackingError(str(path), f"missing column(s) {shown} (the header needs: time, "
                            "<tracker>_px/py/pz/qx/qy/qz/qw for head, left_hand, right_hand)")
    index = [header.index(c) for c in wanted]
    table = np.empty((len(rows) - 1, len(wanted)))
    for r, (line, row) in enumerate(rows[1:]):
        if len(row) < len(header):
            raise TrackingError(str(path), f"line {line} has {len(row)} fields, the header {len(header)}")
        for k, i in enumerate(index):
            cell = row[i].strip()
            try:
                table[r, k] = float(cell) if cell else math.nan
            except ValueError:
                raise TrackingError(str(path), f"line {line}, column {header[i]}: {cell!r} is not a number") from None
    return _from_table(table, str(path))


def _read_json(path: Path) -> RawTracking:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise TrackingError(str(path), f"not valid JSON ({err})") from None
    frames = doc.get("frames") if isinstance(doc, dict) else None
    if not isinstance(frames, list):
        raise TrackingError(str(path), 'a tracking JSON is {"frames": [{"time": ..., "head": ..., ...}, ...]}')

    def numbers(value, size: int, where: str) -> list[float]:
        if value is None:
            return [math.nan] * size
        if not isinstance(value, list) or len(value) != size:
            raise TrackingError(str(path), f"{where} must be a list of {size} numbers")
        try:
            return [math.nan if v is None else float(v) for v in value]
        except (TypeError, ValueError):
            raise TrackingError(str(path), f"{where} holds a non-number") from None

    table = np.empty((len(frames), 1 + 7 * NUM_TRACKERS))
    for i, frame in enumerate(frames):
        if not isinstance(frame, dict) or "time" not in frame:
            raise TrackingError(str(path), f"frame {i} has no 'time'")
        row = numbers([frame["time"]], 1, f"frame {i} time")
        for name in TRACKER_NAMES:
            tracker = frame.get(name)
            if tracker is not None and not isinstance(tracker, dict):
                raise TrackingError(str(path), f"frame {i}: {name} must be {{'position': ..., 'rotation': ...}}")
            if name not in frame:
                raise TrackingError(str(path), f"frame {i} has no {name!r}")
            tracker = tracker or {}
            row += numbers(tracker.get("position"), 3, f"frame {i} {name} position")
            row += numbers(tracker.get("rotation"), 4, f"frame {i} {name} rotation")
        table[i] = row
    return _from_table(table, str(path))


def _read_npz(path: Path) -> RawTracking:
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as err:
        raise TrackingError(str(path), f"not a readable .npz ({err})") from None
    with z:
        missing = [k for k in ("time", "positions", "quaternions") if k not in z.files]
        if missing:
            raise TrackingError(str(path), f"missing array(s) {missing} (needs time, positions, quaternions)")
        time, pos, quat = (np.asarray(z[k], dtype=np.float64) for k in ("time", "positions", "quaternions"))
    t = time.shape[0] if time.ndim == 1 else -1
    if t < 0 or pos.shape != (t, NUM_TRACKERS, 3) or quat.shape != (t, NUM_TRACKERS, 4):
        raise TrackingError(str(path), f"time {time.shape}, positions {pos.shape}, quaternions {quat.shape} "
                            "are not (T,), (T, 3, 3), (T, 3, 4)")
    return RawTracking(time=time, positions=pos, quaternions=quat, source=str(path))


# --- Writing (examples, tests, and anyone who converts their own logs) -----------------


def write_tracking(path: str | Path, time: np.ndarray, positions: np.ndarray, quaternions: np.ndarray) -> None:
    """Write (T,), (T, 3, 3), (T, 3, 4) as ``.csv``, ``.json`` or ``.npz`` by the suffix."""
    path = Path(path)
    time, positions, quaternions = (np.asarray(a, dtype=np.float64) for a in (time, positions, quaternions))
    suffix = path.suffix.lower()
    if suffix == ".npz":
        np.savez(path, time=time, positions=positions, quaternions=quaternions)
    elif suffix == ".csv":
        table = np.concatenate([time[:, None], np.concatenate([positions, quaternions], -1).reshape(len(time), -1)], 1)
        with open(path, "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(csv_columns())
            writer.writerows([[f"{v:.6f}" for v in row] for row in table])
    elif suffix == ".json":
        def clean(values: np.ndarray) -> list:
            return [None if not math.isfinite(v) else round(float(v), 6) for v in values]

        frames = [{"time": float(t)} | {name: {"position": clean(p[k]), "rotation": clean(q[k])}
                                        for k, name in enumerate(TRACKER_NAMES)}
                  for t, p, q in zip(time, positions, quaternions)]
        path.write_text(json.dumps({"frames": frames}))
    else:
        raise TrackingError(str(path), f"unsupported tracking format {suffix!r} (use .csv, .json or .npz)")


# --- Checking and 60 fps --------------------------------------------------------------


def tracker_validity(positions: np.ndarray, quaternions: np.ndarray) -> np.ndarray:
    """(T, 3) bool: the sample has finite numbers and a quaternion that is not zero."""
    finite = np.isfinite(positions).all(-1) & np.isfinite(quaternions).all(-1)
    norms = np.linalg.norm(np.where(np.isfinite(quaternions), quaternions, 0.0), axis=-1)
    return finite & (norms > MIN_QUATERNION_NORM)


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
    time, positions, quats = raw.time.astype(np.float64), raw.positions.astype(np.float64), raw.quaternions.astype(np.float64)
    notes: list[str] = []
    if not np.isfinite(time).all():
        bad = int(np.argmin(np.isfinite(time)))
        raise TrackingError(src, f"frame {bad}: the time stamp is not a number")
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

    pos, rot = to_model_world(torch.from_numpy(positions), torch.from_numpy(quats), convention)
    if calibration is not None:
        pos, rot = calibration.apply(pos, rot)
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
    """read_tracking + prepare_tracking; ``tpose_frame`` (a 60 fps frame index) calibrates
    the orientations from a T-pose there, after any ``calibration`` file's fix."""
    tracking = prepare_tracking(read_tracking(path), convention, fill_gaps, calibration)
    if tpose_frame is not None:
        if not 0 <= tpose_frame < tracking.num_frames:
            raise TrackingError(str(path), f"--tpose-frame {tpose_frame} is outside the {tracking.num_frames} frames")
        try:
            fix = tpose_calibration(tracking.positions[tpose_frame], tracking.rotations[tpose_frame])
        except TrackingError as err:
            raise TrackingError(str(path), f"frame {tpose_frame}: {err.fault}") from None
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
