"""The protocol's evaluation loop: windows, prediction, FK, head alignment, metrics.

protocol.md, "Evaluation", step by step:

1. each test sequence is cut into consecutive non-overlapping windows of N frames; the
   last window is shifted back to end on the last frame and only its new frames are
   kept; a sequence shorter than N is padded at the front by repeating its first
   input frame and the padding is cut from the output (:func:`make_windows`, the
   bookkeeping of AGRoL's ``non_overlapping_test``);
2. the predictor maps the (B, N, 54) sparse windows to (B, N, 132) 6D local rotations;
   windows of many sequences share a batch (:func:`predict_sequences`);
3. FK of the prediction with zero root translation, then the whole body is moved so
   that its head lands exactly on the ground-truth head (:func:`head_aligned_positions`);
4. ``protocol_metrics`` per sequence, then the plain mean over sequences.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Iterable, Sequence

import torch

from ..data.features import trackers_from_sparse
from ..geometry.arm_ik import ARM_JOINTS, solve_arms
from ..geometry.kinematics import forward_kinematics
from ..geometry.rotations import axis_angle_to_matrix, matrix_to_rot6d, rot6d_to_matrix
from ..geometry.skeleton import MOTION_DIM, NUM_JOINTS, ROT6D_DIM, SPARSE_DIM, Joint
from ..metrics.arm_chain import arm_chain_errors
from ..metrics.functional import (
    DEFAULT_FPS,
    METRIC_INFO,
    METRIC_KEYS,
    TABLE1_KEYS,
    Rot6dConversion,
    protocol_metrics,
    rot6d_to_axis_angle_reference,
)

#: (B, N, 54) sparse windows -> (B, N, 132) real (de-normalised) protocol 6D.
Predictor = Callable[[torch.Tensor], torch.Tensor]

DEFAULT_WINDOW = 196  # the protocol's N
DEFAULT_BATCH_SIZE = 256  # windows per predictor call (AGRoL's num_per_batch)


@dataclass
class EvalSequence:
    """One test take (first frame already dropped, as the sparse input needs).

    Any object with these four attributes will do (``data.features.SequenceFeatures``).
    """

    name: str
    sparse: torch.Tensor  # (T, 54) the condition, not normalised
    rot6d: torch.Tensor  # (T, 132) ground-truth local rotations, joint 0 = root orientation
    positions: torch.Tensor  # (T, 22, 3) ground-truth world joint positions, metres


# --- 1. Windows -----------------------------------------------------------------------


@dataclass(frozen=True)
class Window:
    """Frames ``start .. start + N - 1`` of a sequence go in; rows ``keep_from ..`` are kept.

    ``start`` is negative for a sequence shorter than N: frames before 0 are the first
    frame repeated (front padding), and ``keep_from = -start`` cuts them off again.
    """

    start: int
    keep_from: int

    def frame_indices(self, window: int, device: torch.device | None = None) -> torch.Tensor:
        """(N,) the input frame of every window row; padding rows read frame 0."""
        return torch.arange(self.start, self.start + window, device=device).clamp_min(0)


def make_windows(num_frames: int, window: int = DEFAULT_WINDOW) -> list[Window]:
    """The protocol's windows of one sequence: their kept rows cover each frame once, in order."""
    if num_frames < 1 or window < 1:
        raise ValueError(f"need num_frames >= 1 and window >= 1, got {num_frames}, {window}")
    if num_frames < window:
        pad = window - num_frames
        return [Window(start=-pad, keep_from=pad)]
    windows = []
    for first_new in range(0, num_frames, window):
        start = min(first_new, num_frames - window)  # the last one ends on the last frame
        windows.append(Window(start=start, keep_from=first_new - start))
    return windows


# --- 2. Prediction --------------------------------------------------------------------


def predict_sequences(
    predictor: Predictor,
    sequences: Sequence[EvalSequence],
    window: int = DEFAULT_WINDOW,
    batch_size: int = DEFAULT_BATCH_SIZE,
    row_shape: tuple[int, ...] = (MOTION_DIM,),
) -> list[torch.Tensor]:
    """Run ``predictor`` over every window of every sequence; -> [(T_i, *row_shape)] in order.

    The sparse windows are given in the sequences' dtype and device; a predictor that
    lives elsewhere moves them itself. Runs under ``torch.no_grad``. ``row_shape``: what the
    predictor gives per frame, (B, N, *row_shape) a batch: (132,) a pose, (K, 132) K samples
    (``spread``).
    """
    plan = [(i, w) for i, seq in enumerate(sequences) for w in make_windows(int(seq.sparse.shape[0]), window)]
    pieces: list[list[torch.Tensor]] = [[] for _ in sequences]
    with torch.no_grad():
        for first in range(0, len(plan), batch_size):
            chunk = plan[first : first + batch_size]
            batch = torch.stack([
                sequences[i].sparse[w.frame_indices(window, sequences[i].sparse.device)] for i, w in chunk
            ])  # (B, N, 54)
            output = predictor(batch)
            if output.shape != (len(chunk), window, *row_shape):
                raise ValueError(f"predictor returned {tuple(output.shape)} for input {tuple(batch.shape)}")
            for (i, w), rows in zip(chunk, output):
                pieces[i].append(rows[w.keep_from :])  # (kept, 132)
    return [torch.cat(p, dim=0) for p in pieces]


