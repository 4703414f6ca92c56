"""The warmup-stable-decay schedule, cooldown branches from step checkpoints, and how many
processes ``fit`` trains in (trainer.devices=auto) with data.batch_size as the global batch."""

from __future__ import annotations

import csv
from pathlib import Path

import lightning as L
import pytest
import torch

from had_lightning.config import ConfigError, load_config
from had_lightning.threads import torch_threads
from had_lightning.training.budget import read_budgets
from had_lightning.training.run import check_batch, training_processes
from had_lightning.training.schedule import cooldown_for, lr_factor

from test_training import run_fit, tiny

# fp32 on one thread: "the same weights" can be asked bit for bit (as the resume test does).
EXACT = ["train.precision=32-true", "data.samples_per_epoch=64", "data.batch_size=16", "train.max_epochs=-1",
         "eval.every_n_epochs=100"]


def test_lr_factor_warmup_stable_cooldown_by_hand():
    # 10 steps, 2 of warmup, 4 of cooldown: (s+1)/2, then 1, then (10-s)/4 from s = 6.
    got = [lr_factor(s, total=10, warmup=2, cooldown=4) for s in range(10)]
    assert got == [0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.75, 0.5, 0.25]
    assert [lr_factor(s, 5) for s in range(5)] == [1.0] * 5  # constant by default
    assert cooldown_for(2048) == 307 and cooldown_for(3) == 1  # 15 %, at least one step


def _weights(run: Path, name: str = "last.ckpt") -> dict[str, torch.Tensor]:
    return torch.load(run / "checkpoints" / name, weights_only=True)["state_dict"]


def _logged_lr(run: Path) -> dict[int, float]:
    with open(run / "logs" / "metrics.csv", newline="") as f:
        return {int(r["step"]): float(r["train/lr"]) for r in csv.DictReader(f) if r.get("train/lr")}


def test_cooldown_branched_from_a_step_checkpoint_equals_a_fresh_run(prepared_cache, tmp_path):
    lr = 1e-3
    with torch_threads(1):
        long = run_fit(tiny(prepared_cache, tmp_path / "long", *EXACT, "train.max_steps=8",
                            "train.keep_every_n_steps=4", f"train.optim.lr={lr}"))
        step4 = long / "checkpoints" / "step_000004.ckpt"
        assert torch.load(step4, weights_only=True)["optimizer_states"]  # a full checkpoint: a branch can go on
        cool = ["train.max_steps=6", "train.optim.cooldown_steps=2", f"train.optim.lr={lr}"]
        branch = run_fit(tiny(prepared_cache, tmp_path / "branch", *EXACT, *cool, f"train.branch_from={step4}"))
        fresh = run_fit(tiny(prepared_cache, tmp_path / "fresh", *EXACT, *cool))
        constant = run_fit(tiny(prepared_cache, tmp_path / "constant", *EXACT, "train.max_steps=6",
                                f"train.optim.lr={lr}"))
    ours, theirs, flat = _weights(branch), _weights(fresh), _weights(constant)
    assert ours.keys() == theirs.keys() and all(torch.equal(ours[k], theirs[k]) for k in ours)
    # The cooldown did something: the last two steps at lr and lr/2 differ from a constant lr.
    assert max((ours[k].double() - flat[k].double()).abs().max().item() for k in ours) > 1e-6
    # Steps 4 and 5 of 6: factors (6-4)/2 = 1 and (6-5)/2 = 0.5; the branch logs only its own steps.
    assert _logged_lr(branch) == pytest.approx({4: lr, 5: lr / 2})
    assert _logged_lr(fresh) == pytest.approx({0: lr, 1: lr, 2: lr, 3: lr, 4: lr, 5: lr / 2})


def test_branch_refuses_weights_only_and_another_config(prepared_cache, tmp_path):
    from had_lightning.training.run import fit

    shipped = Path(__file__).resolve().parents[1] / "pretrained" / "had_cmu" / "checkpoints" / "best.ckpt"
    with pytest.raises(ConfigError, match="weights only|another config"):
        fit(load_config([], tiny(prepared_cache, tmp_path / "a", "train.max_steps=4", f"train.branch_from={shipped}")))
    with torch_threads(1):
        long = run_fit(tiny(prepared_cache, tmp_path / "long", *EXACT, "train.max_steps=4", "train.keep_every_n_steps=4"))
    step4 = long / "checkpoints" / "step_000004.ckpt"
    with pytest.raises(ConfigError, match=r"another config \(differs in: han.latent_dim"):
        fit(load_config([], tiny(prepared_cache, tmp_path / "b", *EXACT, "train.max_steps=6", "han.latent_dim=16",
                                 f"train.branch_from={step4}")))
    with pytest.raises(ConfigError, match="already at step 4"):
        fit(load_config([], tiny(prepared_cache, tmp_path / "c", *EXACT, "train.max_steps=4",
                                 f"train.branch_from={step4}")))
    assert not (tmp_path / "b").exists() and not (tmp_path / "c").exists()  # refused before writing


