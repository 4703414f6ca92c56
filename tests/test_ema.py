"""``train.ema_decay``: the average the checkpoints and the validation hold, step by step, and its resume."""

from __future__ import annotations

import json
import signal

import lightning as L
import pytest
import torch

from had_lightning.config import ConfigError, load_config
from had_lightning.threads import torch_threads
from had_lightning.training.ema import ema_decay
from test_training import _fit_subprocess, run_fit, run_fit_with, tiny

FP32 = ["train.precision=32-true", "train.max_epochs=1", "train.optim.lr=1e-3"]


class RawWeights(L.Callback):
    """The module's own weights after every optimiser step (copies, by name)."""

    def __init__(self) -> None:
        self.steps: list[dict[str, torch.Tensor]] = []

    def on_train_batch_end(self, trainer, pl_module, *args) -> None:
        self.steps.append({k: v.detach().clone() for k, v in pl_module.named_parameters()})


def test_the_average_follows_its_recurrence_and_is_what_checkpoints_and_validation_hold(prepared_cache, tmp_path):
    from had_lightning.evaluation import evaluate
    from had_lightning.data.dataset import MotionCache
    from had_lightning.training.run import load_module

    decay = 0.6  # the warm-up's (1 + n) / (10 + n) passes 0.6 at n = 13: both branches of min() are used
    raw = RawWeights()
    with torch_threads(1):
        run = run_fit_with(tiny(prepared_cache, tmp_path / "ema", *FP32, "data.samples_per_epoch=256",
                                f"train.ema_decay={decay}"), [raw])
    assert len(raw.steps) == 16
    expected = dict(raw.steps[0])  # the first update copies the weights
    for n, weights in enumerate(raw.steps[1:], start=1):
        d = ema_decay(decay, n)
        expected = {k: d * expected[k] + (1 - d) * w for k, w in weights.items()}
    assert ema_decay(decay, 1) == pytest.approx(2 / 11) and ema_decay(decay, 15) == decay
    last = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)
    for key, value in expected.items():
        torch.testing.assert_close(last["state_dict"][key], value, rtol=0, atol=1e-6)
        assert torch.equal(last["current_model_state"][key], raw.steps[-1][key])  # the raw weights ride along
    spread = max((raw.steps[-1][k] - v).abs().max().item() for k, v in expected.items())
    assert spread > 1e-4  # the average is not the last weights
    # Validation scored the average: the logged val MPJPE is the average's, not the raw weights'.
    module = load_module(run / "checkpoints" / "last.ckpt")
    cache = MotionCache(prepared_cache)
    val = cache.split_features("val")[:2]
    logged = json.loads((run / "val_history.jsonl").read_text().splitlines()[-1])["had"]["mpjpe"]

    def val_mpjpe():
        with torch_threads(1):  # as the fit validated
            return evaluate(module.predictor("had"), val, cache.offsets, window=48, batch_size=32).mean["mpjpe"]

    assert logged == pytest.approx(val_mpjpe(), rel=1e-9)
    module.load_state_dict(last["current_model_state"])
    assert abs(val_mpjpe() - logged) > 1e-4 * logged


def test_without_it_the_checkpoint_is_the_weights_themselves(prepared_cache, tmp_path):
    raw = RawWeights()
    with torch_threads(1):
        run = run_fit_with(tiny(prepared_cache, tmp_path / "plain", *FP32), [raw])
    last = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)
    assert "current_model_state" not in last
    assert all(torch.equal(last["state_dict"][k], v) for k, v in raw.steps[-1].items())


def test_a_killed_fit_with_the_average_resumes_to_the_unbroken_numbers(prepared_cache, tmp_path):
    # As test_training's resume test: fp32, one thread, killed at step 7 with last.ckpt at step 6.
    args = ["train.max_epochs=2", "eval.every_n_epochs=1", "train.checkpoint_every_n_steps=2",
            "train.precision=32-true", "train.ema_decay=0.9"]
    killed = tmp_path / "killed"
    proc = _fit_subprocess(tiny(prepared_cache, killed, *args), kill_at_step=7, threads=1)
    out, _ = proc.communicate(timeout=300)
    assert proc.returncode == -signal.SIGKILL, out[-3000:]
    with torch_threads(1):
        resumed = run_fit(tiny(prepared_cache, killed, *args))
        straight = run_fit(tiny(prepared_cache, tmp_path / "straight", *args))
    assert (resumed / "val_history.jsonl").read_text() == (straight / "val_history.jsonl").read_text()
    ours, theirs = (torch.load(r / "checkpoints" / "last.ckpt", weights_only=True) for r in (resumed, straight))
    for part in ("state_dict", "current_model_state", "averaging_state"):
        assert ours[part].keys() == theirs[part].keys()
        assert all(torch.equal(ours[part][k], theirs[part][k]) for k in ours[part]), part


@pytest.mark.parametrize("value", ["1.0", "-0.1"])
def test_a_decay_out_of_range_is_one_config_line(value):
    from had_lightning.config import validate

    with pytest.raises(ConfigError, match="train.ema_decay"):
        validate(load_config([], [f"train.ema_decay={value}"]))
