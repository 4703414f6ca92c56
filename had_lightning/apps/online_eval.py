"""The online reconstructor measured: latency per frame, accuracy against the offline protocol,
and a simulated loss of one hand. ``python -m had_lightning stream`` runs :func:`online_report`.

Accuracy uses :func:`online.online_predictions`, the same poses ``push`` gives (tested),
computed in batches; the offline numbers are the protocol's ``evaluate`` on the same takes.
Stream frame f is the protocol's feature row f - 1 (the protocol drops the first frame).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
import torch

from ..data.integrity import load_cached
from ..evaluation import EvalResult, evaluate, head_aligned_positions, render_table
from ..geometry import HANDS, TRACKER_NAMES, TRACKERS, Joint, matrix_to_quaternion, rot6d_to_matrix
from ..inference import NoiseMode, Predictor, default_method, predictor
from ..metrics import protocol_metrics
from .device import NUM_TRACKERS
from .progress import Progress
from .online import StreamingReconstructor, online_predictions, stream_sparse
from .tracking_io import trackers_from_motion


# --- Latency ---------------------------------------------------------------------------------


@dataclass
class LatencyStats:
    """Milliseconds per pushed frame over ``frames`` pushes (after ``warmup``), on ``threads`` threads.

    Wall-clock times, and the process's CPU time per push (``cpu_*``): on one thread the two
    agree on an idle machine, and the CPU time stays right when other jobs share the cores.
    """

    p50_ms: float
    p99_ms: float
    mean_ms: float
    max_ms: float
    cpu_p50_ms: float
    cpu_p99_ms: float
    frames: int
    threads: int


def measure_latency(streamer: StreamingReconstructor, positions: torch.Tensor, quaternions: torch.Tensor,
                    frames: int = 600, warmup: int = 20, threads: int = 1) -> LatencyStats:
    """Push ``warmup + frames`` frames of (T, 3, 3), (T, 3, 4) (cycled) and time each push."""
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        streamer.reset()
        wall, cpu = [], []
        for i in range(warmup + frames):
            k = i % positions.shape[0]
            start = time.process_time()
            pose = streamer.push(positions[k], quaternions[k])
            if i >= warmup:
                wall.append(pose.seconds * 1000.0)
                cpu.append((time.process_time() - start) * 1000.0)
    finally:
        torch.set_num_threads(previous)
    t, c = np.asarray(wall), np.asarray(cpu)
    return LatencyStats(p50_ms=float(np.percentile(t, 50)), p99_ms=float(np.percentile(t, 99)), mean_ms=float(t.mean()),
                        max_ms=float(t.max()), cpu_p50_ms=float(np.percentile(c, 50)),
                        cpu_p99_ms=float(np.percentile(c, 99)), frames=frames, threads=threads)


# --- Accuracy on a split -------------------------------------------------------------------


@dataclass
class Take:
    """A test take for the measurements: trackers of all T frames, truth of frames 1.. (as the protocol)."""

    name: str
    positions: torch.Tensor  # (T, 3, 3) trackers
    rotations: torch.Tensor  # (T, 3, 3, 3)
    features: object  # data.features.SequenceFeatures of frames 1..
    offsets: torch.Tensor  # (22, 3) the skeleton truth and prediction are measured on


def split_takes(cache, split: str = "test") -> list[Take]:
    """Every take of a ``data.dataset.MotionCache`` split, through the cache's skeleton policy."""

    takes = []
    for entry in cache.takes(split):
        z = load_cached(cache.root, entry, ("local_rot6d", "root_translation"))  # checked: one line if corrupt
        rot = rot6d_to_matrix(torch.from_numpy(z["local_rot6d"]).double())
        trans = torch.from_numpy(z["root_translation"]).double()
        offsets = cache.skeleton_for(entry["take"]).double()
        tracking, _, _ = trackers_from_motion(rot, trans, offsets)
        takes.append(Take(entry["take"], tracking.positions, tracking.rotations, cache.features(entry), offsets))
    return takes


