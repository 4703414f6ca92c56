"""Resuming a killed ``fit``: ``last.ckpt`` as it goes, the same batches after, one history.

- ``ResumeCheckpoint`` writes ``checkpoints/last.ckpt`` at every epoch's end and every
  ``train.checkpoint_every_n_steps`` steps (atomically: a kill during the write leaves the
  previous one), with the global RNG state, after flushing the loggers.
- ``ResumableLoader`` gives Lightning the stateful-loader interface, so a fit resumed from a
  mid-epoch checkpoint draws that epoch's crops and skips the batches it already trained
  on: its steps are exactly those of an uninterrupted run.
- ``ResumePoint`` / ``trim_history`` / ``HistoryCSVLogger``: on resume, the run's
  ``val_history.jsonl`` and ``logs/metrics.csv`` keep what was written up to the
  checkpoint's step and drop what the killed process wrote after it (it is trained again),
  so they read as one history without duplicates.
"""

from __future__ import annotations

import csv
import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

import lightning as L
import torch
from lightning.pytorch.callbacks import Checkpoint
from lightning.pytorch.loggers import CSVLogger
from lightning.pytorch.loggers.csv_logs import ExperimentWriter
from lightning.pytorch.loggers.logger import rank_zero_experiment
from torch.utils.data import DataLoader, Sampler

from ..inference.checkpoints import LAST
from .datamodule import MotionDataModule


@dataclass(frozen=True)
class ResumePoint:
    """Where a checkpoint stands: the epoch it is in (or just ended) and the optimiser steps done."""

    epoch: int
    global_step: int

    @classmethod
    def read(cls, checkpoint: str | Path) -> ResumePoint:
        ckpt = torch.load(str(checkpoint), map_location="cpu", weights_only=True)
        return cls(epoch=int(ckpt["epoch"]), global_step=int(ckpt["global_step"]))


class ResumeCheckpoint(Checkpoint):
    """``last.ckpt`` at every epoch's end and, with ``every_n_steps`` > 0, every that many steps.

    A ``Checkpoint`` subclass, so Lightning runs it after the other callbacks (the best
    checkpoint's state it stores is the newest). Also stores the torch RNG state, restored on
    resume, so anything drawing from it (dropout) continues as it would have.
    """

    def __init__(self, dirpath: str | Path, every_n_steps: int = 0) -> None:
        self.path = Path(dirpath) / LAST
        self.every_n_steps = every_n_steps

    def _save(self, trainer: L.Trainer) -> None:
        for logger in trainer.loggers:
            logger.save()  # the log rows up to this step are on disk before the checkpoint is
        tmp = self.path.with_name(self.path.name + ".tmp")
        trainer.save_checkpoint(str(tmp), weights_only=False)  # all of it (said, so Lightning does not log it)
        if trainer.is_global_zero:
            os.replace(tmp, self.path)
        trainer.strategy.barrier()

    def on_train_batch_end(self, trainer: L.Trainer, pl_module, outputs, batch, batch_idx: int) -> None:
        last_of_epoch = batch_idx + 1 >= trainer.num_training_batches  # the epoch's end saves it
        if self.every_n_steps and trainer.global_step % self.every_n_steps == 0 and not last_of_epoch:
            self._save(trainer)

    def on_train_epoch_end(self, trainer: L.Trainer, pl_module) -> None:
        self._save(trainer)

    def state_dict(self) -> dict[str, Any]:
        state = {"torch_rng": torch.get_rng_state()}
        if torch.cuda.is_available() and torch.cuda.is_initialized():
            state["cuda_rng"] = torch.cuda.get_rng_state_all()
        return state

    def on_load_checkpoint(self, trainer: L.Trainer, pl_module, checkpoint: dict[str, Any]) -> None:
        close_ended_epoch(checkpoint)

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        if "torch_rng" in state_dict:
            torch.set_rng_state(state_dict["torch_rng"])
        if "cuda_rng" in state_dict and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(state_dict["cuda_rng"])


def close_ended_epoch(checkpoint: dict[str, Any]) -> None:
    """Mark the epoch of a checkpoint saved at an epoch's end as completed (in place).

    Lightning saves at ``on_train_epoch_end`` before it counts the epoch completed. A fit
    bounded by epochs completes it on restore; one bounded by ``max_steps`` (a cooldown
    branch) restarts that epoch instead and trains one more batch of it: not the steps of
    an uninterrupted fit. Completing it here makes both start the next epoch.
    """
    loop = checkpoint.get("loops", {}).get("fit_loop", {})
    progress = loop.get("epoch_progress")
    if not progress:
        return
    ended = [progress[part] for part in ("total", "current")
             if progress[part]["ready"] == progress[part]["started"] == progress[part]["processed"]
             == progress[part]["completed"] + 1]
    for p in ended:
        p["completed"] = p["processed"]
    batches = loop.get("epoch_loop.batch_progress")
    if ended and batches:  # the next epoch starts with none of its batches done
        batches["current"] = {key: 0 for key in batches["current"]}
        batches["is_last_batch"] = False


