"""An exponential moving average of the weights (``train.ema_decay``; not in the paper).

The usual companion of a diffusion model (DDPM and its successors sample from an EMA of
the weights; issue 22 §3 lists it among the remedies for new motion). After the n-th
optimiser step the average A moves towards the weights W:

    A <- d A + (1 - d) W,    d = min(ema_decay, (1 + n) / (10 + n)),

the first update copying W (``AveragedModel``). The warm-up of d keeps the random
initialisation from weighing on a short fit: at 1024 steps with ``ema_decay`` 0.999 the
first 100 steps hold ~4e-4 of the average.

This is Lightning's ``WeightAveraging``: every checkpoint's ``state_dict`` is the average
(what ``test``, ``ship`` and the apps load), the raw weights are its ``current_model_state``
(what a resume or a cooldown branch trains on), and the module holds the average when the
fit ends. Lightning swaps the average in for its own validation loop, which ``fit`` does
not run: the protocol validation scores ``averaged(module)`` (``ProtocolValidation``), so
``best.ckpt`` is the best average. ``ema_decay`` 0 (the default) adds no callback at all.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import lightning as L
import torch
from lightning.pytorch.callbacks import WeightAveraging

#: d's warm-up: (1 + n) / (WARMUP + n) after n updates.
WARMUP = 10


def ema_decay(decay: float, updates: int | torch.Tensor) -> float | torch.Tensor:
    """The d of the update after ``updates`` earlier ones (module docstring)."""
    return torch.clamp((1 + updates) / (WARMUP + updates), max=decay) if isinstance(updates, torch.Tensor) \
        else min(decay, (1 + updates) / (WARMUP + updates))


class EMA(WeightAveraging):
    """``WeightAveraging`` with the warmed-up EMA of the module docstring, parameters only
    (the buffers are the normalisation and the skeleton: constants, kept as they are)."""

    def __init__(self, decay: float) -> None:
        if not 0.0 < decay < 1.0:
            raise ValueError(f"EMA decay {decay}: need 0 < decay < 1")
        self.decay = decay
        super().__init__(use_buffers=False, avg_fn=self._average)

    def _average(self, averaged: torch.Tensor, current: torch.Tensor, updates: torch.Tensor) -> torch.Tensor:
        d = ema_decay(self.decay, updates.to(averaged.dtype))
        return d * averaged + (1.0 - d) * current

    @contextmanager
    def averaged(self, pl_module: L.LightningModule) -> Iterator[None]:
        """The module holds the average inside the block, its own weights again after it."""
        if self._average_model is None:  # before fit's setup: nothing averaged yet
            yield
            return
        self._swap_models(pl_module)
        try:
            yield
        finally:
            self._swap_models(pl_module)
