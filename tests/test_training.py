"""fit / test end to end on the real bundled data, with the real configs shrunk for the CPU."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from had_lightning.cli import main as cli_main
from had_lightning.config import ConfigError, load_config
from had_lightning.metrics import METRIC_KEYS

REPO = Path(__file__).resolve().parents[1]


def tiny(cache: Path, run_dir: Path, *extra: str) -> list[str]:
    """Overrides that shrink the default config to seconds on 2 cores."""
    return [
        f"data.cache_dir={cache}", f"run_dir={run_dir}", "data.auto_prepare=false",
        "data.window=48", "data.batch_size=16", "data.samples_per_epoch=64",
        "han.latent_dim=32", "han.ife_blocks=1", "han.hmr_dim=16", "han.tfp_scales=[2,4]",
        "agrol.latent_dim=32", "agrol.num_blocks=2",
        "avatarposer.embed_dim=32", "avatarposer.ffn_dim=64", "avatarposer.head_hidden=32", "avatarposer.num_layers=1",
        "train.max_epochs=2", "eval.every_n_epochs=1", "eval.max_sequences=2", "eval.batch_windows=32",
        "trainer.enable_progress_bar=false", "trainer.log_every_n_steps=1", *extra,
    ]


def run_fit(overrides: list[str]) -> Path:
    from had_lightning.training.run import fit

    return fit(load_config([], overrides))


def val_metric(run_dir: Path, key: str) -> list[float]:
    """Every logged value of ``val/<method>/<metric>``, from the run's val_history.jsonl."""
    _, method, metric = key.split("/")
    lines = (run_dir / "val_history.jsonl").read_text().splitlines()
    return [json.loads(line)[method][metric] for line in lines]


@pytest.fixture(scope="module")
def had_run(prepared_cache, tmp_path_factory) -> Path:
    return run_fit(tiny(prepared_cache, tmp_path_factory.mktemp("had")))


def test_fit_writes_run_folder_and_logs_every_method(had_run):
    csv_log = (had_run / "logs" / "metrics.csv").read_text()
    assert "val/had/mpjpe" in csv_log and "train/han_ap/coarse" in csv_log
    assert (had_run / "config.yaml").exists()
    assert (had_run / "checkpoints" / "best.ckpt").exists() and (had_run / "checkpoints" / "last.ckpt").exists()
    for method in ("had", "han_sp", "han_ap"):
        for key in ("mpjpe", "jitter", "mpjre"):
            values = val_metric(had_run, f"val/{method}/{key}")
            assert len(values) == 2 and all(math.isfinite(v) and v > 0 for v in values), (method, key, values)
    table = (had_run / "val_metrics.md").read_text()
    assert "| had |" in table and "| mean pose |" in table and "| GT |" in table


def test_test_command_writes_protocol_metrics(had_run, prepared_cache):
    assert cli_main(["test", "--run", str(had_run)]) == 0
    metrics = json.loads((had_run / "metrics.json").read_text())
    assert set(metrics) == {"had", "han_sp", "han_ap", "pmr_only", "amr_only", "mean pose", "GT"}
    for method, values in metrics.items():
        assert list(values) == list(METRIC_KEYS), method
    gt = metrics["GT"]
    assert all(gt[k] == 0 for k in METRIC_KEYS if "jitter" not in k)
    assert gt["jitter"] == pytest.approx(metrics["had"]["gt_jitter"])
    assert "| had |" in (had_run / "metrics.md").read_text()


def test_same_seed_same_numbers(had_run, prepared_cache, tmp_path):
    again = run_fit(tiny(prepared_cache, tmp_path / "again"))
    for key in ("val/had/mpjpe", "val/han_ap/jitter", "val/han_sp/mpjre"):
        assert val_metric(again, key) == val_metric(had_run, key)


def test_checkpoint_of_another_config_fails_clearly(had_run, tmp_path, capsys):
    from had_lightning.training.run import load_module

    ckpt = torch.load(had_run / "checkpoints" / "best.ckpt", weights_only=True)
    ckpt["hyper_parameters"]["config"]["han"]["latent_width"] = ckpt["hyper_parameters"]["config"]["han"].pop("latent_dim")
    bad = tmp_path / "renamed.ckpt"
    torch.save(ckpt, bad)
    with pytest.raises(ConfigError, match="latent_width"):
        load_module(bad)
    assert cli_main(["test", "--ckpt", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and "latent_width" in err[0]


@pytest.mark.parametrize("method", ["agrol", "agrol_mlp", "avatarposer"])
def test_baselines_train_and_validate(method, prepared_cache, tmp_path):
    run = run_fit(tiny(prepared_cache, tmp_path, f"experiment={method}", "train.max_epochs=1",
                       "data.batch_size=16", "train.optim.decay_every=0"))
    values = val_metric(run, f"val/{method}/mpjpe")
    assert len(values) == 1 and math.isfinite(values[0])


def _fit_subprocess(overrides: list[str]) -> subprocess.Popen:
    env = dict(os.environ, WANDB_MODE="disabled", WANDB_SILENT="true", PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "had_lightning", "fit", *overrides], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def test_resume_after_kill_ends_at_the_same_metrics(prepared_cache, tmp_path):
    # Long enough epochs (~seconds) that a kill just after the first last.ckpt lands mid-epoch.
    args = ["train.max_epochs=2", "data.samples_per_epoch=1024", "eval.every_n_epochs=2"]
    straight = run_fit(tiny(prepared_cache, tmp_path / "straight", *args))

    killed_dir = tmp_path / "killed"
    proc = _fit_subprocess(tiny(prepared_cache, killed_dir, *args))
    last = killed_dir / "checkpoints" / "last.ckpt"
    deadline = time.time() + 240
    while not last.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.3)  # into the next epoch
    assert proc.poll() is None, "the run ended before it could be killed mid-epoch"
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert not (killed_dir / "val_metrics.md").exists()

    resumed = _fit_subprocess(tiny(prepared_cache, killed_dir, *args))
    out, _ = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, out[-3000:]
    for key in ("val/had/mpjpe", "val/han_sp/jitter", "val/han_ap/mpjre"):
        assert val_metric(killed_dir, key)[-1] == pytest.approx(val_metric(straight, key)[-1], rel=1e-6), key


def test_ddp_on_two_cpu_processes_matches_single_process(prepared_cache, tmp_path):
    args = ["train.max_epochs=1", "data.samples_per_epoch=64", "train.precision=32-true"]
    single = run_fit(tiny(prepared_cache, tmp_path / "single", "data.batch_size=16", *args))
    proc = _fit_subprocess(tiny(prepared_cache, tmp_path / "ddp", "data.batch_size=8", "trainer.devices=2",
                                "trainer.strategy=ddp", *args))
    out, _ = proc.communicate(timeout=400)
    assert proc.returncode == 0, out[-3000:]
    ddp = tmp_path / "ddp"
    # Two processes with half the batch each see exactly the single process's samples and
    # noise, so the trained weights and the sharded validation agree up to float summation order.
    for key in ("val/had/mpjpe", "val/han_sp/mpjve", "val/han_ap/jitter"):
        assert val_metric(ddp, key)[-1] == pytest.approx(val_metric(single, key)[-1], rel=1e-3), key
