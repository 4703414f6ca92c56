"""A resumed fit's ``logs/metrics.csv`` holds every step's rows once (issue 24).

The fit is killed (SIGKILL) as it starts step 8's batch, after step 7's rows were written and
after last.ckpt of step 6; the resumed run trains step 7 again. Every (step, column) value of
its log must be there once, and equal the uninterrupted run's (all columns, not only
``train/loss_step``: the epoch's rows and the validations too).
"""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
from collections import Counter
from pathlib import Path

import torch

from had_lightning.threads import torch_threads
from test_training import run_fit, tiny

REPO = Path(__file__).resolve().parents[1]

KILLED_AT_BATCH_START = """
import os, signal, sys
import lightning as L
import torch
from had_lightning.config import load_config
from had_lightning.training.run import fit

torch.set_num_threads(1)

class KillAt(L.Callback):
    def on_train_batch_start(self, trainer, *args):
        if trainer.global_step == int(sys.argv[1]):
            os.kill(os.getpid(), signal.SIGKILL)

fit(load_config([], sys.argv[2:]), callbacks=[KillAt()])
"""


def _cells(run_dir: Path) -> list[tuple[int, str, str]]:
    """(step, column, value) for every value of the run's metrics.csv (the epoch column aside)."""
    with open(run_dir / "logs" / "metrics.csv", newline="") as f:
        return [(int(row["step"]), key, value) for row in csv.DictReader(f) for key, value in row.items()
                if value != "" and key not in ("step", "epoch")]


def test_a_resumed_fit_logs_each_step_once(prepared_cache, tmp_path):
    args = ["train.max_epochs=2", "data.samples_per_epoch=64", "data.batch_size=16", "eval.every_n_epochs=1",
            "train.checkpoint_every_n_steps=2", "train.precision=32-true", "logger.kinds=[csv]"]
    killed = tmp_path / "killed"
    env = dict(os.environ, WANDB_MODE="disabled", PYTHONUNBUFFERED="1")
    proc = subprocess.run([sys.executable, "-c", KILLED_AT_BATCH_START, "7", *tiny(prepared_cache, killed, *args)],
                          cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == -signal.SIGKILL, proc.stderr[-3000:]
    assert torch.load(killed / "checkpoints" / "last.ckpt", weights_only=True)["global_step"] == 6
    assert 6 in {step for step, _, _ in _cells(killed)}  # step 7's batch (logged as step 6) was written
    with torch_threads(1):
        resumed = run_fit(tiny(prepared_cache, killed, *args))
        straight = run_fit(tiny(prepared_cache, tmp_path / "straight", *args))
    got, want = _cells(resumed), _cells(straight)
    twice = [cell for cell, n in Counter((step, key) for step, key, _ in got).items() if n > 1]
    assert not twice, twice
    assert sorted((s, k) for s, k, _ in got) == sorted((s, k) for s, k, _ in want)
    # The same numbers too (fp32, one thread: bit for bit), the resumed steps included, but for
    # the interrupted epoch's means (``*_epoch``): Lightning does not checkpoint the running sums
    # of ``on_epoch`` values, so after a mid-epoch resume they average that epoch's later batches.
    resumed_epoch = {s for s, k, _ in want if k.endswith("_epoch") and s >= 6}
    assert sorted(c for c in got if c[0] not in resumed_epoch or not c[1].endswith("_epoch")) == \
        sorted(c for c in want if c[0] not in resumed_epoch or not c[1].endswith("_epoch"))


def _write_log(path: Path, rows: list[dict[str, str]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=sorted({k for row in rows for k in row}))
        writer.writeheader()
        writer.writerows(rows)


def test_only_rank_zero_trims_and_writes_the_log(tmp_path, monkeypatch):
    """A 2-process fit's second process must not touch logs/metrics.csv: its writer trimming the
    file beside rank 0's killed a resumed DDP fit ("dict contains fields not in fieldnames")."""
    from lightning.pytorch.utilities.rank_zero import rank_zero_only

    from had_lightning.training.resume import HistoryCSVLogger

    log = tmp_path / "logs" / "metrics.csv"
    _write_log(log, [{"epoch": "0", "step": "3", "train/loss_step": "1.0"},
                     {"epoch": "0", "step": "9", "train/loss_step": "0.5", "val/had/mpjpe": "4.0"}])
    before = log.read_text()
    monkeypatch.setattr(rank_zero_only, "rank", 1)
    HistoryCSVLogger(save_dir=str(tmp_path), name="logs", version="", keep_until_step=5).experiment.log_metrics({"x": 1.0})
    assert log.read_text() == before
    monkeypatch.setattr(rank_zero_only, "rank", 0)
    HistoryCSVLogger(save_dir=str(tmp_path), name="logs", version="", keep_until_step=5).experiment
    assert [r["step"] for r in csv.DictReader(open(log, newline=""))] == ["3"]  # rank 0 trims: step 9 is trained again


def test_a_new_column_keeps_the_file_columns_this_writer_has_not_logged(tmp_path):
    """The header rewrite on a new column keeps the file's own columns (Lightning's rewrites with
    the writer's keys alone, and a row of the file with another column fails the write)."""
    from had_lightning.training.resume import HistoryCSVLogger

    log = tmp_path / "logs" / "metrics.csv"
    _write_log(log, [{"epoch": "0", "step": "3", "train/loss_step": "1.0", "val/had/mpjpe": "4.0"}])
    writer = HistoryCSVLogger(save_dir=str(tmp_path), name="logs", version="", keep_until_step=5).experiment
    writer.metrics_keys = ["epoch", "step", "train/loss_step"]  # a writer that knows fewer columns than the file
    writer.log_metrics({"epoch": 0, "train/loss_step": 0.9, "train/hand_step": 0.1}, step=5)
    writer.save()
    rows = list(csv.DictReader(open(log, newline="")))
    assert [(r["step"], r["val/had/mpjpe"], r["train/hand_step"]) for r in rows] == [("3", "4.0", ""), ("5", "", "0.1")]
