"""Input drift: how far a source's trackers and poses lie from the training takes' (issue 22 §2).

A network knows only the inputs its training takes gave it. The reference is the training
split: per feature, the mean and standard deviation over all its frames. A frame of another
take gives ``z = (x - mean) / std`` per feature, and per feature group and source:

* ``mean_abs_z``: mean |z| over the group's features and the source's frames (a source drawn
  like the reference, Gaussian: 0.80; the training frames themselves, whatever their shape:
  their own yardstick row);
* ``outside``: the share of values with |z| > :data:`OUTSIDE_Z` (Gaussian: 0.27 %);
* ``offset``: the RMS over the group's features of the source's mean z: how far the source's
  centre moved, in training standard deviations.

Two sets of groups: the 54-d sparse input (:data:`INPUT_GROUPS`, protocol.md "Input"; the
networks see it unnormalised, so this is the drift they meet) and the 132-d target in 6D
(:data:`TARGET_GROUPS`, against the training frames' per-feature mean and std, as the
diffusion models normalise it): do the *poses* lie outside the training poses, e.g. legs no
training take held?

The hand trackers' frame against the forearm (:func:`wrist_bend`): a network reads where the
elbow is partly from how the hand is turned, so a source whose hands sit straighter (or
more bent) on the forearm than the training takes' is drift no z-score of the 54 columns
names alone.

With per-take errors (``test --out`` folders), :func:`error_correlation` sets each take's mean
|z| beside its error: Pearson r over the takes, with a bootstrap 95 % interval over takes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np
import torch

from ..data.augment import UP_AXIS
from ..data.cache import STD_FLOOR
from ..data.features import (HORIZONTAL_AXES, SPARSE_ORIENTATION, SPARSE_POSITION, SPARSE_ROTATION_VELOCITY,
                             SPARSE_VELOCITY, SequenceFeatures)
from ..geometry import rot6d_to_matrix
from ..geometry.skeleton import (JOINT_NAMES, LOWER_BODY, NUM_JOINTS, PARENTS, ROOT, ROT6D_DIM, TRACKERS,
                                 UPPER_BODY, Joint)
from .paired import source_of

#: |z| beyond which a value counts as outside the training range.
OUTSIDE_Z = 3.0
#: A feature whose training std is below this is (near) constant: its z is measured against
#: this, the floor the cache puts on the target's normalisation (so the target's z is what the
#: diffusion models see). bandai2's spine3 and a knee's off-axis 6D components never move.
MIN_STD = STD_FLOOR


def _span(s: slice) -> list[int]:
    return list(range(s.start, s.stop))


def _position_axes(axes: Sequence[int]) -> list[int]:
    """The sparse row's position columns of the world ``axes`` for every tracker."""
    return [SPARSE_POSITION.start + 3 * tracker + axis for tracker in range(3) for axis in axes]


def _joints_6d(joints: Sequence[int]) -> list[int]:
    return [ROT6D_DIM * j + k for j in joints for k in range(ROT6D_DIM)]


#: The 54-d input's groups: {name: its columns}.
INPUT_GROUPS: dict[str, list[int]] = {
    "orientation": _span(SPARSE_ORIENTATION),
    "orientation_velocity": _span(SPARSE_ROTATION_VELOCITY),
    "horizontal_position": _position_axes(HORIZONTAL_AXES),
    "height": _position_axes((UP_AXIS,)),
    "velocity": _span(SPARSE_VELOCITY),
}
#: The 132-d target's groups (joint-major 6D; the pelvis row is the root orientation).
TARGET_GROUPS: dict[str, list[int]] = {
    "root_rotation": _joints_6d(ROOT),
    "upper_rotations": _joints_6d(UPPER_BODY),
    "lower_rotations": _joints_6d(tuple(j for j in LOWER_BODY if j not in ROOT)),
}
assert sorted(c for cols in TARGET_GROUPS.values() for c in cols) == list(range(ROT6D_DIM * NUM_JOINTS))
assert sorted(c for cols in INPUT_GROUPS.values() for c in cols) == list(range(SPARSE_VELOCITY.stop))


