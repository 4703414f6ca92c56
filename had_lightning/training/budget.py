"""Checkpoints along one fit at fixed optimiser-step budgets, with the training time each took.

With a constant learning rate (every method's recipe here until its first decay step, far
beyond the CPU budgets) the weights after k steps of a long fit are those of a fit of k steps,
so one fit gives every budget of the budget curve (RESULTS.md, issue 13 §3):
``train.keep_every_n_steps=512`` keeps ``checkpoints/step_000512.ckpt`` (a full checkpoint:
weights, optimiser state and place in the data, so a cooldown can branch from it:
``train.branch_from``, schedule.py),
``step_001024.ckpt``, ... and appends ``{"step", "train_s"}`` to ``budgets.jsonl``.

``train_s`` is training time only: the time from each epoch's start to its last batch's end
(data loading, forward, backward, optimiser step), summed over epochs; the validation at an
epoch's end and the checkpoint writes there are not counted, so methods whose fits validate
differently compare on wall-clock fairly.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import lightning as L

BUDGET_LOG = "budgets.jsonl"


def budget_checkpoint_name(step: int) -> str:
    return f"step_{step:06d}.ckpt"


class BudgetCheckpoints(L.Callback):
    """Keep a full checkpoint every ``every_n_steps`` optimiser steps (0: none). With
    ``log_last`` (a fit that ends in a cooldown: an annealed budget point of its own) the last
    step is also logged, without a checkpoint of its own (``last.ckpt`` is it)."""

    def __init__(self, run_dir: str | Path, every_n_steps: int, log_last: bool = False) -> None:
        self.run_dir = Path(run_dir)
        self.every_n_steps = every_n_steps
        self.log_last = log_last
        self.train_s = 0.0  # training seconds so far (kept in the checkpoint: resumes go on counting)
        self._mark: float | None = None
        self._pending = False  # a budget reached at an epoch's last batch, kept at the epoch's end

    def on_train_epoch_start(self, trainer: L.Trainer, pl_module) -> None:
        self._mark = time.perf_counter()

    def on_train_batch_end(self, trainer: L.Trainer, pl_module, outputs, batch, batch_idx: int) -> None:
        now = time.perf_counter()
        if self._mark is not None:
            self.train_s += now - self._mark
        self._pending = self.every_n_steps and trainer.global_step % self.every_n_steps == 0
        if self._pending and batch_idx + 1 < trainer.num_training_batches:
            self._keep(trainer)
        self._mark = time.perf_counter()  # the checkpoint write above is not training time

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module) -> None:
        # A budget at an epoch's last batch is kept once the epoch has ended (as last.ckpt is):
        # a checkpoint from inside the last batch's end would restart that epoch when resumed.
        if self._pending:
            self._keep(trainer)

    def on_train_end(self, trainer: L.Trainer, pl_module) -> None:
        step = trainer.global_step
        if self.log_last and step > 0 and step not in {r["step"] for r in read_budgets(self.run_dir)}:
            self._log(trainer, step)

    def _keep(self, trainer: L.Trainer) -> None:
        self._pending = False
        step = trainer.global_step
        trainer.save_checkpoint(str(self.run_dir / "checkpoints" / budget_checkpoint_name(step)), weights_only=False)
        self._log(trainer, step)

    def _log(self, trainer: L.Trainer, step: int) -> None:
        if trainer.is_global_zero:
            with open(self.run_dir / BUDGET_LOG, "a") as f:
                f.write(json.dumps({"step": step, "train_s": round(self.train_s, 2)}, allow_nan=False) + "\n")

    def state_dict(self) -> dict[str, Any]:
        return {"train_s": self.train_s}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.train_s = float(state_dict.get("train_s", 0.0))


def read_budgets(run_dir: str | Path) -> list[dict]:
    """The ``{"step", "train_s"}`` records of a run's ``budgets.jsonl`` (last one per step)."""
    path = Path(run_dir) / BUDGET_LOG
    records: dict[int, dict] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut by a kill
            records[int(record["step"])] = record
    return [records[k] for k in sorted(records)]
