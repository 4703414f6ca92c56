"""Finite or stopped: a diverging ``fit`` ends with one error line, never with NaN files.

``FiniteGuard`` checks, at every optimiser step, the loss and (after the update) the
weights; a non-finite value raises :class:`NonFiniteError`, whose ``str()`` is one line
naming the step and what ``checkpoints/last.ckpt`` still holds. The guard runs before the
checkpoint callbacks at each batch's end, so no checkpoint of a non-finite model is
written: ``last.ckpt`` stays the last finite one. With ``train.on_nonfinite=skip`` a batch
whose loss or gradients are non-finite gets no optimiser update (its gradients are
dropped, so Adam skips every parameter) and is counted in ``train/skipped_nonfinite``;
non-finite weights stop the fit in either mode (skipping cannot bring them back).

The checks cost one host sync per step (a fused norm of the weights and the loss flag; skip
mode adds one for the gradients). Under DDP each decision is reduced across processes, so
they all stop, or skip, together.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import lightning as L
import torch

from ..config import NonFinite


class NonFiniteError(ValueError):
    """Training or scoring met a NaN/inf; ``str()`` is one line (the CLI prints it as ``error:``)."""


def nonfinite_count(tensors) -> tuple[int, int]:
    """(non-finite elements, all elements) over ``tensors``."""
    bad = total = 0
    for t in tensors:
        bad += int((~torch.isfinite(t.detach())).sum())
        total += t.numel()
    return bad, total


def _all_finite(tensors: list[torch.Tensor]) -> torch.Tensor:
    """A 0-d bool tensor on the tensors' device (no host sync): every element finite.

    A fused norm per tensor; a norm can overflow to inf for huge finite values, so a False
    here is confirmed element by element (``nonfinite_count``) before anything stops.
    """
    tensors = [t.detach() for t in tensors if t.is_floating_point()]
    if not tensors:
        return torch.tensor(True)
    norms = torch._foreach_norm(tensors)
    return torch.isfinite(torch.stack([n.float() for n in norms])).all()


def kept_checkpoint(last: Path) -> str:
    """What ``last`` holds, in words, for the error line."""
    if not last.exists():
        return "no checkpoint was written"
    try:
        step = int(torch.load(str(last), map_location="cpu", weights_only=True)["global_step"])
    except Exception:  # noqa: BLE001 - only for the message
        return f"{last} is kept as it was"
    return f"{last} holds step {step}, the last finite one"


class FiniteGuard(L.Callback):
    """Stop (or skip the batch) on a non-finite loss, gradient or weight; see the module doc."""

    def __init__(self, mode: NonFinite | str = NonFinite.stop, last_checkpoint: str | Path | None = None) -> None:
        self.mode = NonFinite(mode)
        self.last = Path(last_checkpoint) if last_checkpoint else None
        self.skipped = 0  # batches skipped so far (kept in checkpoints: a resume goes on counting)
        self._loss_finite: torch.Tensor | None = None
        self._loss: torch.Tensor | None = None

    # ---- the loss, before backward ------------------------------------------------------
    def on_train_batch_start(self, trainer: L.Trainer, pl_module, batch, batch_idx: int) -> None:
        self._loss_finite, self._loss = None, None

    def on_before_backward(self, trainer: L.Trainer, pl_module, loss: torch.Tensor) -> None:
        self._loss = loss.detach()
        self._loss_finite = torch.isfinite(self._loss).all()  # no sync here

    # ---- skip: drop the gradients of a bad batch ------------------------------------------
    def on_before_optimizer_step(self, trainer: L.Trainer, pl_module, optimizer) -> None:
        if self.mode is not NonFinite.skip:
            return
        grads = [p.grad for group in optimizer.param_groups for p in group["params"] if p.grad is not None]
        loss_finite = self._loss_finite is None or bool(self._loss_finite)
        # (the count: a huge but finite gradient can overflow the fused norm)
        skip = not (loss_finite and (bool(_all_finite(grads)) or nonfinite_count(grads)[0] == 0))
        if trainer.world_size > 1:
            skip = trainer.strategy.reduce_boolean_decision(skip, all=False)  # every process skips, or none
        if not skip:
            return
        for group in optimizer.param_groups:  # Adam/AdamW update only parameters that have a gradient
            for p in group["params"]:
                p.grad = None
        self.skipped += 1
        if trainer.is_global_zero:
            print(f"warning: step {trainer.global_step + 1}: non-finite loss or gradient "
                  f"(loss {self._loss_value()}), batch skipped ({self.skipped} so far)", file=sys.stderr)

    # ---- after the update: the weights, before any checkpoint of this step -----------------
    def on_train_batch_end(self, trainer: L.Trainer, pl_module, outputs, batch, batch_idx: int) -> None:
        params = list(pl_module.parameters())
        ok = _all_finite(params)
        if self._loss_finite is not None and self.mode is NonFinite.stop:
            ok = ok & self._loss_finite.to(ok.device)
        bad, wrong, total = not bool(ok), 0, 0
        if bad:  # confirmed element by element: huge but finite weights can overflow the fused norm
            wrong, total = nonfinite_count(params)
            bad = wrong > 0 or (self.mode is NonFinite.stop and self._loss_finite is not None
                                and not bool(self._loss_finite))
        if trainer.world_size > 1:
            bad = trainer.strategy.reduce_boolean_decision(bad, all=False)  # one process's NaN stops all
        if self.mode is NonFinite.skip:
            pl_module.log("train/skipped_nonfinite", float(self.skipped), on_step=True, on_epoch=False,
                          batch_size=1)
        if bad:
            raise NonFiniteError(self.message(trainer, wrong, total))

    def message(self, trainer: L.Trainer, wrong: int, total: int) -> str:
        step = trainer.global_step
        loss_bad = self._loss_finite is not None and not bool(self._loss_finite)
        parts = [f"the loss is {self._loss_value()}"] if loss_bad else []
        if wrong:
            parts.append(f"{wrong:,} of {total:,} weights are non-finite after its update"
                         + ("" if loss_bad else f" (loss {self._loss_value()})"))
        what = " and ".join(parts) or "another process's loss is not finite"
        kept = kept_checkpoint(self.last) if self.last is not None else "no checkpoint of it was written"
        hint = "lower train.optim.lr" + ("" if self.mode is NonFinite.skip else
                                          ", or train.on_nonfinite=skip to skip such batches")
        return f"training diverged at step {step} (epoch {trainer.current_epoch}): {what}; {kept} ({hint})"

    def _loss_value(self) -> str:
        if self._loss is None:
            return "not computed"
        value = float(self._loss.float().mean()) if self._loss.numel() else math.nan
        return f"{value:.4g}"

    def state_dict(self) -> dict[str, Any]:
        return {"skipped": self.skipped}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.skipped = int(state_dict.get("skipped", 0))


def check_finite_metrics(metrics: dict[str, dict[str, float]], what: str) -> None:
    """One NonFiniteError line for the first NaN/inf in ``{method: {metric: value}}``."""
    for method, values in metrics.items():
        for key, value in values.items():
            if not math.isfinite(float(value)):
                raise NonFiniteError(f"{what}: {method} {key} is {value}: the model's output is not finite "
                                     "(a diverged checkpoint?); nothing was written")