def test_devices_auto_is_two_processes_only_for_the_fit_command(monkeypatch):
    cfg = load_config()
    monkeypatch.setattr("os.cpu_count", lambda: 2)
    assert training_processes(cfg, launch=True) == (2, "ddp")
    assert training_processes(cfg, launch=False) == (1, "auto")  # sweeps, the API, tests: no re-launch
    monkeypatch.setattr("os.cpu_count", lambda: 1)
    assert training_processes(cfg, launch=True) == (1, "auto")
    assert training_processes(load_config([], ["trainer.devices=3"]), launch=True) == (3, "auto")
    check_batch(cfg, 2)  # 64 splits over 2
    with pytest.raises(ConfigError, match="'data.batch_size': 63 does not split over 2"):
        check_batch(load_config([], ["data.batch_size=63"]), 2)


@pytest.mark.parametrize("value", ["0", "-2", "[]", "true"])
def test_devices_out_of_range_is_one_config_line(value):
    with pytest.raises(ConfigError, match="config error at 'trainer.devices'") as err:
        load_config([], [f"trainer.devices={value}"])
    assert "\n" not in str(err.value)


def test_schedules_do_not_mix():
    with pytest.raises(ConfigError, match="two schedules"):
        load_config([], ["train.optim.cooldown_steps=10", "train.optim.decay_every=100"])
    with pytest.raises(ConfigError, match="two schedules"):  # the step decay fires inside the fit
        load_config([], ["train.optim.cooldown_steps=10", "train.optim.decay_every=100", "train.max_epochs=-1",
                         "train.max_steps=200"])
    # AGRoL's recipe decays at 225k steps: a cooldown branch ending long before is one schedule
    agrol = load_config([], ["experiment=agrol", "train.optim.cooldown_steps=307", "train.max_epochs=-1",
                             "train.max_steps=2355"]).train.optim
    assert (agrol.decay_every, agrol.cooldown_steps) == (225000, 307)
    with pytest.raises(ConfigError, match="branch needs train.max_steps"):
        load_config([], ["train.branch_from=x.ckpt"])


def test_cooldown_command_anneals_a_step_checkpoint_as_a_fresh_fit(prepared_cache, tmp_path):
    from had_lightning.cli import main

    with torch_threads(1):
        long = run_fit(tiny(prepared_cache, tmp_path / "long", *EXACT, "train.max_steps=4", "train.keep_every_n_steps=4"))
        # one process: the command's trainer.devices=auto would re-launch pytest as a DDP rank
        assert main(["cooldown", "--from", str(long / "checkpoints" / "step_000004.ckpt"), "--steps", "2",
                     "trainer.devices=1"]) == 0
        fresh = run_fit(tiny(prepared_cache, tmp_path / "fresh", *EXACT, "train.max_steps=6",
                             "train.optim.cooldown_steps=2"))
    branch = tmp_path / "long_cool_000004"  # beside the run, named for the step
    ours, theirs = _weights(branch), _weights(fresh)
    assert all(torch.equal(ours[k], theirs[k]) for k in ours)
    # The annealed fit is a budget point of its own: its last step is logged (no step
    # checkpoint of its own), its training clock going on from the branch point's.
    (start,), (end,) = read_budgets(long), read_budgets(branch)
    assert start["step"] == 4 and end["step"] == 6 and end["train_s"] > start["train_s"] > 0
    assert not list((branch / "checkpoints").glob("step_*.ckpt"))
    assert [r["step"] for r in read_budgets(fresh)] == [6]  # any fit that ends in a cooldown


class _KillAtStep(L.Callback):
    """Raises at the start of the batch after ``step`` optimiser steps: a job killed there."""

    def __init__(self, step: int):
        self.step = step

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        if trainer.global_step == self.step:
            raise RuntimeError("killed")


@pytest.mark.slow
def test_paper_experiment_trains_steps_on_the_cpu_and_resumes(prepared_cache, tmp_path):
    """experiment=paper (paper sizes, AGRoL's recipe) as a GPU job runs it, shrunk only in its
    batch and data: killed after its first step, the same command resumes it to the second."""
    import json

    from had_lightning.training.run import fit

    overrides = ["experiment=paper", f"data.cache_dir={prepared_cache}", "data.auto_prepare=false",
                 f"run_dir={tmp_path / 'paper'}", "data.batch_size=2", "data.samples_per_epoch=2", "data.num_workers=0",
                 "trainer.accelerator=cpu", "eval.max_sequences=1", "eval.every_n_epochs=1",
                 "trainer.enable_progress_bar=false", "train.compile=false", "train.max_steps=2"]
    cfg = load_config([], overrides)
    assert (cfg.han.latent_dim, cfg.data.window, cfg.data.batch_size) == (512, 196, 2)
    assert (cfg.train.optim.lr, cfg.train.optim.decay_every, cfg.train.checkpoint_every_n_steps) == (3e-4, 225000, 2000)
    with torch_threads(1):
        with pytest.raises(RuntimeError, match="killed"):
            fit(cfg, callbacks=[_KillAtStep(1)])
        run = tmp_path / "paper"
        assert torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)["global_step"] == 1
        fit(load_config([], overrides))
    assert torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)["global_step"] == 2
    steps = [json.loads(line)["step"] for line in (run / "val_history.jsonl").read_text().splitlines()]
    assert steps == [1, 2]