# --- 3. Positions ---------------------------------------------------------------------


def align_to_head(positions: torch.Tensor, head_positions: torch.Tensor) -> torch.Tensor:
    """Translate each frame's body so its head is exactly at ``head_positions``.

    positions: (..., 22, 3); head_positions: (..., 3). Subtracting the head first makes
    the head exactly zero, so adding the target puts it there bit for bit.
    """
    head = positions[..., Joint.head : Joint.head + 1, :]  # (..., 1, 3)
    return (positions - head) + head_positions[..., None, :]


def head_aligned_positions(
    rot6d: torch.Tensor,
    offsets: torch.Tensor,
    head_positions: torch.Tensor,
    conversion: Rot6dConversion = Rot6dConversion.gram_schmidt,
) -> torch.Tensor:
    """(..., 22, 6) predicted local 6D -> (..., 22, 3) world positions, head on target.

    offsets: (22, 3) the skeleton shared with the ground truth. head_positions: (..., 3)
    the tracked head. ``gram_schmidt`` makes each 6D a rotation; ``reference`` is
    AGRoL's path (raw matrix -> axis-angle -> rotation, what its body model sees).
    """
    if Rot6dConversion(conversion) is Rot6dConversion.gram_schmidt:
        rotations = rot6d_to_matrix(rot6d)  # (..., 22, 3, 3)
    else:
        rotations = axis_angle_to_matrix(rot6d_to_axis_angle_reference(rot6d))
    body = forward_kinematics(rotations, offsets).positions  # zero root translation
    return align_to_head(body, head_positions)


#: The row name of a method scored with the arm IK (``had+ik``).
IK_SUFFIX = "+ik"


def with_arm_ik(rot6d: torch.Tensor, offsets: torch.Tensor, sparse: torch.Tensor) -> torch.Tensor:
    """(T, 22, 6) predicted 6D -> the same with each wrist on its hand tracker
    (``geometry.arm_ik``), for the ``+ik`` rows (``eval.arm_ik``); the protocol rows never use it.

    The body is posed as step 3 poses it (head on the tracked head); the trackers are the raw
    sparse rows (T, 54): hand positions and orientations. Only the arm joints change.
    """
    tracker_positions, tracker_rotations = trackers_from_sparse(sparse.to(rot6d))
    rotations = rot6d_to_matrix(rot6d)  # (T, 22, 3, 3), Gram-Schmidt as step 3
    body = forward_kinematics(rotations, offsets.to(rot6d)).positions
    root = tracker_positions[:, 0] - body[:, Joint.head]  # the head-alignment translation
    solved = solve_arms(rotations, offsets.to(rot6d), root, tracker_positions[:, 1:], tracker_rotations[:, 1:])
    out = rot6d.clone()  # the other joints keep their 6D bit for bit
    out[:, ARM_JOINTS] = matrix_to_rot6d(solved[:, ARM_JOINTS])
    return out


# --- 4. Results -----------------------------------------------------------------------


@dataclass
class EvalResult:
    """Protocol metrics of one method: per sequence and their plain mean."""

    method: str
    per_sequence: dict[str, dict[str, float]] = field(repr=False)
    mean: dict[str, float]

    @classmethod
    def from_per_sequence(cls, method: str, per_sequence: dict[str, dict[str, float]]) -> EvalResult:
        if not per_sequence:
            raise ValueError("no sequences to average")
        n = len(per_sequence)
        mean = {key: math.fsum(v[key] for v in per_sequence.values()) / n for key in METRIC_KEYS}
        return cls(method=method, per_sequence=per_sequence, mean=mean)

    @property
    def num_sequences(self) -> int:
        return len(self.per_sequence)

    def to_markdown_row(self, digits: int = 2) -> str:
        """``| method | MPJRE | ... | Lower Jitter |`` in Table 1's column order."""
        return _row(self.method, [self.mean[key] for key in TABLE1_KEYS], digits)

    def __str__(self) -> str:
        return "\n".join([_header(), self.to_markdown_row()])


def _header() -> str:
    names = [METRIC_INFO[key].name for key in TABLE1_KEYS]
    return "\n".join([
        "| Method | " + " | ".join(names) + " |",
        "|---|" + "---:|" * len(names),
    ])


def _row(method: str, values: Sequence[float | None], digits: int) -> str:
    cells = ["–" if v is None else f"{v:.{digits}f}" for v in values]
    return f"| {method} | " + " | ".join(cells) + " |"


