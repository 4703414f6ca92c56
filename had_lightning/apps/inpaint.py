"""Seamless offline takes, the second way: each window inpainted after the one before it.

``blend`` samples every window on its own and crossfades neighbours over their shared
rows. Here the windows are sampled one after the other, and each window after the first
starts ``overlap`` rows before the previous one's end: those rows, the previous window's
prediction, are given to the sampler as known rows (``diffusion.KnownRows``, RePaint-style
replacement of the x0 estimate at every step), so the network makes the new rows to
continue them. Every row of the take comes from exactly one window's sample (no mean
of two bodies); the seam, if any, is where a window's known rows end and its own begin.

* :func:`inpaint_starts`: window k + 1 starts ``overlap`` rows before window k's end; the
  last one ends on the last row (so it may share more rows, all of them known). The same
  number of windows as ``blend.overlapping_starts``;
* :func:`inpainted_pieces`: the take's rows in order, one window per predictor call (each
  needs the one before it, so a take's windows cannot share a batch), memory one window.

Only a diffusion method can be conditioned this way: a regressor (AGRoL-MLP, AvatarPoser)
makes a window in one pass (``inference.CannotInpaint``; ``check_join`` refuses it in one line).
"""

from __future__ import annotations

from typing import Iterator

import torch

from ..geometry import MOTION_DIM
from .blend import DEFAULT_JOIN, Join, RowReader, overlapping_starts


def check_join(join: Join | str | None, diffusion: bool) -> Join:
    """``join`` as a Join (None: ``blend.DEFAULT_JOIN``, or blend for a regressor, which cannot
    inpaint); inpaint asked of a regressor (``diffusion`` False) is a ValueError line."""
    if join is None:
        return DEFAULT_JOIN if diffusion else Join.blend
    try:
        join = Join(join)
    except ValueError:
        raise ValueError(f"--join must be one of {', '.join(j.value for j in Join)}, got {join!r}") from None
    if join is Join.inpaint and not diffusion:
        raise ValueError("--join inpaint needs a diffusion method (had, han_sp, agrol, ...): this one regresses "
                         "each window in one pass; use --join blend")
    return join


def inpaint_starts(num_rows: int, window: int, overlap: int) -> list[int]:
    """The first row of every window: 0, then each ``overlap`` rows before the previous window's
    end, the last clamped to end on the last row. ``0 <= overlap < window``."""
    starts = [0]
    while starts[-1] + window < num_rows:
        starts.append(min(starts[-1] + window - overlap, num_rows - window))
    return starts


#: Join -> (num_rows, window, overlap) -> the first row of every window it samples.
JOIN_STARTS = {Join.blend: overlapping_starts, Join.inpaint: inpaint_starts}


def inpainted_pieces(predictor, read_rows: RowReader, num_rows: int, window: int, overlap: int
                     ) -> Iterator[tuple[int, torch.Tensor]]:
    """(first row, (F, 132) float64 6D of rows first .. first + F - 1), in order, covering rows
    0 .. num_rows - 1 once: each window's rows after the previous window's end.

    ``predictor(sparse (1, N, 54), known_rot6d=(1, N, 132), known_mask=(N,))``: the
    ``inference.predictor`` of a diffusion method; ``read_rows(lo, hi)`` -> (hi - lo, 54);
    ``num_rows >= window``."""
    done, last = 0, None  # rows before `done` are out; last: (N, 132) the previous window's output
    for start in inpaint_starts(num_rows, window, overlap):
        sparse = read_rows(start, start + window).float()[None]  # (1, N, 54)
        if last is None:
            out = predictor(sparse)[0]  # (N, 132)
        else:
            known = done - start  # this window's first rows, made by the previous window (>= overlap)
            prior = last.new_zeros(1, window, MOTION_DIM)  # (1, N, 132); only the known rows are read
            prior[0, :known] = last[window - known :]
            out = predictor(sparse, known_rot6d=prior, known_mask=torch.arange(window) < known)[0]
        yield done, out[done - start :].double()
        done, last = start + window, out
