"""Optuna pruning from inside ``fit``: a small Lightning callback of our own.

Optuna's Lightning integration has broken across Lightning releases; this needs only
two Lightning facts that have held for years: ``on_train_epoch_end`` runs callbacks in
order (``fit`` puts this one after the HAD validation callback), and ``pl_module.log``
values are in ``trainer.callback_metrics`` by then.
"""

from __future__ import annotations

import lightning as L
import optuna

from ..training.callbacks import ProtocolValidation


class OptunaPruning(L.Callback):
    """After each validation of the HAD callback, report ``monitor`` (e.g. ``val/had/mpjpe``)
    to the trial at step = epoch, and stop the run with ``optuna.TrialPruned`` if the
    study's pruner says so."""

    def __init__(self, trial: optuna.Trial, monitor: str) -> None:
        self.trial = trial
        self.monitor = monitor
        self.reported: list[tuple[int, float]] = []

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        validation = next((c for c in trainer.callbacks if isinstance(c, ProtocolValidation)), None)
        ran_now = validation is not None and validation.history and validation.history[-1]["epoch"] == trainer.current_epoch
        if not ran_now or self.monitor not in trainer.callback_metrics:
            return  # no validation this epoch: nothing new to report
        epoch = trainer.current_epoch
        value = float(trainer.callback_metrics[self.monitor])
        self.trial.report(value, step=epoch)
        self.reported.append((epoch, value))
        if self.trial.should_prune():
            raise optuna.TrialPruned(f"{self.monitor} = {value:.4g} at epoch {epoch}")
