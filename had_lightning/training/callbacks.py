"""Callbacks of ``fit``: the protocol's validation every k epochs, and the training curve.

Also ``TakeProgress``, the per-take progress bar (stderr) that ``test`` and the
validation show while the protocol loop runs.
"""

from __future__ import annotations

import bisect
import json
import math
import os
import sys
from pathlib import Path
from contextlib import nullcontext
from typing import Any, Callable, ContextManager

import lightning as L
import torch

from ..evaluation import evaluate
from ..evaluation.loop import make_windows
from ..metrics import METRIC_KEYS
from .finite import check_finite_metrics


class TakeProgress:
    """A tqdm bar over takes for one method's pass of the protocol loop.

    ``wrap(predictor)`` counts the windows the loop sends (it plans them take by take), so
    the bar moves as each take's last window is predicted; nothing changes in what is scored.
    Disabled (a no-op) when ``enabled`` is False.
    """

    def __init__(self, sequences: list, window: int, desc: str, enabled: bool = True) -> None:
        self.enabled = enabled and bool(sequences)
        counts = [len(make_windows(int(s.sparse.shape[0]), window)) for s in sequences]
        self.ends = [sum(counts[: i + 1]) for i in range(len(counts))]  # windows done when take i is
        self.windows = 0
        self.bar = None
        if self.enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=len(sequences), desc=desc, unit="take", file=sys.stderr, leave=False,
                            dynamic_ncols=True)

    def wrap(self, predictor: Callable) -> Callable:
        if not self.enabled:
            return predictor

        def counted(sparse: torch.Tensor) -> torch.Tensor:
            out = predictor(sparse)  # (B, N, 132)
            self.windows += int(sparse.shape[0])
            self.bar.n = bisect.bisect_right(self.ends, self.windows)
            self.bar.refresh()
            return out

        return counted

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def evaluate_sharded(module, name: str, sequences: list, offsets: torch.Tensor, window: int, batch_windows: int,
                     trainer: L.Trainer | None = None, progress: bool = False) -> dict[str, float]:
    """Protocol means of method ``name`` over ``sequences``, split across processes.

    Each process scores every world_size-th take; the per-take values are summed over
    processes before dividing, so the result equals the single-process mean exactly.
    """
    rank, world = (trainer.global_rank, trainer.world_size) if trainer is not None else (0, 1)
    shard = sequences[rank::world]
    sums = torch.zeros(len(METRIC_KEYS) + 1, dtype=torch.float64)
    if shard:
        bar = TakeProgress(shard, window, f"val {name}", enabled=progress and rank == 0)
        try:
            result = evaluate(bar.wrap(module.predictor(name)), shard, offsets, window=window,
                              batch_size=batch_windows, method=name)
        finally:
            bar.close()
        for values in result.per_sequence.values():
            sums[:-1] += torch.tensor([values[k] for k in METRIC_KEYS], dtype=torch.float64)
        sums[-1] = len(result.per_sequence)
    if trainer is not None and world > 1:
        sums = trainer.strategy.reduce(sums.to(module.device), reduce_op="sum").cpu()
    count = float(sums[-1])
    return {k: (float(sums[i]) / count if count else math.nan) for i, k in enumerate(METRIC_KEYS)}


