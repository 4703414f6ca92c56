"""A tracking CSV read as a stream: ``reconstruct``'s input memory does not grow with the take.

:class:`StreamedTracking` is what ``reconstruct.reconstruct_chunks`` reads a take through
(``frames(lo, hi)``, ``num_frames``), as it reads an in-memory ``tracking_io.Tracking``,
and gives the same numbers; it holds a few blocks of frames, never the take:

1. a first pass over the file checks every frame as ``tracking_io.prepare_tracking``
   does (stamps finite and increasing, numbers in range, lost samples, the rate) and
   keeps what the second pass needs: the frame count, each tracker's first valid
   sample, a thinned sample of frames for the ``plausibility`` checks (and the median
   frame interval, on more than ``SAMPLE_LIMIT`` frames taken from that sample);
2. the second pass prepares block after block: a lost sample held (the last valid one
   carried across blocks), quaternions renormalised, the model's world, calibration,
   and a take not at 60 fps resampled onto the same grid with the frame before each
   block carried in (so every 60 fps frame is interpolated between the frames that
   bracket it in the whole take). ``--tpose-frame`` reads the file up to that frame
   once more, first.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Iterator

import numpy as np
import torch

from ..geometry import TRACKER_NAMES, slerp_matrix
from .device import Calibration, Convention, TrackingError, to_model_world, tpose_calibration
from .plausibility import QuatOrder, check_orientation, check_scale, check_unit_name, to_xyzw
from .tracking_files import iter_csv_blocks, split_table
from .tracking_io import (MIN_SOURCE_FPS, QUATERNION_TOLERANCE, RATE_TOLERANCE, TARGET_FPS, check_plausible,
                          hold_last_valid, tracker_validity)

#: Frames per block of the file read in each pass (and of the frames kept behind a request).
STREAM_BLOCK_FRAMES = 4096
#: The thinned sample of frames the first pass keeps: between this and twice this many.
SAMPLE_LIMIT = 2048

Blocks = Callable[[], Iterator[tuple[np.ndarray, np.ndarray, np.ndarray]]]


def csv_blocks(path: str | Path, unit: str | None = None, quat_order: QuatOrder | str = QuatOrder.xyzw,
               rows: int = STREAM_BLOCK_FRAMES) -> Blocks:
    """A re-readable stream of (time, positions in metres, quaternions x y z w) blocks of a CSV."""
    scale, order = check_unit_name(unit), QuatOrder(quat_order)

    def blocks():
        for table in iter_csv_blocks(path, rows):
            time, pos, quat = split_table(table)
            yield time.copy(), pos * scale, to_xyzw(quat, order).copy()

    return blocks


class _Thinned:
    """Every ``stride``-th row of a stream, the stride doubling to keep at most 2 x ``SAMPLE_LIMIT``
    (the rows are copied out of their blocks: a kept row must not keep its whole block alive)."""

    def __init__(self) -> None:
        self.stride, self.rows, self.items = 1, np.empty(0, np.int64), None

    def add(self, first: int, values: np.ndarray) -> None:
        index = np.arange(first, first + len(values))
        keep = index % self.stride == 0
        kept = values[keep]  # a copy
        self.rows = np.concatenate([self.rows, index[keep]])
        self.items = kept if self.items is None else np.concatenate([self.items, kept])
        while len(self.rows) > 2 * SAMPLE_LIMIT:
            self.stride *= 2
            keep = self.rows % self.stride == 0
            self.rows, self.items = self.rows[keep], self.items[keep]


class StreamedTracking:
    """A checked take at 60 fps read from ``blocks`` in passes (module doc); faults as ``prepare_tracking``'s."""

    def __init__(self, blocks: Blocks, source: str, convention: Convention | str = Convention.amass,
                 fill_gaps: bool = False, calibration: Calibration | None = None, tpose_frame: int | None = None,
                 fps: float = TARGET_FPS, quat_order: QuatOrder | str = QuatOrder.xyzw, unit: str | None = None):
        self.blocks, self.source, self.fps = blocks, source, fps
        self.convention, self.calibration, self.fill_gaps = Convention(convention), calibration, fill_gaps
        self.notes: list[str] = []
        self.tpose: Calibration | None = None
        self._scan()
        self._buffer_start, self._buffer = 0, None
        self._stream: Iterator | None = None
        if tpose_frame is not None:
            self._calibrate_from(tpose_frame)
        self._check_body(QuatOrder(quat_order), unit)

    # --- pass 1 -------------------------------------------------------------------------

    def _scan(self) -> None:
        src, frames, last_time = self.source, 0, None
        lost = np.zeros(len(TRACKER_NAMES), np.int64)
        first_lost = [None] * len(TRACKER_NAMES)
        self.first_valid: list[tuple[np.ndarray, np.ndarray] | None] = [None] * len(TRACKER_NAMES)
        off_count, off_max, uniform = 0, 0.0, True
        steps, positions, quats = _Thinned(), _Thinned(), _Thinned()
        for time, pos, quat in self.blocks():
            if not np.isfinite(time).all():
                raise TrackingError(src, f"frame {frames + int(np.argmin(np.isfinite(time)))}: the time stamp is not a number")
            check_plausible(time, pos, quat, src, first_frame=frames)
            joined = time if last_time is None else np.concatenate([[last_time], time])
            step = np.diff(joined)
            if (step <= 0).any():
                i = int(np.argmax(step <= 0)) + 1
                how = "goes backwards" if step[i - 1] < 0 else "repeats"
                at = frames + i - (0 if last_time is None else 1)
                raise TrackingError(src, f"time {how} at frame {at} ({joined[i]:.4f} s after {joined[i - 1]:.4f} s)")
            uniform &= bool((np.abs(step * self.fps - 1) <= RATE_TOLERANCE).all())
            steps.add(frames, step)
            valid = tracker_validity(pos, quat)
            for k in range(len(TRACKER_NAMES)):
                bad = ~valid[:, k]
                if bad.any() and first_lost[k] is None:
                    i = int(np.argmax(bad))
                    first_lost[k] = (frames + i, float(time[i]))
                lost[k] += int(bad.sum())
                if self.first_valid[k] is None and valid[:, k].any():
                    i = int(np.argmax(valid[:, k]))
                    self.first_valid[k] = (pos[i, k].copy(), quat[i, k].copy())
            norms = np.where(valid, np.linalg.norm(np.nan_to_num(quat), axis=-1), 1.0)  # lost samples: not counted
            off = np.abs(norms - 1.0)
            off_count += int((off > QUATERNION_TOLERANCE).sum())
            off_max = max(off_max, float(off.max()))
            positions.add(frames, pos)
            quats.add(frames, quat)
            if frames == 0:
                self.t0 = float(time[0])
            frames += len(time)
            last_time = float(time[-1])
        if frames == 0:
            raise TrackingError(src, "no frames")
        for k, name in enumerate(TRACKER_NAMES):
            if lost[k] == frames:
                raise TrackingError(src, f"{name} has no valid sample")
            if lost[k]:
                if not self.fill_gaps:
                    first, at = first_lost[k]
                    raise TrackingError(src, f"{name} is lost in {int(lost[k])} frame(s) (NaN or a zero quaternion; "
                                        f"first at frame {first}, t = {at:.3f} s); pass --fill-gaps to "
                                        "hold its last valid pose")
                self.notes.append(f"{name}: held the last valid pose over {int(lost[k])} lost frame(s)")
        if off_max > QUATERNION_TOLERANCE:
            self.notes.append(f"renormalised {off_count} quaternion(s) that were off unit length by up to {off_max:.3g}")
        self.t_last = last_time
        self.resampled = not uniform and frames >= 2
        self.num_frames = frames
        if self.resampled:
            ordered = np.sort(steps.items)
            rate = 1.0 / float(ordered[(len(ordered) - 1) // 2])  # the lower median, as torch's
            if rate < MIN_SOURCE_FPS:
                raise TrackingError(src, f"frames come at {rate:.3g} fps; at least {MIN_SOURCE_FPS:g} fps is needed "
                                    f"to resample to {self.fps:g} fps")
            self.num_frames = int(math.floor((self.t_last - self.t0) * self.fps + 1e-6)) + 1
            self.notes.append(f"resampled from {rate:.4g} fps to {self.fps:g} fps ({frames} -> {self.num_frames} frames)")
        self.sample_positions = positions.items  # (S, 3, 3)
        self.sample_quaternions = quats.items  # (S, 3, 4)

    # --- pass 2 -------------------------------------------------------------------------

    def _world(self, pos: np.ndarray, quat: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """Held, renormalised (n, 3, 3), (n, 3, 4) -> the model's world, calibrated (n, 3, 3), (n, 3, 3, 3)."""
        p, r = to_model_world(torch.from_numpy(pos), torch.from_numpy(quat), self.convention)
        if self.calibration is not None:
            p, r = self.calibration.apply(p, r)
        if self.tpose is not None:
            p, r = self.tpose.apply(p, r)
        return p, r

    def _prepared(self) -> Iterator[tuple[torch.Tensor, torch.Tensor, torch.Tensor]]:
        """The take's 60 fps frames in order, as (time, positions, rotations) blocks."""
        carry_pos = np.stack([v[0] for v in self.first_valid])  # (3, 3): held before any valid sample
        carry_quat = np.stack([v[1] for v in self.first_valid])  # (3, 4)
        previous = None  # the last source frame of the block before, in the model's world
        emitted = 0
        for time, pos, quat in self.blocks():
            valid = tracker_validity(pos, quat)
            if not valid.all():
                all_valid = np.concatenate([np.ones((1, len(TRACKER_NAMES)), bool), valid])
                pos = hold_last_valid(np.concatenate([carry_pos[None], pos]), all_valid)[1:]
                quat = hold_last_valid(np.concatenate([carry_quat[None], quat]), all_valid)[1:]
            carry_pos, carry_quat = pos[-1].copy(), quat[-1].copy()
            quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
            p, r = self._world(pos, quat)
            t = torch.from_numpy(time)
            if not self.resampled:
                yield t, p, r
                continue
            if previous is not None:
                t, p, r = (torch.cat([a[None], b]) for a, b in zip(previous, (t, p, r)))
            previous = (t[-1], p[-1], r[-1])
            grid = self._grid(emitted, float(t[-1]), last=float(t[-1]) >= self.t_last)
            if len(grid) == 0:
                continue
            emitted += len(grid)
            yield _interpolate(t, p, r, grid)

    def _grid(self, emitted: int, end: float, last: bool) -> torch.Tensor:
        """The grid's stamps from index ``emitted`` on that come before ``end`` (all the rest if ``last``).

        The earlier ones were emitted with the block before, whose last frame opens this
        one: each stamp is interpolated between the two frames around it in the whole take."""
        stop = self.num_frames
        if not last:
            stop = min(stop, max(emitted, int(math.ceil((end - self.t0) * self.fps))))
            while stop > emitted and self.t0 + (stop - 1) / self.fps >= end:  # as the whole-take grid rounds
                stop -= 1
            while stop < self.num_frames and self.t0 + stop / self.fps < end:
                stop += 1
        return self.t0 + torch.arange(emitted, stop, dtype=torch.float64) / self.fps

    def _calibrate_from(self, frame: int) -> None:
        if not 0 <= frame < self.num_frames:
            raise TrackingError(self.source, f"--tpose-frame {frame} is outside the {self.num_frames} frames")
        _, p, r = self.frames(frame, frame + 1)
        try:
            self.tpose = tpose_calibration(p[0], r[0])
        except TrackingError as err:
            raise TrackingError(self.source, f"frame {frame}: {err.fault}") from None
        self._stream, self._buffer = None, None  # the frames read so far had no T-pose fix
        self.notes.append(f"calibrated the orientations from the T-pose at frame {frame}")

    def _check_body(self, order: QuatOrder, unit: str | None) -> None:
        pos, quat = self.sample_positions, self.sample_quaternions
        good = tracker_validity(pos, quat).all(-1)
        if not good.any():
            return
        quat = quat[good] / np.linalg.norm(quat[good], axis=-1, keepdims=True)
        p, r = self._world(np.ascontiguousarray(pos[good]), np.ascontiguousarray(quat))
        check_orientation(pos[good], quat, r[:, 0], self.source, self.convention, order, self.calibration)
        check_scale(p, self.source, unit)

    # --- what reconstruct reads ---------------------------------------------------------

    def frames(self, lo: int, hi: int) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """60 fps frames lo .. hi - 1: time (n,), positions (n, 3, 3), rotations (n, 3, 3, 3)."""
        hi = min(hi, self.num_frames)
        if self._buffer is None or lo < self._buffer_start:
            self._stream, self._buffer_start = self._prepared(), 0
            self._buffer = [torch.empty(0, dtype=torch.float64), torch.empty(0, 3, 3, dtype=torch.float64),
                            torch.empty(0, 3, 3, 3, dtype=torch.float64)]
        while self._buffer_start + len(self._buffer[0]) < hi:
            block = next(self._stream)
            self._buffer = [torch.cat([a, b]) for a, b in zip(self._buffer, block)]
        behind = max(0, lo - STREAM_BLOCK_FRAMES - self._buffer_start)  # keep a block behind: windows overlap
        if behind:
            self._buffer = [a[behind:] for a in self._buffer]
            self._buffer_start += behind
        a, b = lo - self._buffer_start, hi - self._buffer_start
        return tuple(x[a:b] for x in self._buffer)  # type: ignore[return-value]


def _interpolate(time: torch.Tensor, positions: torch.Tensor, rotations: torch.Tensor, grid: torch.Tensor):
    """``tracking_io.resample_tracking``'s interpolation at ``grid`` from the frames that bracket it."""
    frames = time.shape[0]
    lower = (torch.searchsorted(time, grid, right=True) - 1).clamp(0, frames - 2)
    w = ((grid - time[lower]) / (time[lower + 1] - time[lower])).clamp(0, 1)
    pos = positions[lower] + w[:, None, None] * (positions[lower + 1] - positions[lower])
    rot = slerp_matrix(rotations[lower], rotations[lower + 1], w[:, None].expand(-1, rotations.shape[1]))
    return grid, pos, rot
