"""Tracking files: the three formats that hold a take's numbers (CSV, JSON, ``.npz``), read and written.

A take is, per frame, a time stamp (seconds) and the position (metres) and orientation
(unit quaternion ``x, y, z, w``) of the three trackers ``TRACKER_NAMES``: head, left
hand, right hand.

* CSV: a header row, then one row per frame with the columns :func:`csv_columns`
  (``time, head_px, head_py, head_pz, head_qx, head_qy, head_qz, head_qw, left_hand_px,
  ...``) in any order; extra columns are ignored, rows starting with ``#`` skipped, an
  empty cell or ``nan`` is a lost sample;
* JSON: ``{"frames": [{"time": t, "head": {"position": [x, y, z], "rotation": [x, y, z, w]},
  "left_hand": {...}, "right_hand": {...}}, ...]}`` (``null`` for a lost value);
* ``.npz``: ``time`` (T,), ``positions`` (T, 3, 3), ``quaternions`` (T, 3, 4), trackers in
  the order head, left hand, right hand (numeric arrays only).

Reading gives the numbers as written (:class:`RawTracking`); ``tracking_io`` checks them.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..geometry import TRACKER_NAMES
from .device import NUM_TRACKERS, TrackingError
from .outputs import numeric, open_npz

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
    """Row by row into float arrays (no list of the file's rows: a 10-hour file stays ~180 B a frame)."""
    blocks = list(iter_csv_blocks(path))
    table = np.concatenate(blocks) if blocks else np.empty((0, len(csv_columns())))
    return _from_table(table, str(path))


def iter_csv_blocks(path: str | Path, rows: int | None = None):
    """The CSV's frames as (n, 22) float blocks in ``csv_columns`` order, ``rows`` at most each
    (default ``CSV_BLOCK_ROWS``): reading a take this way holds one block, whatever its length.
    Faults as :func:`read_tracking` (one ``TrackingError`` line naming the line and column)."""
    path = Path(path)
    rows = rows or CSV_BLOCK_ROWS
    wanted = csv_columns()
    block, filled, index, header = None, 0, None, None
    with open(path, newline="", encoding="utf-8", errors="replace") as f:
        for line, row in enumerate(csv.reader(f), start=1):
            if not row or not any(c.strip() for c in row) or row[0].lstrip().startswith("#"):
                continue
            if header is None:
                header = [h.strip() for h in row]
                missing = [c for c in wanted if c not in header]
                if missing:
                    shown = ", ".join(missing[:6]) + (f" and {len(missing) - 6} more" if len(missing) > 6 else "")
                    raise TrackingError(str(path), f"missing column(s) {shown} (the header needs: time, "
                                        "<tracker>_px/py/pz/qx/qy/qz/qw for head, left_hand, right_hand)")
                index = [header.index(c) for c in wanted]
                continue
            if len(row) < len(header):
                raise TrackingError(str(path), f"line {line} has {len(row)} fields, the header {len(header)}")
            if block is None:
                block, filled = np.empty((rows, len(wanted))), 0
            try:
                block[filled] = [float(row[i]) if row[i].strip() else math.nan for i in index]
            except ValueError:
                bad = next(i for i in index if row[i].strip() and not _is_number(row[i]))
                raise TrackingError(str(path), f"line {line}, column {header[bad]}: {row[bad].strip()!r} is not a number") \
                    from None
            filled += 1
            if filled == rows:
                yield block
                block = None
    if header is None:
        raise TrackingError(str(path), "empty file")
    if block is not None and filled:
        yield block[:filled]


def split_table(table: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(n, 22) columns in ``csv_columns`` order -> time (n,), positions (n, 3, 3), quaternions (n, 3, 4)."""
    per_tracker = table[:, 1:].reshape(-1, NUM_TRACKERS, 7)  # (n, 3, px py pz qx qy qz qw)
    return table[:, 0], per_tracker[..., :3], per_tracker[..., 3:]


#: Rows per block of the CSV reader.
CSV_BLOCK_ROWS = 65536


def _is_number(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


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
    with open_npz(path) as z:
        missing = [k for k in ("time", "positions", "quaternions") if k not in z.files]
        if missing:
            raise TrackingError(str(path), f"missing array(s) {missing} (needs time, positions, quaternions)")
        time, pos, quat = (numeric(z, k, path) for k in ("time", "positions", "quaternions"))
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