@dataclass
class Reference:
    """Per-feature mean and std over the reference (training) frames: sparse (54,), target (132,)."""

    sparse_mean: torch.Tensor
    sparse_std: torch.Tensor
    target_mean: torch.Tensor
    target_std: torch.Tensor

    @classmethod
    def of(cls, sequences: Sequence[SequenceFeatures]) -> Reference:
        """Over every frame of ``sequences`` (running float64 sums: no (F, D) copy)."""
        if not sequences:
            raise ValueError("the reference has no takes (its split has no training takes?)")
        moments = {}
        for key in ("sparse", "rot6d"):
            n, total, square = 0, 0.0, 0.0
            for seq in sequences:
                x = getattr(seq, key).double()
                n, total, square = n + x.shape[0], total + x.sum(0), square + x.square().sum(0)
            mean = total / n
            moments[key] = (mean, ((square - n * mean.square()) / max(n - 1, 1)).clamp_min(0).sqrt())
        return cls(*moments["sparse"], *moments["rot6d"])

    def z(self, seq: SequenceFeatures) -> tuple[torch.Tensor, torch.Tensor]:
        """(T, 54) and (T, 132) z-scores of one take."""
        zs = (seq.sparse.double() - self.sparse_mean) / self.sparse_std.clamp_min(MIN_STD)
        zt = (seq.rot6d.double() - self.target_mean) / self.target_std.clamp_min(MIN_STD)
        return zs, zt


#: The hands :func:`wrist_bend` measures, left then right.
HANDS = (Joint.l_wrist, Joint.r_wrist)


def _forearm_rest(offsets: torch.Tensor) -> torch.Tensor:
    """(2, 3) each hand's elbow -> wrist unit direction in the T-pose of ``offsets`` (22, 3)."""
    rest = torch.stack([offsets[h] for h in HANDS]).double()
    return rest / rest.norm(dim=-1, keepdim=True)


