"""Seamless offline takes: overlapping windows joined by a crossfade over their shared rows.

The protocol's windows (``evaluation.loop.make_windows``) lie back to back and are never
blended, so a take has a seam every N rows: the window on each side of it was sampled
on its own, and the two bodies differ there (18 cm at the right wrist between frames 195
and 196 of ``examples/tracking_salsa.csv`` with had_default, against a median per-frame
motion of 0.8 cm).
Evaluation keeps those windows (the paper's numbers are theirs); the apps run these:

* :func:`overlapping_starts`: windows of N rows, neighbours sharing at least
  ``overlap`` rows, spread evenly so that the first starts on row 0 and the last ends on
  the last row;
* :func:`window_weights`: each window's weight per row, a linear ramp over the rows it
  shares with each neighbour (1 elsewhere), so two windows' weights add up to 1 across
  their shared rows: a crossfade;
* :func:`blend_rot6d`: the weighted mean of the 6D features of every window covering a
  row, re-orthonormalised through ``geometry.rot6d_to_matrix`` (Gram-Schmidt), so a
  blended joint rotation is a rotation, between the two it was blended from;
* :func:`blended_pieces`: the take in consecutive pieces, ``batch_size`` windows per
  predictor call, each piece's rows final once no later window covers them, so memory
  stays one batch of windows whatever the take's length.

Cost: the take needs ``N / (N - overlap)`` times the windows (1.33x at the default 49 of
196). A take of at most N rows is one window, as the protocol reconstructs it.

Blend is the default join (``DEFAULT_JOIN``); ``inpaint`` (``--join inpaint``: each window
sampled after the previous one, its first ``overlap`` rows given as known rows, RePaint-style
x0 replacement) was built and measured against it and loses on the seam bar, the first
criterion (``python -m had_lightning bench --joins``: had_default, overlap 49, one thread;
worst boundary jump / the take's p99 of per-frame jumps, cm):

==========================  ===================  =====================
take                        blend                inpaint
==========================  ===================  =====================
salsa example, 360 frames   2.21 / 2.60 (0.85)   11.49 / 2.92 (3.93)
  right wrist 195 -> 196    1.14                 11.49
bandai2 walk, 868 frames    3.01 / 3.68 (0.82)   7.02 / 3.76 (1.86)
  MPJPE                     4.08                 3.97
s / frame, vs blend         1                    1.08-1.63x (beside a training)
==========================  ===================  =====================

The known rows reach the new rows only through x_t, and these networks lean on the
trackers: where a window's known rows end, its own rows go only part of the way to meet
them (11.5 cm at the salsa wrist, against 18 cm back to back; with had_default before the
wrists' FK term 20.5 against 37). RePaint's resampling (2, 4, 8 rounds a step, tried in a
scratch run on that earlier model) did not close it on the salsa take (19-32 cm): dropped.
Inpainting wins 0.11 cm of MPJPE on the walk but costs more (a take's windows cannot share a
batch).
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Callable, Iterator

import torch

from ..geometry import NUM_JOINTS, ROT6D_DIM, matrix_to_rot6d, rot6d_to_matrix

#: The default overlap is this part of the window (49 rows of the default N = 196, 12 of
#: the online model's 48): enough that the two bodies' difference at a seam (tens of cm at
#: worst) is spread to ~1 cm a frame, for 1.33x the model's work.
DEFAULT_OVERLAP_PART = 0.25

#: (start row of the first row, rows) -> (rows, 54) protocol input rows.
RowReader = Callable[[int, int], torch.Tensor]


class Join(str, Enum):
    """How overlapping offline windows are joined (``reconstruct --join``, the API's ``join=``)."""

    blend = "blend"  # this module: every window on its own, crossfaded over the shared rows
    inpaint = "inpaint"  # ``inpaint``: each window inpainted after the previous one's last rows


#: The join a take gets when none is asked for (module doc: why).
DEFAULT_JOIN = Join.blend


def check_overlap(overlap: int | None, window: int) -> int:
    """``overlap`` in ``0 .. window - 1`` (a ValueError line otherwise); None: the default part of the window."""
    if overlap is None:
        return int(window * DEFAULT_OVERLAP_PART)
    if not 0 <= overlap < window:
        raise ValueError(f"--overlap must be from 0 to {window - 1} (the model's window is {window} frames), "
                         f"got {overlap}")
    return overlap


def overlapping_starts(num_rows: int, window: int, overlap: int) -> list[int]:
    """The first row of every window: the fewest windows of ``window`` rows whose neighbours share
    at least ``overlap`` rows, spread evenly from row 0 to the last row. ``num_rows >= window``."""
    if num_rows <= window:
        return [0]
    stride = window - overlap
    count = 1 + math.ceil((num_rows - window) / stride)
    return [round(k * (num_rows - window) / (count - 1)) for k in range(count)]


def window_weights(starts: list[int], k: int, window: int) -> torch.Tensor:
    """(window,) float64 weight of window ``k``'s rows: a ramp from 0 to 1 over the rows it shares
    with the window before it, from 1 to 0 over those it shares with the window after it."""
    rows = torch.arange(window, dtype=torch.float64) + 0.5  # the ramp's middle of each row
    weight = torch.ones(window, dtype=torch.float64)
    if k > 0:
        shared = starts[k - 1] + window - starts[k]
        weight = torch.minimum(weight, rows / shared)
    if k + 1 < len(starts):
        shared = starts[k] + window - starts[k + 1]
        weight = torch.minimum(weight, (window - rows) / shared)
    return weight


def blend_rot6d(weighted_sum: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """(F, 132) sum of weight x 6D, (F,) sum of weights -> (F, 132) the weighted mean, each joint's
    6D made a rotation's again (Gram-Schmidt: ``rot6d_to_matrix``)."""
    mean = (weighted_sum / weight[:, None]).unflatten(-1, (NUM_JOINTS, ROT6D_DIM))  # (F, 22, 6)
    return matrix_to_rot6d(rot6d_to_matrix(mean)).flatten(-2)  # (F, 132)


def blended_pieces(predictor, read_rows: RowReader, num_rows: int, window: int, overlap: int,
                   batch_size: int) -> Iterator[tuple[int, torch.Tensor]]:
    """(first row, (F, 132) float64 blended 6D of rows first .. first + F - 1), in order, covering
    rows 0 .. num_rows - 1 once. ``read_rows(lo, hi)`` -> (hi - lo, 54); ``num_rows >= window``."""
    starts = overlapping_starts(num_rows, window, overlap)
    done = 0  # rows before this are out
    weighted = torch.zeros(0, NUM_JOINTS * ROT6D_DIM, dtype=torch.float64)  # rows done .. done + len
    weights = torch.zeros(0, dtype=torch.float64)
    for first in range(0, len(starts), batch_size):
        group = range(first, min(first + batch_size, len(starts)))
        lo, hi = starts[group[0]], starts[group[-1]] + window
        rows = read_rows(lo, hi)  # (hi - lo, 54)
        batch = torch.stack([rows[starts[k] - lo : starts[k] - lo + window] for k in group]).float()  # (B, N, 54)
        output = predictor(batch).double()  # (B, N, 132)
        grow = hi - done - weights.shape[0]
        weighted = torch.cat([weighted, weighted.new_zeros(grow, weighted.shape[1])])
        weights = torch.cat([weights, weights.new_zeros(grow)])
        for k, out in zip(group, output):
            w = window_weights(starts, k, window)  # (N,)
            at = slice(starts[k] - done, starts[k] - done + window)
            weighted[at] += w[:, None] * out
            weights[at] += w
        # Rows before the next window's first are final; the rest wait for it.
        final = (starts[group[-1] + 1] if group[-1] + 1 < len(starts) else num_rows) - done
        yield done, blend_rot6d(weighted[:final], weights[:final])
        weighted, weights, done = weighted[final:], weights[final:], done + final