def _metrics(rot6d: torch.Tensor, features, offsets: torch.Tensor) -> dict[str, float]:
    gt = features.positions.double()
    pred6d = rot6d.double().unflatten(-1, (22, 6))
    pred = head_aligned_positions(pred6d, offsets, gt[:, Joint.head])
    return protocol_metrics(pred, gt, pred6d, features.rot6d.double().unflatten(-1, (22, 6)))


def _mean(rows: list[dict[str, float]]) -> dict[str, float]:
    return {k: math.fsum(r[k] for r in rows) / len(rows) for k in rows[0]}


@dataclass
class LossResult:
    """Errors (cm) over a simulated loss of one tracker and the second after it, against the
    intact stream on the same frames; means over the takes long enough to hold it."""

    tracker: str
    seconds: float
    takes: int
    during: dict[str, float]  # mpjpe, hand_pe, lost_joint_pe with the loss
    intact: dict[str, float]  # the same frames, nothing lost
    after: dict[str, float]  # the second after the tracker is back
    intact_after: dict[str, float]


def _loss_errors(rot6d: torch.Tensor, features, offsets: torch.Tensor, frames: torch.Tensor, joint: int) -> dict[str, float]:
    gt = features.positions.double()[frames]
    pred = head_aligned_positions(rot6d.double().unflatten(-1, (22, 6)), offsets, gt[:, Joint.head])
    dist = (pred - gt).norm(dim=-1) * 100.0  # (F, 22) cm
    return {"mpjpe": float(dist.mean()), "hand_pe": float(dist[:, list(HANDS)].mean()),
            "lost_joint_pe": float(dist[:, joint].mean())}


def hand_loss(predictor: Predictor, takes: list[Take], window: int, tracker: int = 1,
              seconds: float = 1.0, fps: float = 60.0, batch_size: int = 64) -> LossResult:
    """Lose ``tracker`` (default the left hand) for ``seconds`` in the middle of each take (NaN
    in, held by the stream) and measure the error then and in the second after. Takes shorter
    than :func:`shortest_loss_take` are left out."""
    span = int(round(seconds * fps))
    joint = TRACKERS[tracker]
    shortest = shortest_loss_take(span, window)
    rows_during, rows_intact, rows_after, rows_intact_after, used = [], [], [], [], 0
    for take in takes:
        frames = take.positions.shape[0]
        if frames < shortest:
            continue
        start = frames // 2
        valid = torch.ones(frames, NUM_TRACKERS, dtype=torch.bool)
        valid[start : start + span, tracker] = False
        lost_rows = stream_sparse(take.positions, take.rotations, valid)
        intact_rows = stream_sparse(take.positions, take.rotations)
        during, after = torch.arange(start, start + span), torch.arange(start + span, start + 2 * span)
        both = torch.cat([during, after])
        lost = online_predictions(predictor, lost_rows, window, batch_size, both)
        intact = online_predictions(predictor, intact_rows, window, batch_size, both)
        # Stream frame f is feature row f - 1 (features start at the second frame).
        rows_during.append(_loss_errors(lost[:span], take.features, take.offsets, during - 1, joint))
        rows_intact.append(_loss_errors(intact[:span], take.features, take.offsets, during - 1, joint))
        rows_after.append(_loss_errors(lost[span:], take.features, take.offsets, after - 1, joint))
        rows_intact_after.append(_loss_errors(intact[span:], take.features, take.offsets, after - 1, joint))
        used += 1
    if not used:
        raise ValueError(f"no take is long enough ({shortest} frames) to simulate a {seconds:g} s loss")
    return LossResult(tracker=TRACKER_NAMES[tracker], seconds=seconds, takes=used, during=_mean(rows_during),
                      intact=_mean(rows_intact), after=_mean(rows_after), intact_after=_mean(rows_intact_after))


def shortest_loss_take(span: int, window: int) -> int:
    """The fewest frames F of a take that holds a full window before its middle frame F // 2
    and, from there, ``span`` frames lost and ``span`` frames after (what :func:`hand_loss`
    measures): F // 2 >= window and F - F // 2 >= 2 * span."""
    return max(2 * window, 4 * span - 1)


