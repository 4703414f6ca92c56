"""fit / test end to end on the real bundled data, with the real configs shrunk for the CPU."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import lightning as L
import pytest
import torch

from had_lightning.cli import main as cli_main
from had_lightning.config import ConfigError, load_config
from had_lightning.metrics import METRIC_KEYS
from had_lightning.threads import torch_threads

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
        "trainer.enable_progress_bar=false", "trainer.log_every_n_steps=1", "train.compile=false", *extra,
    ]


def run_fit(overrides: list[str]) -> Path:
    return run_fit_with(overrides, [])


def run_fit_with(overrides: list[str], callbacks: list) -> Path:
    from had_lightning.training.run import fit

    return fit(load_config([], overrides), callbacks=callbacks)


def val_metric(run_dir: Path, key: str) -> list[float]:
    """Every logged value of ``val/<method>/<metric>``, from the run's val_history.jsonl."""
    _, method, metric = key.split("/")
    lines = (run_dir / "val_history.jsonl").read_text().splitlines()
    return [json.loads(line)[method][metric] for line in lines]


@pytest.fixture(scope="module")
def had_run(prepared_cache, tmp_path_factory) -> Path:
    return run_fit(tiny(prepared_cache, tmp_path_factory.mktemp("had"), "eval.val_parts=true"))


def test_fit_writes_run_folder_and_logs_every_method(had_run):
    csv_log = (had_run / "logs" / "metrics.csv").read_text()
    assert "val/had/mpjpe" in csv_log and "train/han_ap/coarse" in csv_log
    assert (had_run / "config.yaml").exists()
    assert (had_run / "checkpoints" / "best.ckpt").exists() and (had_run / "checkpoints" / "last.ckpt").exists()
    for method in ("had", "han_sp", "han_ap"):
        for key in ("mpjpe", "jitter", "mpjre"):
            values = val_metric(had_run, f"val/{method}/{key}")
            assert len(values) == 2 and all(math.isfinite(v) and v > 0 for v in values), (method, key, values)
            assert values[0] != values[1], (method, key)  # the networks changed between the validations
    table = (had_run / "val_metrics.md").read_text()
    assert "| had |" in table and "| mean pose |" in table and "| GT |" in table
    history = [json.loads(line) for line in (had_run / "val_history.jsonl").read_text().splitlines()]
    assert [(r["epoch"], r["step"]) for r in history] == [(0, 4), (1, 8)]
    figure = had_run / "training_curve.png"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and figure.stat().st_size > 10_000


def test_config_yaml_and_checkpoint_hold_no_absolute_paths_of_the_project(had_run):
    import yaml

    from had_lightning.config import MOCAP_MARK, from_container

    saved = yaml.safe_load((had_run / "config.yaml").read_text())
    stored = torch.load(had_run / "checkpoints" / "best.ckpt", weights_only=True)["hyper_parameters"]["config"]
    for tree in (saved, stored):
        assert tree["data"]["sources"] == [MOCAP_MARK]  # the default sources: the mocap root
        split = tree["data"]["split"]
        assert split.startswith("configs/data/splits/")  # the default split file, relative to the project
        # tmp folders are outside the project: they stay absolute
        assert tree["run_dir"] == str(had_run) and Path(tree["data"]["cache_dir"]).is_absolute()
        assert from_container(tree).data.split == str(REPO / split)


