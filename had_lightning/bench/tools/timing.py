"""Interleaved, repeated timing: every candidate once per round, rounds repeated, medians.

A background job slows all candidates of a round alike, so the ratio of two medians
holds where one absolute number would not.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping


@dataclass
class Timing:
    """Seconds per call of one candidate over the rounds."""

    samples: list[float]

    @property
    def median(self) -> float:
        return statistics.median(self.samples)

    def percentile(self, q: float) -> float:
        """The q-th percentile (0..100), linear between the closest samples."""
        ordered = sorted(self.samples)
        if len(ordered) == 1:
            return ordered[0]
        pos = (len(ordered) - 1) * q / 100
        low = int(pos)
        high = min(low + 1, len(ordered) - 1)
        return ordered[low] + (ordered[high] - ordered[low]) * (pos - low)


def interleaved(candidates: Mapping[str, Callable[[], Any]], rounds: int, warmup: int = 1) -> dict[str, Timing]:
    """Time each candidate ``rounds`` times, one call of each per round, in an order
    rotated every round (nobody always runs first, right after a cold cache or a slow
    neighbour). ``warmup`` untimed rounds go first (allocator, oneDNN kernel choice)."""
    names = list(candidates)
    for _ in range(warmup):
        for name in names:
            candidates[name]()
    samples: dict[str, list[float]] = {name: [] for name in names}
    for r in range(rounds):
        shift = r % len(names)
        for name in names[shift:] + names[:shift]:
            start = time.perf_counter()
            candidates[name]()
            samples[name].append(time.perf_counter() - start)
    return {name: Timing(values) for name, values in samples.items()}


def repeated(call: Callable[[], Any], times: int, warmup: int = 1) -> Timing:
    """Seconds of each of ``times`` calls of one candidate (latency distributions)."""
    for _ in range(warmup):
        call()
    samples = []
    for _ in range(times):
        start = time.perf_counter()
        call()
        samples.append(time.perf_counter() - start)
    return Timing(samples)