@dataclass
class OnlineReport:
    """Offline (protocol) against online metrics on a split, the loss test and the latency."""

    method: str
    noise: str
    window: int
    takes: int
    offline: dict[str, float]
    online: dict[str, float]
    loss: LossResult | None = None
    latency: LatencyStats | None = None
    notes: list[str] = field(default_factory=list)

    def to_markdown(self) -> str:
        lines = [f"{self.method}, window {self.window}, {self.takes} takes, noise {self.noise}", ""]
        rows = [EvalResult(f"{self.method} offline (protocol)", {}, self.offline),
                EvalResult(f"{self.method} online (causal)", {}, self.online)]
        lines.append(render_table(rows))
        if self.loss is not None:
            l = self.loss
            lines += ["", f"{l.tracker} lost for {l.seconds:g} s mid-take ({l.takes} takes), cm:", "",
                      "| frames | MPJPE | Hand PE | lost joint PE |", "|---|---:|---:|---:|"]
            for label, values in (("during the loss", l.during), ("same frames, intact", l.intact),
                                  ("1 s after it is back", l.after), ("same frames, intact ", l.intact_after)):
                lines.append(f"| {label.strip()} | {values['mpjpe']:.2f} | {values['hand_pe']:.2f} | {values['lost_joint_pe']:.2f} |")
        if self.latency is not None:
            s = self.latency
            lines += ["", f"latency per new frame, {s.threads} thread(s), {s.frames} frames: p50 {s.p50_ms:.1f} ms, "
                      f"p99 {s.p99_ms:.1f} ms (mean {s.mean_ms:.1f}, max {s.max_ms:.1f}); CPU time per frame "
                      f"p50 {s.cpu_p50_ms:.1f} ms, p99 {s.cpu_p99_ms:.1f} ms"]
        return "\n".join(lines + self.notes)


def online_report(module, cache, split: str = "test", method: str | None = None, noise: NoiseMode = NoiseMode.fixed,
                  latency_frames: int = 600, threads: int = 1, max_takes: int = 0, batch_size: int = 64,
                  loss_seconds: float = 1.0, progress: bool = False, backend: str = "eager") -> OnlineReport:
    """Everything ``python -m had_lightning stream`` measures (see :class:`OnlineReport`);
    ``progress``: a bar of the takes streamed on stderr. ``backend`` runs the latency
    stream's networks (``inference.Backend``); the accuracy is PyTorch's (the backends agree to ~1e-6)."""

    method = method or default_method(module)
    window = int(module.cfg.data.window)
    takes = split_takes(cache, split)
    if max_takes:
        takes = takes[:max_takes]
    if not takes:
        raise ValueError(f"{cache.root} has no {split!r} takes")
    module.eval()
    offline = evaluate(predictor(module, method), [t.features for t in takes], cache.offsets.double(), window=window,
                       batch_size=batch_size, method=method).mean
    online = predictor(module, method, noise=noise)
    per_take = []
    bar = Progress(len(takes), "stream", "take", enabled=progress)
    for take in takes:
        bar.update()
        rows = stream_sparse(take.positions, take.rotations)
        rot6d = online_predictions(online, rows, window, batch_size)[1:]  # stream frames 1.. = feature rows
        per_take.append(_metrics(rot6d, take.features, take.offsets))
    bar.close()
    report = OnlineReport(method=method, noise=NoiseMode(noise).value, window=window, takes=len(takes), offline=offline,
                          online=_mean(per_take))
    try:
        report.loss = hand_loss(online, takes, window, seconds=loss_seconds, batch_size=batch_size)
    except ValueError as err:
        report.notes.append(f"\nno loss test: {err}")
    if latency_frames:
        streamer = StreamingReconstructor(module, method, noise, backend=backend)
        report.notes.append(f"\nlatency backend: {streamer.backend.value}")
        take = takes[0]
        report.latency = measure_latency(streamer, take.positions, matrix_to_quaternion(take.rotations),
                                         frames=latency_frames, threads=threads)
    return report
