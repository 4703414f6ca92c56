"""The HAD validation callback: the protocol's evaluation loop every k epochs."""

from __future__ import annotations

import json
import math
from pathlib import Path

import lightning as L
import torch

from ..evaluation import evaluate
from ..metrics import METRIC_KEYS


def evaluate_sharded(module, name: str, sequences: list, offsets: torch.Tensor, window: int, batch_windows: int,
                     trainer: L.Trainer | None = None) -> dict[str, float]:
    """Protocol means of method ``name`` over ``sequences``, split across processes.

    Each process scores every world_size-th take; the per-take values are summed over
    processes before dividing, so the result equals the single-process mean exactly.
    """
    rank, world = (trainer.global_rank, trainer.world_size) if trainer is not None else (0, 1)
    shard = sequences[rank::world]
    sums = torch.zeros(len(METRIC_KEYS) + 1, dtype=torch.float64)
    if shard:
        result = evaluate(module.predictor(name), shard, offsets, window=window, batch_size=batch_windows, method=name)
        for values in result.per_sequence.values():
            sums[:-1] += torch.tensor([values[k] for k in METRIC_KEYS], dtype=torch.float64)
        sums[-1] = len(result.per_sequence)
    if trainer is not None and world > 1:
        sums = trainer.strategy.reduce(sums.to(module.device), reduce_op="sum").cpu()
    count = float(sums[-1])
    return {k: (float(sums[i]) / count if count else math.nan) for i, k in enumerate(METRIC_KEYS)}


class ProtocolValidation(L.Callback):
    """Every ``every_n_epochs`` (and at the last epoch), score HAD and each network alone
    on the val takes with the protocol loop, and log ``val/<method>/<metric>``."""

    def __init__(self, sequences: list, offsets: torch.Tensor, window: int, every_n_epochs: int = 1,
                 batch_windows: int = 64, methods: list[str] | None = None, history_file: str | Path | None = None) -> None:
        self.sequences = sequences
        self.offsets = offsets
        self.window = window
        self.every_n_epochs = max(1, every_n_epochs)
        self.batch_windows = batch_windows
        self.methods = methods
        self.history: list[dict] = []
        # One JSON line per validation, appended (so it survives a resume): val_history.jsonl.
        self.history_file = Path(history_file) if history_file else None

    def _due(self, trainer: L.Trainer) -> bool:
        epoch = trainer.current_epoch + 1
        last = trainer.max_epochs is not None and epoch >= trainer.max_epochs
        return epoch % self.every_n_epochs == 0 or last

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if not self._due(trainer):
            return
        was_training = pl_module.training
        pl_module.eval()
        record = {"epoch": trainer.current_epoch}
        with torch.inference_mode(), torch.autocast("cpu", enabled=False):
            for name in self.methods or pl_module.method_names(ablations=False):
                means = evaluate_sharded(pl_module, name, self.sequences, self.offsets, self.window,
                                         self.batch_windows, trainer)
                record[name] = means
                for key, value in means.items():
                    pl_module.log(f"val/{name}/{key}", value, prog_bar=(key == "mpjpe" and name == self.primary(pl_module)))
        self.history.append(record)
        if self.history_file is not None and trainer.is_global_zero:
            with open(self.history_file, "a") as f:
                f.write(json.dumps(record) + "\n")
        pl_module.train(was_training)

    @staticmethod
    def primary(pl_module) -> str:
        """The method whose val MPJPE picks the best checkpoint: HAD for the pair."""
        return pl_module.method_names()[0]