def wrist_bend(seq: SequenceFeatures, offsets: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Each hand tracker's frame against its forearm, one take: ((T, 2) angles in degrees,
    (T, 2, 3) unit directions), left hand then right.

    The direction is the elbow -> wrist line of the posed joints seen in the hand's frame (the
    tracker's orientation); the angle is its angle to the same line in the T-pose, where
    every frame is the world's (identity rotations, ``offsets`` (22, 3) of the skeleton the
    take is posed with). 0: the hand straight on the forearm as in the T-pose.
    """
    columns = (SPARSE_ORIENTATION.start + ROT6D_DIM * TRACKERS.index(h) for h in HANDS)
    frames = torch.stack([rot6d_to_matrix(seq.sparse[:, c:c + ROT6D_DIM].double()) for c in columns], 1)  # (T, 2, 3, 3)
    forearm = torch.stack([seq.positions[:, h] - seq.positions[:, PARENTS[h]] for h in HANDS], 1).double()
    seen = (frames.transpose(-1, -2) @ forearm.unsqueeze(-1)).squeeze(-1)  # (T, 2, 3) in the hand's frame
    seen = seen / seen.norm(dim=-1, keepdim=True).clamp_min(1e-9)
    angle = torch.rad2deg(torch.acos((seen * _forearm_rest(offsets)).sum(-1).clamp(-1.0, 1.0)))
    return angle, seen


def _bend_summary(angles: torch.Tensor, directions: torch.Tensor, rest: torch.Tensor) -> dict[str, dict[str, float]]:
    """angles (F, 2), directions (F, 2, 3) of one source -> per hand: the mean angle and the
    angle of the mean direction (the bend every frame shares)."""
    out = {}
    for i, name in enumerate(("left_hand", "right_hand")):
        mean = directions[:, i].mean(0)
        shared = torch.rad2deg(torch.acos((mean / mean.norm() * rest[i]).sum().clamp(-1.0, 1.0)))
        out[name] = {"mean_deg": float(angles[:, i].mean()), "shared_deg": float(shared)}
    return out


@dataclass
class GroupDrift:
    mean_abs_z: float
    outside: float  # share of values with |z| > OUTSIDE_Z
    offset: float  # RMS over features of the source's mean z


class _Tally:
    """One source's running sums over its frames, for one z (F, D): per feature sum of z, of
    |z| and the count beyond OUTSIDE_Z."""

    def __init__(self) -> None:
        self.frames, self.z, self.abs, self.outside = 0, 0.0, 0.0, 0.0

    def add(self, z: torch.Tensor) -> None:
        self.frames += z.shape[0]
        self.z = self.z + z.sum(0)
        self.abs = self.abs + z.abs().sum(0)
        self.outside = self.outside + (z.abs() > OUTSIDE_Z).double().sum(0)

    def group(self, columns: list[int]) -> GroupDrift:
        n = self.frames * len(columns)
        return GroupDrift(mean_abs_z=float(self.abs[columns].sum() / n), outside=float(self.outside[columns].sum() / n),
                          offset=float((self.z[columns] / self.frames).square().mean().sqrt()))


@dataclass
class DriftResult:
    """{source: {group: GroupDrift}} for the input and the target (and ``joints``: the target
    per joint, {source: {joint name: GroupDrift}}), each take's mean |z|
    per group (``per_take[take][group]``; input groups and target groups, plus ``input`` and
    ``target`` over all their features), the takes' sources and each source's frames."""

    input: dict[str, dict[str, GroupDrift]]
    target: dict[str, dict[str, GroupDrift]]
    per_take: dict[str, dict[str, float]]
    sources: dict[str, str]
    frames: dict[str, int]
    joints: dict[str, dict[str, GroupDrift]]
    wrists: dict[str, dict[str, dict[str, float]]]  # {source: {hand: {mean_deg, shared_deg}}}

    def as_dict(self) -> dict:
        table = lambda t: {s: {g: asdict(d) for g, d in groups.items()} for s, groups in t.items()}  # noqa: E731
        return {"input": table(self.input), "target": table(self.target), "joints": table(self.joints),
                "wrists": self.wrists,
                "per_take": self.per_take,
                "sources": self.sources, "frames": self.frames, "outside_z": OUTSIDE_Z}


def measure_drift(reference: Reference, sequences: Sequence[SequenceFeatures], offsets: torch.Tensor,
                  sources: Mapping[str, str] | None = None) -> DriftResult:
    """Every take's z-scores against ``reference`` and its wrists' bend (``offsets`` (22, 3): the
    skeleton the takes are posed with), grouped per source (module doc)."""
    tallies: dict[str, tuple[_Tally, _Tally]] = {}
    bends: dict[str, list[tuple[torch.Tensor, torch.Tensor]]] = {}
    per_take: dict[str, dict[str, float]] = {}
    take_sources: dict[str, str] = {}
    for seq in sequences:
        zs, zt = reference.z(seq)
        src = take_sources[seq.name] = source_of(seq.name, sources)
        for tally, z in zip(tallies.setdefault(src, (_Tally(), _Tally())), (zs, zt)):
            tally.add(z)
        bends.setdefault(src, []).append(wrist_bend(seq, offsets))
        row = {g: float(zs[:, c].abs().mean()) for g, c in INPUT_GROUPS.items()}
        row |= {g: float(zt[:, c].abs().mean()) for g, c in TARGET_GROUPS.items()}
        per_take[seq.name] = row | {"input": float(zs.abs().mean()), "target": float(zt.abs().mean())}
    inputs = {src: {g: t[0].group(c) for g, c in INPUT_GROUPS.items()} for src, t in tallies.items()}
    targets = {src: {g: t[1].group(c) for g, c in TARGET_GROUPS.items()} for src, t in tallies.items()}
    joints = {src: {name: t[1].group(_joints_6d((j,))) for j, name in enumerate(JOINT_NAMES)}
              for src, t in tallies.items()}
    rest = _forearm_rest(offsets)
    wrists = {src: _bend_summary(torch.cat([b[0] for b in pairs]), torch.cat([b[1] for b in pairs]), rest)
              for src, pairs in bends.items()}
    return DriftResult(inputs, targets, per_take, take_sources, {src: t[0].frames for src, t in tallies.items()},
                       joints, wrists)


@dataclass(frozen=True)
class Correlation:
    """Pearson r of a per-take drift against a per-take error, its bootstrap 95 % interval over takes."""

    r: float
    low: float
    high: float
    takes: int


def pearson(x: np.ndarray, y: np.ndarray) -> float:
    x, y = x - x.mean(), y - y.mean()
    denom = np.sqrt((x * x).sum() * (y * y).sum())
    return float((x * y).sum() / denom) if denom > 0 else float("nan")


def error_correlation(drift: Mapping[str, float], error: Mapping[str, float], replicates: int = 10_000,
                      seed: int = 0) -> Correlation:
    """{take: drift} against {take: error} over the takes both have (at least 3)."""
    takes = sorted(set(drift) & set(error))
    if len(takes) < 3:
        raise ValueError(f"a correlation needs at least 3 shared takes, got {len(takes)}")
    x = np.array([drift[t] for t in takes])
    y = np.array([error[t] for t in takes])
    rng = np.random.default_rng(seed)
    boot = [pearson(x[i], y[i]) for i in rng.integers(0, len(takes), size=(replicates, len(takes)))]
    low, high = np.nanquantile(boot, [0.025, 0.975])
    return Correlation(pearson(x, y), float(low), float(high), len(takes))
