"""torchmetrics accumulators of the protocol metrics: sums and counts only.

The protocol averages each metric over one sequence, then takes the plain mean over
sequences. So every class keeps (sum of per-sequence values, number of sequences),
both with ``dist_reduce_fx="sum"``: the value is exact whatever the batch split or the
number of processes. The per-sequence values come from ``functional``.

``update`` takes one sequence, ``(T, 22, C)``, or a batch, ``(B, T, 22, C)``; a padded
batch passes ``lengths`` (B,) and only the first ``lengths[b]`` frames of sequence b
count. Never feed part of a sequence: velocities and jitter need it whole.
"""

from __future__ import annotations

from functools import partial
from typing import Callable, Iterator

import torch
from torchmetrics import Metric

from ..geometry.skeleton import LOWER_BODY, UPPER_BODY
from . import functional as F

_SEQUENCE_RANK = 3  # (T, 22, C): one sequence; one more leading dim is a batch


def _sequences(
    tensors: tuple[torch.Tensor, ...], lengths: torch.Tensor | list[int] | None
) -> Iterator[tuple[torch.Tensor, ...]]:
    """Yield groups of (..., T, 22, C) tensors holding whole sequences only."""
    rank = tensors[0].dim()
    if rank not in (_SEQUENCE_RANK, _SEQUENCE_RANK + 1) or any(t.dim() != rank for t in tensors):
        raise ValueError(f"expected (T, 22, C) or (B, T, 22, C) inputs, got {[tuple(t.shape) for t in tensors]}")
    if lengths is None:
        yield tensors  # one sequence, or a batch of equal-length ones
        return
    if rank == _SEQUENCE_RANK:
        raise ValueError("lengths are for a padded batch (B, T, 22, C)")
    lengths = [int(n) for n in lengths]
    if len(lengths) != tensors[0].shape[0]:
        raise ValueError(f"{len(lengths)} lengths for a batch of {tensors[0].shape[0]}")
    for b, n in enumerate(lengths):
        yield tuple(t[b, :n] for t in tensors)  # (n, 22, C)