class _SkipBatches(Sampler):
    """A batch sampler that leaves out the first ``skip`` batches of its next pass (then none)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.skip = 0

    def __iter__(self) -> Iterator[list[int]]:
        skip, self.skip = self.skip, 0
        for i, indices in enumerate(self.inner):
            if i >= skip:
                yield indices

    def __len__(self) -> int:
        return len(self.inner)  # the epoch's length, as an uninterrupted run counts it


class ResumableLoader(DataLoader):
    """The training loader, resumable mid-epoch (Lightning calls ``state_dict`` when it saves
    a checkpoint and ``load_state_dict`` when it restarts inside an epoch)."""

    @classmethod
    def wrap(cls, loader: DataLoader) -> ResumableLoader:
        wrapped = cls(loader.dataset, batch_sampler=_SkipBatches(loader.batch_sampler), num_workers=loader.num_workers,
                      collate_fn=loader.collate_fn, pin_memory=loader.pin_memory,
                      persistent_workers=loader.persistent_workers, worker_init_fn=loader.worker_init_fn)
        wrapped.served = 0
        return wrapped

    def __iter__(self):
        self.served = self.batch_sampler.skip
        for batch in super().__iter__():
            self.served += 1
            yield batch

    def state_dict(self) -> dict[str, int]:
        return {"epoch": int(getattr(self.dataset, "epoch", 0)), "served": int(self.served)}

    def load_state_dict(self, state: dict[str, int]) -> None:
        if state.get("served", 0) >= len(self.batch_sampler):
            return  # saved at the epoch's end: the next epoch starts from its beginning
        if hasattr(self.dataset, "set_epoch"):
            self.dataset.set_epoch(state["epoch"])  # a mid-epoch restart does not call on_train_epoch_start
        self.batch_sampler.skip = int(state["served"])


class ResumableDataModule(MotionDataModule):
    """``MotionDataModule`` whose training loader is a ``ResumableLoader``."""

    def train_dataloader(self) -> ResumableLoader:
        return ResumableLoader.wrap(super().train_dataloader())


def trim_history(path: Path, until: ResumePoint | None) -> None:
    """Keep the validation records of ``path`` (JSON lines) up to ``until``'s step; none if None."""
    if not path.exists():
        return
    if until is None:
        path.unlink()
        return
    kept = []
    for line in path.read_text().splitlines():
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue  # a line cut by the kill
        step = record.get("step")
        if (record["epoch"] < until.epoch) if step is None else (step <= until.global_step):
            kept.append(line)
    path.write_text("".join(line + "\n" for line in kept))


class _HistoryWriter(ExperimentWriter):
    """Lightning's CSV writer, which on a resume keeps the earlier rows instead of deleting the file.

    Lightning logs batch k's rows at step k - 1 (the optimiser steps done before it), and an
    epoch's own rows at its last batch's step: the checkpoint of global step g has every row
    of a step < g behind it, and the rows at g and after are of batches the resumed fit trains
    (and logs) again. So the rows kept are those of steps < g.
    """

    def __init__(self, log_dir: str, keep_until_step: int | None) -> None:
        self._keep_until_step = keep_until_step
        super().__init__(log_dir)

    def _check_log_dir_exists(self) -> None:
        if self._keep_until_step is None or not os.path.isfile(self.metrics_file_path):
            return super()._check_log_dir_exists()
        with open(self.metrics_file_path, newline="") as f:
            reader = csv.DictReader(f)
            fields = sorted(reader.fieldnames or [])  # Lightning's own column order
            rows = [r for r in reader if r.get("step", "").isdigit() and int(r["step"]) < self._keep_until_step]
        with open(self.metrics_file_path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields)
            writer.writeheader()
            writer.writerows(rows)
        self.metrics_keys = fields

    def _rewrite_with_new_header(self, fieldnames: list[str]) -> None:
        """Lightning's rewrite, with the file's own columns kept in the header too: a row it holds
        is never dropped for a column this writer has not logged (yet)."""
        with open(self.metrics_file_path, newline="") as f:
            reader = csv.DictReader(f)
            rows = list(reader)
            self.metrics_keys = sorted(set(fieldnames) | set(reader.fieldnames or []))
        with open(self.metrics_file_path, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=self.metrics_keys)
            writer.writeheader()
            writer.writerows(rows)


class HistoryCSVLogger(CSVLogger):
    """``CSVLogger`` into ``logs/metrics.csv`` that continues the file on a resume.

    Only rank 0 writes (and trims) the file, as Lightning's own: the writer of a second DDP
    process trimming it too raced rank 0's rows and killed a resumed 2-process fit.
    """

    def __init__(self, save_dir: str, keep_until_step: int | None = None, **kwargs) -> None:
        super().__init__(save_dir=save_dir, **kwargs)
        self._keep_until_step = keep_until_step

    @property
    @rank_zero_experiment
    def experiment(self) -> ExperimentWriter:
        if self._experiment is None:
            self._fs.makedirs(self.root_dir, exist_ok=True)
            self._experiment = _HistoryWriter(self.log_dir, self._keep_until_step)
        return self._experiment