def test_test_command_writes_protocol_metrics(had_run, prepared_cache, tmp_path, capsys):
    # Without --out the run folder is not touched: the table is printed.
    assert cli_main(["test", "--run", str(had_run), "--quiet", "--method", "had"]) == 0
    assert not (had_run / "metrics.json").exists() and "| had |" in capsys.readouterr().out
    out = tmp_path / "tables"
    assert cli_main(["test", "--run", str(had_run), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "test had" in err and "take" in err  # the per-take progress bar
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == {"had", "han_sp", "han_ap", "pmr_only", "amr_only", "mean pose", "GT"}
    for method, values in metrics.items():
        assert list(values) == list(METRIC_KEYS), method
    gt = metrics["GT"]
    assert all(gt[k] == 0 for k in METRIC_KEYS if "jitter" not in k)
    assert gt["jitter"] == pytest.approx(metrics["had"]["gt_jitter"])
    assert "| had |" in (out / "metrics.md").read_text()


def test_same_seed_same_numbers(had_run, prepared_cache, tmp_path):
    again = run_fit(tiny(prepared_cache, tmp_path / "again", "eval.val_parts=true"))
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


class InitialWeights(L.Callback):
    """The module's weights when training starts (a copy), to see what training changed."""

    def on_train_start(self, trainer, pl_module):
        self.state = {k: v.detach().clone() for k, v in pl_module.state_dict().items()}

    def largest_change(self, run_dir: Path) -> float:
        final = torch.load(run_dir / "checkpoints" / "last.ckpt", weights_only=True)["state_dict"]
        return max((final[k].double() - v.double()).abs().max().item() for k, v in self.state.items())


@pytest.mark.parametrize("method", ["agrol", "agrol_mlp", "avatarposer"])
def test_baselines_train_and_validate(method, prepared_cache, tmp_path):
    initial = InitialWeights()
    run = run_fit_with(tiny(prepared_cache, tmp_path, f"experiment={method}", "train.max_epochs=1",
                            "data.batch_size=16", "train.optim.decay_every=0"), [initial])
    values = val_metric(run, f"val/{method}/mpjpe")
    assert len(values) == 1 and math.isfinite(values[0])
    assert initial.largest_change(run) > 1e-5  # 4 Adam steps of lr 3e-4 moved the weights


def test_training_lowers_the_loss_and_moves_the_weights(prepared_cache, tmp_path):
    # Four steps (one epoch of 4 batches) of lr 1e-3, fp32. With lr 0 every assert below fails.
    from torch.utils.data import default_collate

    from had_lightning.data.dataset import CropDataset, MotionCache
    from had_lightning.evaluation import evaluate
    from had_lightning.training.run import load_module

    initial = InitialWeights()
    run = run_fit_with(tiny(prepared_cache, tmp_path / "run", "train.max_epochs=1", "train.optim.lr=1e-3",
                            "train.precision=32-true"), [initial])
    assert initial.largest_change(run) > 1e-3  # Adam moves a weight by up to ~lr a step

    module = load_module(run / "checkpoints" / "last.ckpt")
    cache = MotionCache(prepared_cache)
    # A fixed batch of training crops, with its own diffusion steps and noise (seeded per sample).
    crops = CropDataset(cache.split_features("train"), 48, 32, seed=99)
    batch = default_collate([crops[i] for i in range(len(crops))])
    val = cache.split_features("val")[:2]

    def loss_and_val_mpjpe():
        with torch.no_grad():
            loss = float(sum(module._diffusion_losses(batch).values()))
        mpjpe = evaluate(module.predictor("had"), val, cache.offsets, window=48, batch_size=32).mean["mpjpe"]
        return loss, mpjpe

    trained = loss_and_val_mpjpe()
    module.load_state_dict(initial.state)
    untrained = loss_and_val_mpjpe()
    assert trained[0] < 0.98 * untrained[0], (trained, untrained)  # measured: 8.67 -> 8.33
    # val MPJPE moved (measured 1.2 % with the interp_mlp TFP, 4 % with time_mlp; exactly 0 at lr 0)
    assert abs(trained[1] - untrained[1]) > 0.005 * untrained[1], (trained, untrained)
    assert val_metric(run, "val/had/mpjpe")[-1] == pytest.approx(trained[1], rel=1e-9)
    # By default a pair validates as HAD alone (eval.val_parts: its networks alone too).
    assert set(json.loads((run / "val_history.jsonl").read_text().splitlines()[-1])) == {"epoch", "step", "had"}


def _fit_subprocess(overrides: list[str], kill_at_step: int | None = None, threads: int | None = None) -> subprocess.Popen:
    """``fit`` in a new process; with ``kill_at_step``, it SIGKILLs itself (kill -9, no clean-up
    of any kind) at that step's end, before any checkpoint of that step is written. ``threads``:
    its torch threads (kill mode only)."""
    env = dict(os.environ, WANDB_MODE="disabled", WANDB_SILENT="true", PYTHONUNBUFFERED="1")
    if threads:
        env["HAD_TEST_THREADS"] = str(threads)
    if kill_at_step is None:
        command = [sys.executable, "-m", "had_lightning", "fit", *overrides]
    else:
        command = [sys.executable, "-c", KILLED_FIT, str(kill_at_step), *overrides]
    return subprocess.Popen(command, cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


KILLED_FIT = """
import os, signal, sys
import lightning as L
import torch
from had_lightning.config import load_config
from had_lightning.training.run import fit

torch.set_num_threads(int(os.environ.get("HAD_TEST_THREADS", torch.get_num_threads())))

class KillAt(L.Callback):
    def on_train_batch_end(self, trainer, *args):
        if trainer.global_step == int(sys.argv[1]):
            os.kill(os.getpid(), signal.SIGKILL)

fit(load_config([], sys.argv[2:]), callbacks=[KillAt()])
"""


class FirstBatch(L.Callback):
    """Where a (resumed) fit starts: epoch, step and the crops' epoch at its first batch."""

    def __init__(self):
        self.seen, self.batches = None, 0

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        if self.seen is None:
            self.seen = (trainer.current_epoch, trainer.global_step, batch_idx, trainer.datamodule.train_set.epoch)
        self.batches += 1


def _logged_steps(run_dir: Path, key: str = "train/loss_step") -> list[int]:
    with open(run_dir / "logs" / "metrics.csv", newline="") as f:
        return [int(row["step"]) for row in csv.DictReader(f) if row.get(key)]


def test_resume_after_kill_mid_training_continues_from_the_saved_step(prepared_cache, tmp_path):
    # 2 epochs of 4 steps; last.ckpt at every epoch's end and every 2 steps (2, 4, 6, 8).
    # The process kills itself (SIGKILL) at step 7: the newest last.ckpt is step 6, inside epoch 1.
    # fp32 on one thread in every process, so that "the same numbers" can be asked bit for bit
    # (bf16 kernels, or another thread count, round differently from one process to the next).
    args = ["train.max_epochs=2", "data.samples_per_epoch=64", "data.batch_size=16", "eval.every_n_epochs=1",
            "train.checkpoint_every_n_steps=2", "train.precision=32-true"]
    killed_dir = tmp_path / "killed"
    proc = _fit_subprocess(tiny(prepared_cache, killed_dir, *args), kill_at_step=7, threads=1)
    out, _ = proc.communicate(timeout=300)
    assert proc.returncode == -signal.SIGKILL, out[-3000:]
    last = killed_dir / "checkpoints" / "last.ckpt"
    assert last.exists(), "no last.ckpt written before the end of training"
    saved = torch.load(last, weights_only=True)
    assert (saved["epoch"], saved["global_step"]) == (1, 6)  # mid-training: 8 steps in all
    assert not (killed_dir / "val_metrics.md").exists()  # the killed run did not finish
    assert [r["epoch"] for r in map(json.loads, (killed_dir / "val_history.jsonl").read_text().splitlines())] == [0]

    first = FirstBatch()
    with torch_threads(1):
        resumed = run_fit_with(tiny(prepared_cache, killed_dir, *args), [first])
        assert first.seen == (1, 6, 2, 1)  # epoch 1, step 6, its third batch, epoch 1's crops
        assert first.batches == 2  # steps 7 and 8 only
        straight = run_fit(tiny(prepared_cache, tmp_path / "straight", *args))
    assert (resumed / "val_history.jsonl").read_text() == (straight / "val_history.jsonl").read_text()
    assert len(set(val_metric(resumed, "val/had/mpjpe"))) == 2  # it learnt: each epoch's validation differs
    ours = torch.load(resumed / "checkpoints" / "last.ckpt", weights_only=True)["state_dict"]
    theirs = torch.load(straight / "checkpoints" / "last.ckpt", weights_only=True)["state_dict"]
    assert ours.keys() == theirs.keys() and all(torch.equal(ours[k], theirs[k]) for k in ours)
    # One log history: every step logged once, as in the uninterrupted run.
    assert _logged_steps(resumed) == _logged_steps(straight)


def test_ddp_on_two_cpu_processes_matches_single_process(prepared_cache, tmp_path):
    args = ["train.max_epochs=1", "data.samples_per_epoch=64", "train.precision=32-true", "eval.val_parts=true"]
    initial = InitialWeights()
    single = run_fit_with(tiny(prepared_cache, tmp_path / "single", "data.batch_size=16", *args), [initial])
    assert initial.largest_change(single) > 1e-5  # it trained: agreeing runs that learnt nothing prove nothing
    # data.batch_size is the optimiser's batch: two processes load 8 each.
    proc = _fit_subprocess(tiny(prepared_cache, tmp_path / "ddp", "data.batch_size=16", "trainer.devices=2",
                                "trainer.strategy=ddp", *args))
    out, _ = proc.communicate(timeout=400)
    assert proc.returncode == 0, out[-3000:]
    ddp = tmp_path / "ddp"
    # Two processes with half the batch each see exactly the single process's samples and
    # noise, so the trained weights and the sharded validation agree up to float summation order.
    for key in ("val/had/mpjpe", "val/han_sp/mpjve", "val/han_ap/jitter"):
        assert val_metric(ddp, key)[-1] == pytest.approx(val_metric(single, key)[-1], rel=1e-3), key


# ---- shipped runs, anywhere -------------------------------------------------------------

SHIPPED_RUNS = sorted(p for p in (REPO / "pretrained").iterdir() if (p / "metrics.json").exists())


def _copy_of_the_project(dest: Path) -> Path:
    """The working tree as a new user's clone has it: tracked and new files, nothing ignored
    (no cache/, runs/ or .venv/), in another folder under another name."""
    listed = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=REPO, check=True,
                            capture_output=True).stdout.decode().split("\0")
    for name in filter(None, listed):
        source = REPO / name
        if source.is_file():
            target = dest / name
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(source.read_bytes())
    return dest


def _shipped_tables(run: Path) -> tuple[Path, bool]:
    """Where a shipped run's reproducible tables are, and whether they are of ``cache/bundled``
    given with ``--cache`` (True) rather than the run's own cache.

    A run trained on the bundled CMU split: its own ``metrics.json`` (its test split is
    ``cache/bundled``'s). A run trained on more (CMU + bandai2, ~4 h) ships its full test
    numbers in ``metrics.json`` and its numbers on the CMU test takes, a subset of its own
    test split, in ``cmu_test/``: those are what a test can remake in seconds.
    """
    if (run / "cmu_test" / "metrics.json").exists():
        return run / "cmu_test", True
    return run, False


@pytest.mark.parametrize("run", SHIPPED_RUNS, ids=[p.name for p in SHIPPED_RUNS])
def test_a_copy_of_the_project_elsewhere_reproduces_the_shipped_run(run, prepared_cache, mocap_root, tmp_path):
    # The run's config and checkpoint name paths of the machine that trained it; the copy
    # must resolve them in itself. Its cache/bundled is the session's prepared bundled data
    # (the same sources and split the run names, or the CMU test takes), so the copy does
    # not convert it again.
    copy = _copy_of_the_project(tmp_path / "elsewhere" / "had_copy")
    (copy / "cache").mkdir()
    (copy / "cache" / "bundled").symlink_to(prepared_cache, target_is_directory=True)
    out = tmp_path / "out"
    tables, on_bundled = _shipped_tables(run)
    cache_args = ["--cache", str(copy / "cache" / "bundled")] if on_bundled else []
    shipped = json.loads((tables / "metrics.json").read_text())
    primary = next(iter(shipped))  # the run's own method (HAD for the pair); its rows cost the most
    env = dict(os.environ, HAD_MOCAP_ROOT=str(mocap_root), PYTHONPATH=str(copy), WANDB_MODE="disabled")
    proc = subprocess.run([sys.executable, "-m", "had_lightning", "test", "--run", f"pretrained/{run.name}",
                           *cache_args, "--method", primary, "--out", str(out), "--quiet", "--threads", "2"],
                          cwd=copy, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    # The copy's own package and its own cache folder were used (not this checkout's).
    assert f"takes of {copy / 'cache' / 'bundled'}" in proc.stdout, proc.stdout[:500]
    for name in ("metrics.json", "metrics.md"):  # the shipped tables are only written on purpose (--out)
        assert (copy / tables.relative_to(REPO) / name).read_bytes() == (tables / name).read_bytes()
    again = json.loads((out / "metrics.json").read_text())
    assert set(again) == {primary, "mean pose", "GT"}
    for method in again:
        for key, value in shipped[method].items():
            # fp32 inference on the same data: equal up to float summation order (< 0.01 cm, deg, 10² m/s³).
            assert again[method][key] == pytest.approx(value, abs=0.01), (method, key)


def test_test_on_a_folder_of_new_takes_alone_uses_the_runs_skeleton(prepared_cache, mocap_root, tmp_path, capsys):
    # Two takes prepared on their own, every take on the test side: no training takes, so
    # no skeleton.npz or stats.npz; the run brings its own from its checkpoint.
    from had_lightning.data.cache import prepare
    from had_lightning.data.splits import SplitSpec
    from had_lightning.evaluation import evaluate
    from had_lightning.inference import load_model, run_cache

    takes = {"martial/04": "cmu/bvh/daz/martial/04", "indian/13": "cmu/bvh/daz/indian/13"}
    source = tmp_path / "mine"
    for mine, bundled in takes.items():
        (source / mine).parent.mkdir(parents=True, exist_ok=True)
        (source / f"{mine}.bvh").symlink_to(mocap_root / f"{bundled}.bvh")
    folder = tmp_path / "folder"
    assert prepare([source], folder, SplitSpec(default="test"), progress=False).usable
    assert not (folder / "skeleton.npz").exists() and not (folder / "stats.npz").exists()

    ckpt = REPO / "pretrained" / "had_default" / "checkpoints" / "best.ckpt"
    assert cli_main(["test", "--ckpt", str(ckpt), "--cache", str(folder), "--method", "had", "--quiet",
                     "--out", str(tmp_path / "out")]) == 0
    got = json.loads((tmp_path / "out" / "metrics.json").read_text())["had"]

    # The same takes scored inside the bundled cache with the run's skeleton.
    module = load_model(ckpt)
    bundled = run_cache(module, prepared_cache)
    sequences = [bundled.features(e) for e in bundled.manifest["takes"] if e["take"] in takes.values()]
    assert len(sequences) == 2
    want = evaluate(module.predictor("had"), sequences, bundled.offsets, window=module.cfg.data.window,
                    batch_size=module.cfg.eval.batch_windows, method="had").mean
    for key in METRIC_KEYS:
        assert got[key] == pytest.approx(want[key], rel=1e-6, abs=1e-9), key
    assert "2 test takes of" in capsys.readouterr().out


def test_budget_checkpoints_equal_shorter_fits_and_log_training_time(prepared_cache, tmp_path):
    # One fit of 2 epochs x 4 steps keeping every 4 steps: its step-4 weights are a 1-epoch
    # fit's (constant lr, same seed), so one fit gives every budget of the budget curve.
    from had_lightning.training.budget import read_budgets

    common = ("train.precision=32", "trainer.deterministic=true")
    with torch_threads(1):
        long = run_fit(tiny(prepared_cache, tmp_path / "long", "train.keep_every_n_steps=4", *common))
        short = run_fit(tiny(prepared_cache, tmp_path / "short", "train.max_epochs=1", *common))
    ckpts = long / "checkpoints"
    assert sorted(p.name for p in ckpts.glob("step_*.ckpt")) == ["step_000004.ckpt", "step_000008.ckpt"]
    weights = {s: torch.load(ckpts / f"step_{s:06d}.ckpt", weights_only=True) for s in (4, 8)}
    assert weights[4]["optimizer_states"]  # a full checkpoint: a cooldown can branch from it (test_schedule.py)
    at_4, at_8 = weights[4]["state_dict"], weights[8]["state_dict"]
    last = torch.load(ckpts / "last.ckpt", weights_only=True)["state_dict"]
    one_epoch = torch.load(short / "checkpoints" / "last.ckpt", weights_only=True)["state_dict"]
    assert all(torch.equal(at_8[k], last[k]) for k in last)
    assert all(torch.equal(at_4[k], one_epoch[k]) for k in one_epoch)
    assert max((at_8[k].double() - at_4[k].double()).abs().max().item() for k in at_4) > 1e-5
    budgets = read_budgets(long)
    assert [b["step"] for b in budgets] == [4, 8]
    assert 0 < budgets[0]["train_s"] < budgets[1]["train_s"]
    assert not (short / "budgets.jsonl").exists()
