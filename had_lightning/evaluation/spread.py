"""A diffusion sampler's spread against its error, per joint (issue 22 §2's diagnosis).

For K samples of every window (``inference.sample_predictor``), each take scored as the
protocol poses a prediction (Gram-Schmidt FK, the body moved so its head is on the tracked
head: ``loop.head_aligned_positions``), per joint and in cm:

* ``spread``: the RMS distance of the joint's K positions to their mean position, a 3D
  standard deviation over the samples (population: divided by K);
* ``mean_error``: the position error of the samples' mean in 6D, each joint made a rotation
  again (``geometry.mean_rot6d``): what the predictor gives with ``sampler.samples = K``;
* ``sample_error``: the position error of sample 0 alone: the single-sample prediction
  (``sampler.samples = 1``, the same seed).

Each is a mean over a take's frames, then the plain mean over takes (as the protocol's
metrics); a joint group's value is the mean over its joints, so ``all``'s ``mean_error`` is
the K-sample MPJPE and ``hands``' its Hand PE. A spread as large as the error says the
sampler's noise is the error; a small spread beside a large error says it is the network.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

import torch

from ..geometry.rotations import mean_rot6d
from ..geometry.skeleton import (HANDS, JOINT_NAMES, LOWER_BODY, MOTION_DIM, NUM_JOINTS, ROOT, ROT6D_DIM, UPPER_BODY,
                                 Joint)
from ..metrics.functional import CM_PER_M
from .loop import (DEFAULT_BATCH_SIZE, DEFAULT_WINDOW, EvalSequence, check_sequences, head_aligned_positions,
                   predict_sequences)

#: (B, N, 54) sparse windows -> (K, B, N, 132) K real-6D samples of each window.
SamplesPredictor = Callable[[torch.Tensor], torch.Tensor]

#: The table's joint groups: the protocol's part-wise metrics' joints, and all 22.
GROUPS: dict[str, tuple[int, ...]] = {"hands": HANDS, "upper": UPPER_BODY, "lower": LOWER_BODY, "root": ROOT,
                                      "all": tuple(range(NUM_JOINTS))}
#: What is measured per joint (module doc), cm each.
QUANTITIES = ("spread", "mean_error", "sample_error")


def joint_spread(samples: torch.Tensor, offsets: torch.Tensor, gt_positions: torch.Tensor) -> dict[str, torch.Tensor]:
    """samples: (K, T, 22, 6) one take's K predictions; gt_positions: (T, 22, 3) metres ->
    {quantity: (22,) cm}, each a mean over the take's frames (module doc)."""
    head = gt_positions[:, Joint.head]  # (T, 3)
    positions = head_aligned_positions(samples, offsets, head)  # (K, T, 22, 3)
    centre = positions.mean(dim=0)  # (T, 22, 3)
    spread = (positions - centre).square().sum(dim=-1).mean(dim=0).sqrt()  # (T, 22)
    mean_pose = head_aligned_positions(mean_rot6d(samples, dim=0), offsets, head)  # (T, 22, 3)
    mean_error = torch.linalg.vector_norm(mean_pose - gt_positions, dim=-1)  # (T, 22)
    sample_error = torch.linalg.vector_norm(positions[0] - gt_positions, dim=-1)
    return {name: value.mean(dim=0) * CM_PER_M for name, value in
            zip(QUANTITIES, (spread, mean_error, sample_error))}