def render_table(
    results: Sequence[EvalResult], ground_truth: EvalResult | None = None, digits: int = 2
) -> str:
    """A Table-1-style markdown table of ``results``, closed by a GT row.

    The GT row is ``ground_truth`` (``reference.evaluate_ground_truth``: zero errors and
    the ground truth's jitter, upper and lower jitter). Without it, the GT row shows
    zero errors and the first result's ``gt_jitter``; its part-wise jitters are "–".
    """
    lines = [_header()] + [r.to_markdown_row(digits) for r in results]
    if ground_truth is not None:
        lines.append(_row("GT", [ground_truth.mean[key] for key in TABLE1_KEYS], digits))
    elif results:
        gt_values = {key: 0.0 for key in TABLE1_KEYS} | {"jitter": results[0].mean["gt_jitter"]}
        gt_values |= {"upper_jitter": None, "lower_jitter": None}  # not in a method's result
        lines.append(_row("GT", [gt_values[key] for key in TABLE1_KEYS], digits))
    return "\n".join(lines)


# --- The loop -------------------------------------------------------------------------


def check_sequences(sequences: Iterable[EvalSequence]) -> list[EvalSequence]:
    """Materialise ``sequences`` and check names are unique and shapes agree."""
    sequences = list(sequences)
    names = [s.name for s in sequences]
    if len(set(names)) != len(names):
        raise ValueError("sequence names must be unique")
    for s in sequences:
        t = s.sparse.shape[0]
        if (
            s.sparse.shape != (t, SPARSE_DIM)
            or s.rot6d.shape != (t, MOTION_DIM)
            or s.positions.shape != (t, NUM_JOINTS, 3)
        ):
            raise ValueError(
                f"{s.name}: sparse {tuple(s.sparse.shape)}, rot6d {tuple(s.rot6d.shape)}, "
                f"positions {tuple(s.positions.shape)} are not (T, 54), (T, 132), (T, 22, 3)"
            )
    return sequences


def evaluate(
    predictor: Predictor,
    sequences: Iterable[EvalSequence],
    offsets: torch.Tensor,
    window: int = DEFAULT_WINDOW,
    fps: float = DEFAULT_FPS,
    batch_size: int = DEFAULT_BATCH_SIZE,
    method: str = "model",
    conversion: Rot6dConversion = Rot6dConversion.gram_schmidt,
) -> EvalResult:
    """Score ``predictor`` on ``sequences`` exactly as the protocol does.

    Args:
        predictor: (B, N, 54) sparse -> (B, N, 132) protocol 6D local rotations.
        sequences: the test takes (:class:`EvalSequence` or alike).
        offsets: (22, 3) the one skeleton of ground truth and prediction.
        window: N, the predictor's window (196).
        fps: frame rate for MPJVE and jitter (60).
        batch_size: windows per predictor call, taken across sequences.
        method: the row name in tables.
        conversion: 6D -> rotation for FK; Gram-Schmidt by default (see
            :func:`head_aligned_positions`). MPJRE always uses the reference conversion.
    """
    sequences = check_sequences(sequences)
    predictions = predict_sequences(predictor, sequences, window=window, batch_size=batch_size)
    return score(predictions, sequences, offsets, fps=fps, method=method, conversion=conversion)


def score(predictions: Sequence[torch.Tensor], sequences: Sequence[EvalSequence], offsets: torch.Tensor,
          fps: float = DEFAULT_FPS, method: str = "model", conversion: Rot6dConversion = Rot6dConversion.gram_schmidt,
          arm_ik: bool = False) -> EvalResult:
    """Steps 3-4 of :func:`evaluate` on predictions [(T_i, 132)] of ``sequences`` (checked).
    ``arm_ik``: each wrist put on its tracker first (:func:`with_arm_ik`)."""
    per_sequence: dict[str, dict[str, float]] = {}
    with torch.no_grad():
        for seq, prediction in zip(sequences, predictions):
            gt_positions = seq.positions  # (T, 22, 3)
            pred_rot6d = prediction.to(gt_positions).unflatten(-1, (NUM_JOINTS, ROT6D_DIM))  # (T, 22, 6)
            if arm_ik:
                pred_rot6d = with_arm_ik(pred_rot6d, offsets, seq.sparse)
            gt_rot6d = seq.rot6d.to(gt_positions).unflatten(-1, (NUM_JOINTS, ROT6D_DIM))
            pred_positions = head_aligned_positions(pred_rot6d, offsets, gt_positions[:, Joint.head], conversion)
            per_sequence[seq.name] = (protocol_metrics(pred_positions, gt_positions, pred_rot6d, gt_rot6d, fps=fps)
                                      | arm_chain_errors(pred_positions, gt_positions))  # + diagnostics per take
    return EvalResult.from_per_sequence(method, per_sequence)