class SequenceMeanMetric(Metric):
    """Plain mean over sequences of a per-sequence value ``fn(*tensors) -> (...)``."""

    is_differentiable = False
    higher_is_better = False
    full_state_update = False

    total: torch.Tensor
    count: torch.Tensor

    def __init__(self, fn: Callable[..., torch.Tensor], **kwargs) -> None:
        super().__init__(**kwargs)
        self.fn = fn
        # float64 sums: the mean over ~500 sequences stays exact to far below 0.01.
        self.add_state("total", default=torch.tensor(0.0, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", default=torch.tensor(0, dtype=torch.long), dist_reduce_fx="sum")

    def update(self, *tensors: torch.Tensor, lengths: torch.Tensor | list[int] | None = None) -> None:
        for group in _sequences(tensors, lengths):
            values = self.fn(*group)  # (...) one value per sequence
            self.total += values.detach().to(torch.float64).sum()
            self.count += values.numel()

    def compute(self) -> torch.Tensor:
        return self.total / self.count


class MPJRE(SequenceMeanMetric):
    """MPJRE in degrees. ``update(pred_rot6d, gt_rot6d)``: (.., T, 22, 6)."""

    def __init__(self, conversion: F.Rot6dConversion = F.Rot6dConversion.reference, **kwargs) -> None:
        super().__init__(partial(F.mpjre, conversion=conversion), **kwargs)


class GeodesicRotationError(SequenceMeanMetric):
    """Mean geodesic angle of joints 1..21 in degrees. ``update(pred_rot6d, gt_rot6d)``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(F.geodesic_rotation_error, **kwargs)


class PositionError(SequenceMeanMetric):
    """Position error in cm over ``joints``. ``update(pred_positions, gt_positions)``: (.., T, 22, 3)."""

    def __init__(self, joints: tuple[int, ...] = F.ALL_JOINTS, **kwargs) -> None:
        super().__init__(partial(F.position_error, joints=joints), **kwargs)


class MPJPE(SequenceMeanMetric):
    """MPJPE in cm. ``update(pred_positions, gt_positions)``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(F.mpjpe, **kwargs)


class HandPE(SequenceMeanMetric):
    """Hand PE in cm. ``update(pred_positions, gt_positions)``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(F.hand_pe, **kwargs)


class UpperPE(SequenceMeanMetric):
    """Upper PE in cm. ``update(pred_positions, gt_positions)``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(F.upper_pe, **kwargs)


class LowerPE(SequenceMeanMetric):
    """Lower PE in cm. ``update(pred_positions, gt_positions)``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(F.lower_pe, **kwargs)


class RootPE(SequenceMeanMetric):
    """Root PE in cm. ``update(pred_positions, gt_positions)``."""

    def __init__(self, **kwargs) -> None:
        super().__init__(F.root_pe, **kwargs)


class MPJVE(SequenceMeanMetric):
    """MPJVE in cm/s. ``update(pred_positions, gt_positions)``."""

    def __init__(self, fps: float = F.DEFAULT_FPS, **kwargs) -> None:
        super().__init__(partial(F.mpjve, fps=fps), **kwargs)


class Jitter(SequenceMeanMetric):
    """Jitter in 10^2 m/s^3 over ``joints``. ``update(positions)``: the predicted positions."""

    def __init__(self, fps: float = F.DEFAULT_FPS, joints: tuple[int, ...] = F.ALL_JOINTS, **kwargs) -> None:
        super().__init__(partial(F.jitter, fps=fps, joints=joints), **kwargs)


class UpperJitter(Jitter):
    """Jitter over ``UPPER_BODY`` in 10^2 m/s^3. ``update(positions)``."""

    def __init__(self, fps: float = F.DEFAULT_FPS, **kwargs) -> None:
        super().__init__(fps=fps, joints=UPPER_BODY, **kwargs)


class LowerJitter(Jitter):
    """Jitter over ``LOWER_BODY`` in 10^2 m/s^3. ``update(positions)``."""

    def __init__(self, fps: float = F.DEFAULT_FPS, **kwargs) -> None:
        super().__init__(fps=fps, joints=LOWER_BODY, **kwargs)


class ProtocolMetrics(Metric):
    """All ``METRIC_KEYS`` at once, each the plain mean over the sequences seen.

    ``update(pred_positions, gt_positions, pred_rot6d, gt_rot6d, lengths=None)`` with
    positions (T, 22, 3) or (B, T, 22, 3) metres (head-aligned prediction) and
    rotations (T, 22, 6) / (T, 132) or batched alike. ``compute()`` returns
    ``{key: 0-d tensor}`` in the paper's units.
    """

    is_differentiable = False
    higher_is_better = False
    full_state_update = False

    total: torch.Tensor
    count: torch.Tensor

    def __init__(self, fps: float = F.DEFAULT_FPS, **kwargs) -> None:
        super().__init__(**kwargs)
        self.fps = fps
        num_keys = len(F.METRIC_KEYS)
        self.add_state("total", default=torch.zeros(num_keys, dtype=torch.float64), dist_reduce_fx="sum")
        self.add_state("count", default=torch.tensor(0, dtype=torch.long), dist_reduce_fx="sum")

    def update(
        self,
        pred_positions: torch.Tensor,
        gt_positions: torch.Tensor,
        pred_rot6d: torch.Tensor,
        gt_rot6d: torch.Tensor,
        lengths: torch.Tensor | list[int] | None = None,
    ) -> None:
        tensors = (pred_positions, gt_positions, F.as_joint_rot6d(pred_rot6d), F.as_joint_rot6d(gt_rot6d))
        for group in _sequences(tensors, lengths):
            values = F.protocol_metric_tensors(*group, fps=self.fps)
            stacked = torch.stack([values[key] for key in F.METRIC_KEYS], dim=-1)  # (..., K)
            stacked = stacked.detach().to(torch.float64).reshape(-1, len(F.METRIC_KEYS))  # (S, K)
            self.total += stacked.sum(dim=0)
            self.count += stacked.shape[0]

    def compute(self) -> dict[str, torch.Tensor]:
        mean = self.total / self.count
        return {key: mean[k] for k, key in enumerate(F.METRIC_KEYS)}