class ProtocolValidation(L.Callback):
    """Every ``every_n_epochs`` (and at the last epoch), score ``methods`` (None: HAD and each
    network alone) on the val takes with the protocol loop, and log ``val/<method>/<metric>``.

    Each validation is one JSON line ``{"epoch", "step", <method>: {metric: value}}`` in
    ``history_file`` (appended; ``resume.trim_history`` keeps it one history on a resume).
    ``progress``: a per-take bar on stderr while it runs. ``weights(module)``: a context in
    which the module holds the weights to score (``EMA.averaged``); None: its own.
    """

    def __init__(self, sequences: list, offsets: torch.Tensor, window: int, every_n_epochs: int = 1,
                 batch_windows: int = 64, methods: list[str] | None = None, history_file: str | Path | None = None,
                 progress: bool = False, weights: Callable[[L.LightningModule], ContextManager] | None = None) -> None:
        self.weights = weights
        self.sequences = sequences
        self.offsets = offsets
        self.window = window
        self.every_n_epochs = max(1, every_n_epochs)
        self.batch_windows = batch_windows
        self.methods = methods
        self.progress = progress
        self.history: list[dict] = []
        self.history_file = Path(history_file) if history_file else None

    def _due(self, trainer: L.Trainer) -> bool:
        epoch = trainer.current_epoch + 1
        last = (trainer.max_epochs is not None and 0 < trainer.max_epochs <= epoch) or \
            (trainer.max_steps > 0 and trainer.global_step >= trainer.max_steps)  # the fit ends after this epoch
        return epoch % self.every_n_epochs == 0 or last

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if not self._due(trainer):
            return
        was_training = pl_module.training
        pl_module.eval()
        record = {"epoch": trainer.current_epoch, "step": trainer.global_step}
        scored = self.weights(pl_module) if self.weights is not None else nullcontext()
        with scored, torch.inference_mode(), torch.autocast("cpu", enabled=False):
            for name in self.methods or pl_module.method_names(ablations=False):
                means = evaluate_sharded(pl_module, name, self.sequences, self.offsets, self.window,
                                         self.batch_windows, trainer, progress=self.progress)
                record[name] = means
                check_finite_metrics({name: means}, f"validation at step {trainer.global_step}")
                for key, value in means.items():
                    pl_module.log(f"val/{name}/{key}", value, prog_bar=(key == "mpjpe" and name == self.primary(pl_module)))
        self.history.append(record)
        if self.history_file is not None and trainer.is_global_zero:
            with open(self.history_file, "a") as f:
                f.write(json.dumps(record, allow_nan=False) + "\n")
        pl_module.train(was_training)

    @staticmethod
    def primary(pl_module) -> str:
        """The method whose val MPJPE picks the best checkpoint: HAD for the pair."""
        return pl_module.method_names()[0]


def read_history(path: Path) -> list[dict]:
    """The validation records of a run's ``val_history.jsonl`` (a line cut by a kill is skipped)."""
    records = []
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                records.append(json.loads(line))
            except json.JSONDecodeError:
                continue
    return records


class TrainingCurve(L.Callback):
    """``training_curve.png`` in the run folder: train loss, and val MPJPE and jitter of
    ``method``, against the optimiser step; redrawn after each validation and at the end.

    The loss is sampled every ``every_n_steps`` steps and kept in the callback's state, so a
    resumed run draws the whole curve.
    """

    def __init__(self, figure: str | Path, history_file: str | Path, method: str, every_n_steps: int = 10) -> None:
        self.figure = Path(figure)
        self.history_file = Path(history_file)
        self.method = method
        self.every_n_steps = max(1, every_n_steps)
        self.losses: list[list[float]] = []  # [step, train loss]

    def on_train_batch_end(self, trainer: L.Trainer, pl_module, outputs, batch, batch_idx: int) -> None:
        loss = outputs.get("loss") if isinstance(outputs, dict) else outputs
        if loss is not None and trainer.global_step % self.every_n_steps == 0:
            self.losses.append([trainer.global_step, float(loss.detach())])

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module) -> None:
        history = read_history(self.history_file)
        if trainer.is_global_zero and history and history[-1].get("step") == trainer.global_step:
            self.draw(history)

    def on_train_end(self, trainer: L.Trainer, pl_module) -> None:
        if trainer.is_global_zero:
            self.draw(read_history(self.history_file))

    def draw(self, history: list[dict]) -> Path:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        # A Figure on the Agg canvas, not pyplot: no global backend is chosen or changed.
        fig = Figure(figsize=(10, 3.6), layout="constrained")
        FigureCanvasAgg(fig)
        left, right = fig.subplots(1, 2)
        if self.losses:
            steps, values = zip(*self.losses)
            left.plot(steps, values, lw=1)
            left.set_yscale("log")
        left.set(xlabel="step", ylabel="train loss", title="training loss")
        records = [r for r in history if self.method in r]
        if records:
            steps = [r.get("step", r["epoch"]) for r in records]
            right.plot(steps, [r[self.method]["mpjpe"] for r in records], "o-", color="C0", label="MPJPE (cm)")
            right.set_ylabel("val MPJPE (cm)", color="C0")
            jitter = right.twinx()
            jitter.plot(steps, [r[self.method]["jitter"] for r in records], "s--", color="C1", label="jitter")
            jitter.set_ylabel("val jitter (10² m/s³)", color="C1")
        right.set(xlabel="step", title=f"validation ({self.method})")
        tmp = self.figure.with_name(self.figure.stem + ".tmp.png")
        fig.savefig(tmp, dpi=100)
        os.replace(tmp, self.figure)
        return self.figure

    def state_dict(self) -> dict[str, Any]:
        return {"losses": self.losses}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.losses = [list(p) for p in state_dict.get("losses", [])]
