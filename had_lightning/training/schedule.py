"""The learning rate over a fit: warmup, a constant phase, a linear cooldown (WSD).

``lr(step) = train.optim.lr * lr_factor(step, total, warmup, cooldown)`` for the optimiser
step ``step`` (0-based) of a fit of ``total`` steps:

    warmup:   (step + 1) / warmup                      for step < warmup
    stable:   1
    cooldown: (total - step) / cooldown                for step >= total - cooldown  (1 -> 1/cooldown)

The factor is a function of the global step alone, set before each optimiser step
(``WarmupStableDecay``), so a fit resumed from ``last.ckpt``, or a cooldown branched from a
step checkpoint of a constant-lr fit (``train.branch_from``), takes exactly the steps of a
fresh fit with this schedule: no scheduler state to restore. Budgets from one long fit: its
``step_NNNNNN.ckpt`` at S steps branched with ``train.max_steps = S + C`` and
``train.optim.cooldown_steps = C`` (``cooldown_for``: C = 15 % of S) is a fit of S + C steps
annealed over its last C.
"""

from __future__ import annotations

import lightning as L

#: The cooldown's share of the constant phase when branching a budget (issue 23: 10-20 %).
COOLDOWN_SHARE = 0.15


def lr_factor(step: int, total: int, warmup: int = 0, cooldown: int = 0) -> float:
    """The multiplier of the base lr at optimiser step ``step`` (0-based) of ``total``."""
    factor = 1.0
    if warmup and step < warmup:
        factor = (step + 1) / warmup
    start = total - cooldown
    if cooldown and step >= start:
        factor = min(factor, max(total - step, 1) / cooldown)
    return factor


def cooldown_for(steps: int, share: float = COOLDOWN_SHARE) -> int:
    """The cooldown steps that anneal a constant-lr budget of ``steps`` (at least 1)."""
    return max(1, round(share * steps))


class WarmupStableDecay(L.Callback):
    """Sets every param group's lr to ``base * lr_factor(global_step, ...)`` before each step."""

    def __init__(self, base_lr: float, warmup: int, cooldown: int) -> None:
        self.base_lr, self.warmup, self.cooldown = base_lr, warmup, cooldown

    def on_train_batch_start(self, trainer: L.Trainer, pl_module, batch, batch_idx: int) -> None:
        total = trainer.max_steps if trainer.max_steps > 0 else int(trainer.estimated_stepping_batches)
        lr = self.base_lr * lr_factor(trainer.global_step, total, self.warmup, self.cooldown)
        for optimizer in trainer.optimizers:
            for group in optimizer.param_groups:
                group["lr"] = lr
        pl_module.log("train/lr", lr, on_step=True, on_epoch=False, batch_size=1)
