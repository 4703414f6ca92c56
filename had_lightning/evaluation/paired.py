"""Paired comparisons: is method A lower than method B on the same takes?

Every claim of the form "A beats B on metric m" (all metrics lower-is-better) is judged on
the per-take values of both methods over the *same* takes, never on two pooled means:

* ``a``: (S_a, T) the metric of A per seed and take, ``b``: (S_b, T) the same takes for B;
* the statistic is the mean difference ``mean(a) - mean(b)`` (negative: A is lower);
* its 95 % interval is a two-way bootstrap: each replicate resamples the T takes with
  replacement (the same takes for A and B: that is the pairing) and, independently, A's
  seeds and B's seeds (a seed is a different trained model, so seeds are not paired);
  with one seed each it is the plain paired bootstrap over takes;
* the verdict: ``holds`` (the whole interval below 0), ``reversed`` (above 0) or
  ``unresolved`` (it contains 0).

A difference per take is what a user sees on *their* take; the interval says how much that
mean could move with other takes (and other seeds) of the same kind. With a handful of
takes the interval is wide, which is the point: such claims come out ``unresolved``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from enum import Enum

import numpy as np

#: Replicates of the bootstrap: the 2.5 / 97.5 % quantiles move by < 1 % of the width at 10k.
DEFAULT_REPLICATES = 10_000


class Verdict(str, Enum):
    holds = "holds"  # A lower than B: the 95 % interval of mean(A - B) is below 0
    reversed = "reversed"  # B lower than A: the interval is above 0
    unresolved = "unresolved"  # the interval contains 0


@dataclass(frozen=True)
class PairedResult:
    """mean(A) - mean(B) over the same takes, its bootstrap 95 % interval and the verdict."""

    difference: float  # mean over seeds and takes of A, minus B's (negative: A lower)
    low: float  # 2.5 % quantile of the bootstrap difference
    high: float  # 97.5 %
    takes: int  # T, the takes both methods were scored on
    seeds: tuple[int, int]  # (S_a, S_b)
    verdict: Verdict

    def as_dict(self) -> dict:
        return asdict(self) | {"seeds": list(self.seeds), "verdict": self.verdict.value}


def verdict_of(low: float, high: float) -> Verdict:
    if high < 0:
        return Verdict.holds
    if low > 0:
        return Verdict.reversed
    return Verdict.unresolved


def _per_seed_take_means(values: np.ndarray, takes: np.ndarray) -> np.ndarray:
    """values (S, T), takes (R, T) resampled take indices -> (R, S) each seed's mean over them."""
    return values[:, takes].mean(axis=-1).T


def paired_bootstrap(a: np.ndarray | Sequence, b: np.ndarray | Sequence, replicates: int = DEFAULT_REPLICATES,
                     seed: int = 0, level: float = 0.95) -> PairedResult:
    """A (S_a, T) or (T,) against B (S_b, T) or (T,), the same T takes in the same order.

    Returns the mean difference, its two-way bootstrap interval at ``level`` and the verdict
    (module docstring). Deterministic for a given ``seed``.
    """
    a, b = np.atleast_2d(np.asarray(a, dtype=np.float64)), np.atleast_2d(np.asarray(b, dtype=np.float64))
    if a.ndim != 2 or b.ndim != 2 or a.shape[1] != b.shape[1]:
        raise ValueError(f"paired values need the same takes: A {a.shape}, B {b.shape} (seeds, takes)")
    if a.shape[1] < 2:
        raise ValueError(f"a paired interval needs at least 2 takes, got {a.shape[1]}")
    if not (np.isfinite(a).all() and np.isfinite(b).all()):
        raise ValueError("paired values must be finite")
    rng = np.random.default_rng(seed)
    takes = rng.integers(0, a.shape[1], size=(replicates, a.shape[1]))
    mean_a = _per_seed_take_means(a, takes)  # (R, S_a)
    mean_b = _per_seed_take_means(b, takes)
    pick_a = rng.integers(0, a.shape[0], size=(replicates, a.shape[0]))
    pick_b = rng.integers(0, b.shape[0], size=(replicates, b.shape[0]))
    rows = np.arange(replicates)[:, None]
    boot = mean_a[rows, pick_a].mean(axis=1) - mean_b[rows, pick_b].mean(axis=1)  # (R,)
    tail = (1.0 - level) / 2.0
    low, high = (float(q) for q in np.quantile(boot, [tail, 1.0 - tail]))
    return PairedResult(difference=float(a.mean() - b.mean()), low=low, high=high, takes=int(a.shape[1]),
                        seeds=(int(a.shape[0]), int(b.shape[0])), verdict=verdict_of(low, high))


PerTake = Mapping[str, Mapping[str, float]]  # take -> metric -> value (one seed of one method)


def common_takes(runs: Sequence[PerTake]) -> list[str]:
    """The takes every run scored, sorted (a paired comparison uses exactly these)."""
    if not runs:
        return []
    shared = set(runs[0])
    for run in runs[1:]:
        shared &= set(run)
    return sorted(shared)


def compare(a_seeds: Sequence[PerTake], b_seeds: Sequence[PerTake], metric: str, takes: Sequence[str] | None = None,
            **bootstrap) -> PairedResult:
    """A's seeds against B's seeds on ``metric`` over ``takes`` (default: the takes all of
    them scored). Each element of ``a_seeds``/``b_seeds`` is one seed's {take: {metric: value}}."""
    takes = list(takes) if takes is not None else common_takes([*a_seeds, *b_seeds])
    if not takes:
        raise ValueError("the two methods share no scored take")
    matrix = lambda seeds: np.array([[run[t][metric] for t in takes] for run in seeds])  # noqa: E731
    return paired_bootstrap(matrix(a_seeds), matrix(b_seeds), **bootstrap)


def source_of(take: str, sources: Mapping[str, str] | None = None) -> str:
    """A take's source: the manifest's (``sources``) when given, else its name's first part
    (``cmu/bvh/...`` -> ``cmu``, ``bandai2/data/...`` -> ``bandai2``)."""
    if sources and take in sources:
        return sources[take]
    return take.split("/", 1)[0]


def group_takes(takes: Sequence[str], key: Callable[[str], str]) -> dict[str, list[str]]:
    """{key(take): its takes}, groups in first-seen order."""
    groups: dict[str, list[str]] = {}
    for take in takes:
        groups.setdefault(key(take), []).append(take)
    return groups


def by_source(takes: Sequence[str], sources: Mapping[str, str] | None = None) -> dict[str, list[str]]:
    """{source: its takes}, sources in first-seen order."""
    return group_takes(takes, lambda take: source_of(take, sources))