@dataclass
class SpreadResult:
    """Per take and joint, the spread and errors of K samples (module doc), in cm."""

    samples: int  # K
    per_sequence: dict[str, dict[str, list[float]]] = field(repr=False)  # take -> quantity -> 22 values

    def per_joint(self, quantity: str) -> list[float]:
        """(22,) the plain mean over takes of ``quantity``."""
        takes = list(self.per_sequence.values())
        return [math.fsum(t[quantity][j] for t in takes) / len(takes) for j in range(NUM_JOINTS)]

    def groups(self) -> dict[str, dict[str, float]]:
        """{group: {quantity: mean over the group's joints of :meth:`per_joint`}}."""
        joints = {q: self.per_joint(q) for q in QUANTITIES}
        return {g: {q: math.fsum(joints[q][j] for j in members) / len(members) for q in QUANTITIES}
                for g, members in GROUPS.items()}

    def correlation(self) -> float:
        """Pearson's r of spread and one sample's error over every (take, joint); nan when constant."""
        spread = torch.tensor([v for t in self.per_sequence.values() for v in t["spread"]], dtype=torch.float64)
        error = torch.tensor([v for t in self.per_sequence.values() for v in t["sample_error"]], dtype=torch.float64)
        spread, error = spread - spread.mean(), error - error.mean()
        scale = float(spread.norm() * error.norm())
        return float(spread @ error) / scale if scale > 0 else math.nan

    def joints(self) -> dict[str, dict[str, float]]:
        """{joint name: {quantity: the mean over takes}}."""
        values = {q: self.per_joint(q) for q in QUANTITIES}
        return {name: {q: values[q][j] for q in QUANTITIES} for j, name in enumerate(JOINT_NAMES)}

    def to_dict(self) -> dict:
        r = self.correlation()
        return {"samples": self.samples, "takes": len(self.per_sequence), "unit": "cm", "groups": self.groups(),
                "per_joint": self.joints(), "correlation_spread_sample_error": None if math.isnan(r) else r,
                "per_take": self.per_sequence}

    def to_markdown(self, digits: int = 2) -> str:
        """The group table, Pearson's r, then one row per joint."""
        head = [f"| joints | spread of {self.samples} samples (cm) | error of their mean (cm) "
                "| error of one sample (cm) |", "|---|---:|---:|---:|"]
        r = (f"Pearson r (spread, one sample's error) over {len(self.per_sequence)} takes x 22 joints: "
             f"{self.correlation():.3f}")
        return "\n".join([*head, *_rows(self.groups(), digits), "", r, "", *head, *_rows(self.joints(), digits)])


def _rows(values: dict[str, dict[str, float]], digits: int) -> list[str]:
    return [f"| {name} | " + " | ".join(f"{v[q]:.{digits}f}" for q in QUANTITIES) + " |" for name, v in values.items()]


def sample_spread(sampler: SamplesPredictor, sequences: Sequence[EvalSequence], offsets: torch.Tensor, samples: int,
                  window: int = DEFAULT_WINDOW, batch_size: int = DEFAULT_BATCH_SIZE) -> SpreadResult:
    """Draw ``samples`` = K >= 2 samples of every window of ``sequences`` with ``sampler``
    ((B, N, 54) -> (K, B, N, 132)), windowed as the protocol's loop, and measure them
    (:func:`joint_spread`). offsets: (22, 3) the skeleton of ground truth and prediction."""
    if samples < 2:
        raise ValueError(f"a spread needs at least 2 samples per window, not {samples}")
    sequences = check_sequences(sequences)

    def by_window(sparse: torch.Tensor) -> torch.Tensor:
        return sampler(sparse).permute(1, 2, 0, 3)  # (K, B, N, 132) -> (B, N, K, 132)

    predictions = predict_sequences(by_window, sequences, window=window, batch_size=batch_size,
                                    row_shape=(samples, MOTION_DIM))  # [(T, K, 132)]
    per_sequence = {}
    with torch.no_grad():
        for seq, prediction in zip(sequences, predictions):
            rot6d = prediction.to(seq.positions).movedim(1, 0).unflatten(-1, (NUM_JOINTS, ROT6D_DIM))  # (K, T, 22, 6)
            measured = joint_spread(rot6d, offsets.to(seq.positions), seq.positions)
            per_sequence[seq.name] = {q: v.tolist() for q, v in measured.items()}
    return SpreadResult(samples, per_sequence)


def write_spread(out: Path, result: SpreadResult, header: str, record: dict | None = None) -> None:
    """``spread.json`` (:meth:`SpreadResult.to_dict`, ``record``: how it was made) and
    ``spread.md`` (``header``, then the tables) into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    data = {"header": header, **result.to_dict(), "record": record}
    (out / "spread.json").write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    (out / "spread.md").write_text(f"{header}\n\n{result.to_markdown()}\n")
