"""``stream --input FILE``: a tracking file replayed frame by frame, as a live device feeds it.

Nothing is repaired in advance: each frame goes to ``online.StreamingReconstructor.push``
with its time stamp, as it is. So a lost sample (NaN, a zero quaternion, a tracker that
drops out) is held by the stream; a repeated (or earlier) time stamp gives the previous
pose without a model run; a gap in the stamps is not filled in (that would run the model
once per missing frame and stall): the next frame is used at once, with zero velocities.
Every push makes at most one model run, so the latency bound holds across gaps; the
report says what was held, repeated and skipped, and the latency after the gaps.

The numbers are checked first (``tracking_io.check_plausible``: finite stamps, positions
in metres, rotations); a file that fails stops before the stream starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..geometry import TRACKER_NAMES
from ..inference import NoiseMode
from .device import Convention, TrackingError, load_calibration
from .online import StreamingReconstructor
from .progress import Progress
from .tracking_io import TARGET_FPS, check_plausible, read_tracking


@dataclass
class HeldSpan:
    """A run of frames in which ``tracker`` was held (its last valid pose used)."""

    tracker: str
    first_frame: int
    frames: int
    start_s: float


@dataclass
class Gap:
    """``missing`` frames absent from the stamps before ``frame`` (at ``time_s``)."""

    frame: int
    time_s: float
    missing: int


@dataclass
class FileStreamReport:
    """What a replay did: frames pushed, model runs, what was held, repeated and skipped, latency (ms)."""

    source: str
    method: str
    frames: int
    model_runs: int
    max_runs_per_push: int
    repeated: list[int] = field(default_factory=list)  # frames whose stamp did not advance
    gaps: list[Gap] = field(default_factory=list)
    held: list[HeldSpan] = field(default_factory=list)
    p50_ms: float = 0.0
    p99_ms: float = 0.0
    max_ms: float = 0.0
    after_gap_max_ms: float | None = None  # the slowest push that followed a gap

    def to_markdown(self) -> str:
        lines = [f"{self.source}: {self.frames} frames streamed by {self.method}, {self.model_runs} model runs "
                 f"(at most {self.max_runs_per_push} per frame)"]
        lines.append(f"latency per frame: p50 {self.p50_ms:.1f} ms, p99 {self.p99_ms:.1f} ms, max {self.max_ms:.1f} ms"
                     + ("" if self.after_gap_max_ms is None else
                        f"; after a gap at most {self.after_gap_max_ms:.1f} ms"))
        if self.repeated:
            lines.append(f"repeated time stamps: {len(self.repeated)} frame(s) (first at frame {self.repeated[0]}) "
                         "gave the previous pose")
        for gap in self.gaps:
            lines.append(f"gap: {gap.missing} frame(s) missing before frame {gap.frame} (t = {gap.time_s:.3f} s); "
                         "streamed on at once, zero velocity")
        for span in self.held:
            lines.append(f"held {span.tracker}: {span.frames} frame(s) from frame {span.first_frame} "
                         f"(t = {span.start_s:.3f} s), its last valid pose")
        if not (self.repeated or self.gaps or self.held):
            lines.append("nothing held, repeated or missing")
        return "\n".join(lines)


def _held_spans(held: np.ndarray, time: np.ndarray) -> list[HeldSpan]:
    """(T, 3) bool -> the runs of each tracker's held frames."""
    spans = []
    for k, name in enumerate(TRACKER_NAMES):
        edges = np.diff(np.concatenate([[0], held[:, k].astype(np.int8), [0]]))
        for first, end in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)):
            spans.append(HeldSpan(name, int(first), int(end - first), float(time[first])))
    return sorted(spans, key=lambda s: s.first_frame)


def stream_file(module, path: str | Path, method: str | None = None, noise: NoiseMode = NoiseMode.fixed,
                convention: Convention | str = Convention.amass, calibration: str | Path | None = None,
                progress: bool = False, backend: str = "eager", arm_ik: bool = False) -> FileStreamReport:
    """Replay ``path`` through a :class:`online.StreamingReconstructor` (module doc)."""
    raw = read_tracking(path)
    if raw.num_frames == 0:
        raise TrackingError(raw.source, "no frames")
    if not np.isfinite(raw.time).all():
        bad = int(np.argmin(np.isfinite(raw.time)))
        raise TrackingError(raw.source, f"frame {bad}: the time stamp is not a number")
    check_plausible(raw.time, raw.positions, raw.quaternions, raw.source)
    fix = load_calibration(calibration) if calibration else None
    streamer = StreamingReconstructor(module, method, noise, Convention(convention), fix, fps=TARGET_FPS, backend=backend,
                                      arm_ik=arm_ik)
    calls = {"n": 0}
    predictor = streamer.predictor

    def counted(window):
        calls["n"] += 1
        return predictor(window)

    streamer.predictor = counted
    seconds, held, repeated, gaps, after_gap, most = [], np.zeros((raw.num_frames, 3), bool), [], [], [], 0
    bar = Progress(raw.num_frames, "stream", "frame", enabled=progress)
    for i in range(raw.num_frames):
        bar.update()
        before = calls["n"]
        pose = streamer.push(raw.positions[i], raw.quaternions[i], time=float(raw.time[i]))
        most = max(most, calls["n"] - before)
        seconds.append(pose.seconds)
        held[i] = pose.held.numpy()  # a repeated stamp shows the previous pose, and so what it held
        if pose.repeated:
            repeated.append(i)
            continue
        if pose.gap_frames:
            gaps.append(Gap(i, float(raw.time[i]), pose.gap_frames))
            after_gap.append(pose.seconds)
    bar.close()
    ms = np.asarray(seconds) * 1000.0
    return FileStreamReport(source=raw.source, method=streamer.method, frames=raw.num_frames, model_runs=calls["n"],
                            max_runs_per_push=most, repeated=repeated, gaps=gaps, held=_held_spans(held, raw.time),
                            p50_ms=float(np.percentile(ms, 50)), p99_ms=float(np.percentile(ms, 99)),
                            max_ms=float(ms.max()),
                            after_gap_max_ms=max(after_gap) * 1000.0 if after_gap else None)

