"""Finite or stopped (issue 24): a diverging fit stops in one line, and nothing is written with NaN.

Tiny fits on the real bundled data (2 epochs of 2 steps, last.ckpt at every step); the
divergence is real: an infinite learning rate, or one batch made NaN at step 3.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import lightning as L
import pytest
import torch

from had_lightning.cli import main as cli_main
from had_lightning.config import load_config
from had_lightning.training.run import fit
from test_training import tiny

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "pretrained" / "had_cmu" / "checkpoints" / "best.ckpt"
SMALL = ["train.max_epochs=2", "data.samples_per_epoch=32", "data.batch_size=16", "eval.every_n_epochs=2",
         "train.checkpoint_every_n_steps=1", "train.precision=32-true", "logger.kinds=[csv]"]


pytestmark = pytest.mark.usefixtures("one_thread")  # conftest.py


class NanBatch(L.Callback):
    """Makes the batch of optimiser step ``step`` (1-based) NaN; records the weights around it."""

    def __init__(self, step: int) -> None:
        self.step, self.before, self.after = step, None, None

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        if trainer.global_step + 1 == self.step:
            batch["sparse"].fill_(math.nan)
            self.before = {k: v.clone() for k, v in pl_module.state_dict().items()}

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        if trainer.global_step == self.step:
            self.after = {k: v.clone() for k, v in pl_module.state_dict().items()}


def _strict_json_files(run_dir: Path) -> None:
    """Every JSON / JSON-lines file of the run parses as strict JSON (no NaN, no Infinity)."""
    def refuse(name):
        raise AssertionError(f"{name} in a file of {run_dir}")

    for path in [*run_dir.rglob("*.json"), *run_dir.rglob("*.jsonl")]:
        for line in (path.read_text().splitlines() if path.suffix == ".jsonl" else [path.read_text()]):
            if line.strip():
                json.loads(line, parse_constant=refuse)


def _all_finite(ckpt: Path) -> bool:
    state = torch.load(ckpt, map_location="cpu", weights_only=True)["state_dict"]
    return all(torch.isfinite(v).all() for v in state.values() if v.is_floating_point())


def test_an_infinite_learning_rate_stops_the_fit_in_one_line_exit_1(prepared_cache, tmp_path, capsys):
    run = tmp_path / "inf"
    code = cli_main(["fit", *tiny(prepared_cache, run, *SMALL, "train.optim.lr=inf")])
    out, err = capsys.readouterr()
    errors = [line for line in err.splitlines() if line.startswith("error: ")]
    assert code == 1, err[-3000:]
    assert len(errors) == 1 and "Traceback" not in out + err, err[-3000:]
    assert "training diverged at step 1 (epoch 0)" in errors[0] and "weights are non-finite" in errors[0]
    assert "no checkpoint was written" in errors[0]
    assert not list((run / "checkpoints").glob("*.ckpt"))  # no checkpoint of a non-finite model
    assert not (run / "val_history.jsonl").exists() and not (run / "val_metrics.md").exists()
    _strict_json_files(run)


def test_a_nan_loss_stops_and_last_ckpt_stays_the_last_finite_one(prepared_cache, tmp_path):
    from had_lightning.training.finite import NonFiniteError

    run = tmp_path / "nan"
    with pytest.raises(NonFiniteError) as caught:
        fit(load_config([], tiny(prepared_cache, run, *SMALL)), callbacks=[NanBatch(step=3)])
    message = str(caught.value)
    assert len(message.splitlines()) == 1
    assert message.startswith("training diverged at step 3 (epoch 1): the loss is nan"), message
    assert f"{run / 'checkpoints' / 'last.ckpt'} holds step 2, the last finite one" in message
    last = run / "checkpoints" / "last.ckpt"
    assert torch.load(last, weights_only=True)["global_step"] == 2 and _all_finite(last)
    assert "nan" not in (run / "logs" / "metrics.csv").read_text().lower()
    _strict_json_files(run)


def test_skip_mode_skips_the_nan_batch_without_an_update_and_counts_it(prepared_cache, tmp_path, capsys):
    run = tmp_path / "skip"
    nan = NanBatch(step=3)
    fit(load_config([], tiny(prepared_cache, run, *SMALL, "train.on_nonfinite=skip")), callbacks=[nan])
    assert nan.before.keys() == nan.after.keys()
    assert all(torch.equal(nan.before[k], nan.after[k]) for k in nan.before)  # no optimiser update at step 3
    assert "warning: step 3: non-finite loss or gradient (loss nan), batch skipped (1 so far)" in capsys.readouterr().err
    with open(run / "logs" / "metrics.csv", newline="") as f:
        counts = {int(r["step"]): float(r["train/skipped_nonfinite"]) for r in csv.DictReader(f)
                  if r.get("train/skipped_nonfinite")}
    assert counts == {0: 0.0, 1: 0.0, 2: 1.0, 3: 1.0}  # logged at every step, as it stood after it
    history = [json.loads(line) for line in (run / "val_history.jsonl").read_text().splitlines()]
    assert [r["step"] for r in history] == [4] and all(math.isfinite(v) for v in history[0]["had"].values())
    assert _all_finite(run / "checkpoints" / "best.ckpt")
    _strict_json_files(run)


def _shipped_with(edit, path: Path) -> Path:
    ckpt = torch.load(SHIPPED, map_location="cpu", weights_only=True)
    edit(ckpt["state_dict"])
    torch.save(ckpt, path)
    return path


def test_test_refuses_a_checkpoint_with_non_finite_weights(prepared_cache, tmp_path, capsys):
    def poison(state):
        state[next(k for k in state if k.endswith("weight"))].view(-1)[:5] = math.nan

    bad = _shipped_with(poison, tmp_path / "diverged.ckpt")
    out = tmp_path / "out"
    assert cli_main(["test", "--ckpt", str(bad), "--cache", str(prepared_cache), "--out", str(out), "--quiet"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: checkpoint ") and "holds 5 non-finite values" in err[0]
    assert not out.exists()


def test_test_writes_no_table_when_the_scores_are_not_finite(prepared_cache, tmp_path, capsys, monkeypatch):
    """Finite weights whose output is NaN (e.g. an overflow): the scores are NaN, nothing is written."""
    from had_lightning.sweeps.subset import shortest_takes, subset_cache
    from had_lightning.training.module import MotionModule

    one_take = subset_cache(prepared_cache, tmp_path / "one", shortest_takes(prepared_cache, 1))
    monkeypatch.setattr(MotionModule, "predictor", lambda self, name, *a, **k: (
        lambda sparse: torch.full((*sparse.shape[:-1], 132), math.nan)))
    out = tmp_path / "out"
    code = cli_main(["test", "--ckpt", str(SHIPPED), "--cache", str(one_take), "--out", str(out), "--quiet",
                     "--method", "han_sp"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 1 and len(err) == 1, err
    assert err[0].startswith("error: test of ") and "han_sp mpjre is nan" in err[0] and "nothing was written" in err[0]
    assert not (out / "metrics.json").exists()
