"""``fit`` and ``test``: run folders, checkpoints, loggers, result tables.

A run folder holds ``config.yaml`` (the resolved config), ``checkpoints/`` (``best.ckpt``
by HAD's val MPJPE and ``last.ckpt`` for resuming), the logger output, and the tables
``val_history.jsonl`` (one line per validation), ``val_metrics.md`` (end of ``fit``) and ``metrics.json`` / ``metrics.md`` (``test``).
Re-running ``fit`` on a run folder that has ``last.ckpt`` resumes from it.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import lightning as L
import torch
import yaml
from lightning.pytorch.callbacks import ModelCheckpoint

from ..config import (ConfigError, ExperimentConfig, LoggerKind, apply_overrides, from_container, to_container,
                      to_yaml)
from ..data.cache import prepare
from ..data.datamodule import DataConfig, MotionDataModule
from ..data.splits import load_split
from ..data.dataset import MotionCache
from ..evaluation import EvalResult, MeanPosePredictor, evaluate, evaluate_ground_truth, render_table
from .callbacks import ProtocolValidation, evaluate_sharded
from .module import MotionModule


def _loggers(cfg: ExperimentConfig, run_dir: Path) -> list:
    from lightning.pytorch import loggers

    out = []
    for kind in cfg.logger.kinds:
        kind = LoggerKind(kind)
        if kind is LoggerKind.csv:
            out.append(loggers.CSVLogger(save_dir=str(run_dir), name="logs", version=""))
        elif kind is LoggerKind.tensorboard:
            out.append(loggers.TensorBoardLogger(save_dir=str(run_dir), name="tensorboard", version=""))
        else:
            os.environ.setdefault("WANDB_MODE", cfg.logger.wandb_mode)
            out.append(loggers.WandbLogger(project=cfg.logger.wandb_project, name=cfg.name, save_dir=str(run_dir),
                                           offline=cfg.logger.wandb_mode == "offline"))
    return out


def fit(cfg: ExperimentConfig, callbacks: list[L.Callback] = ()) -> Path:
    """Train ``cfg`` in ``cfg.run_dir`` (resuming from its last.ckpt); returns the run folder.

    ``callbacks`` run after the HAD validation callback at each epoch's end, so they see
    its ``val/<method>/<metric>`` values (the sweeps' pruning callback reads them).
    """
    run_dir = Path(cfg.run_dir)
    ckpt_dir = run_dir / "checkpoints"
    last = ckpt_dir / "last.ckpt"
    saved = run_dir / "config.yaml"
    if last.exists() and saved.exists():
        previous, current = to_container(from_container(yaml.safe_load(saved.read_text()))), to_container(cfg)
        previous.pop("trainer"), current.pop("trainer")  # devices and the like may change on resume
        if previous != current:
            raise ConfigError(f"config error: {run_dir} holds a run of another config; resume needs the same "
                              "config (or pick a new run_dir)")
    run_dir.mkdir(parents=True, exist_ok=True)
    saved.write_text(to_yaml(cfg))

    L.seed_everything(cfg.train.seed, workers=True, verbose=False)
    datamodule = MotionDataModule(cfg.data, seed=cfg.train.seed)
    datamodule.prepare_data()
    datamodule.setup("fit")
    cache = datamodule.cache
    module = MotionModule(to_container(cfg), cache.normalizer.mean, cache.normalizer.std, cache.offsets)
    val_sequences = cache.split_features("val")
    if cfg.eval.max_sequences:
        val_sequences = val_sequences[: cfg.eval.max_sequences]
    validation = ProtocolValidation(val_sequences, cache.offsets, cfg.data.window, cfg.eval.every_n_epochs,
                                    cfg.eval.batch_windows, history_file=run_dir / "val_history.jsonl")
    primary = module.method_names()[0]
    best = ModelCheckpoint(dirpath=ckpt_dir, filename="best", monitor=f"val/{primary}/mpjpe", mode="min",
                           save_top_k=1, save_on_train_epoch_end=True, auto_insert_metric_name=False)
    resume = ModelCheckpoint(dirpath=ckpt_dir, save_last=True, save_top_k=0, every_n_epochs=1,
                             save_on_train_epoch_end=True)
    t = cfg.trainer
    trainer = L.Trainer(
        default_root_dir=str(run_dir), max_epochs=cfg.train.max_epochs, max_steps=cfg.train.max_steps,
        precision=cfg.train.precision, accelerator=t.accelerator, devices=t.devices, strategy=t.strategy,
        num_nodes=t.num_nodes, log_every_n_steps=t.log_every_n_steps, enable_progress_bar=t.enable_progress_bar,
        deterministic=t.deterministic, gradient_clip_val=cfg.train.optim.grad_clip or None,
        callbacks=[validation, *callbacks, best, resume], logger=_loggers(cfg, run_dir), limit_val_batches=0,
        num_sanity_val_steps=0, enable_model_summary=t.enable_progress_bar,
        use_distributed_sampler=False,  # MotionDataModule shards its crops itself (in order)
    )
    trainer.fit(module, datamodule=datamodule, ckpt_path=str(last) if last.exists() else None)
    if trainer.is_global_zero:
        table = validation_table(module, cache, val_sequences, cfg)
        (run_dir / "val_metrics.md").write_text(table + "\n")
        print(table)
    return run_dir


def validation_table(module: MotionModule, cache: MotionCache, sequences, cfg: ExperimentConfig) -> str:
    """The best checkpoint (or the final weights) scored on val, as a markdown table."""
    best = Path(cfg.run_dir) / "checkpoints" / "best.ckpt"
    if best.exists():
        module = load_module(best)
    results = _score(module, sequences, cache.offsets, cfg, module.method_names(ablations=False))
    return render_table(results, evaluate_ground_truth(sequences))


def _score(module: MotionModule, sequences, offsets, cfg: ExperimentConfig, methods=None) -> list[EvalResult]:
    module.eval()
    results = []
    with torch.inference_mode():
        for name in methods or module.method_names():
            results.append(evaluate(module.predictor(name), sequences, offsets, window=cfg.data.window,
                                    batch_size=cfg.eval.batch_windows, method=name))
        results.append(evaluate(MeanPosePredictor(module.mean.double()), sequences, offsets, window=cfg.data.window,
                                batch_size=cfg.eval.batch_windows, method="mean pose"))
    return results


def load_module(checkpoint: str | Path) -> MotionModule:
    """A trained module from a checkpoint, or one clear error line (ConfigError)."""
    checkpoint = Path(checkpoint)
    if not checkpoint.exists():
        raise FileNotFoundError(f"no checkpoint at {checkpoint}")
    try:
        return MotionModule.load_from_checkpoint(str(checkpoint), map_location="cpu")
    except ConfigError:
        raise
    except (RuntimeError, KeyError) as err:
        first = str(err).strip().splitlines()[0]
        raise ConfigError(f"checkpoint {checkpoint} does not match this code's networks: {first}") from None


def find_checkpoint(run_dir: str | Path) -> Path:
    ckpts = Path(run_dir) / "checkpoints"
    for name in ("best.ckpt", "last.ckpt"):
        if (ckpts / name).exists():
            return ckpts / name
    raise FileNotFoundError(f"no best.ckpt or last.ckpt under {ckpts}")


#: Config groups an evaluation may change on a trained module: how it is sampled and scored.
EVAL_OVERRIDE_GROUPS = ("sampler", "eval")


def with_eval_overrides(cfg: ExperimentConfig, overrides: list[str]) -> ExperimentConfig:
    """``cfg`` with ``sampler.*`` / ``eval.*`` overrides (Tables 3 and 4: no retraining)."""
    for item in overrides:
        if item.split("=", 1)[0].split(".", 1)[0] not in EVAL_OVERRIDE_GROUPS:
            raise ConfigError(f"config error: {item!r}: an evaluation can only change "
                              f"{', '.join(g + '.*' for g in EVAL_OVERRIDE_GROUPS)} (the rest needs a new fit)")
    return apply_overrides(cfg, overrides)


def _usable_cache(cache_dir: str | None, cfg: ExperimentConfig) -> Path:
    """The cache to evaluate on: the one asked for, else the run's, else (a checkpoint from
    another machine) this checkout's default cache, prepared from the default data if missing."""
    if cache_dir:
        return Path(cache_dir)
    if (Path(cfg.data.cache_dir) / "manifest.json").exists():
        return Path(cfg.data.cache_dir)
    defaults = DataConfig()
    split = cfg.data.split if Path(cfg.data.split).exists() else defaults.split
    if not (Path(defaults.cache_dir) / "manifest.json").exists():
        prepare([Path(s) for s in defaults.sources], Path(defaults.cache_dir), load_split(split))
    return Path(defaults.cache_dir)


def test(checkpoint: str | Path, cache_dir: str | None = None, split: str = "test", out_dir: str | Path | None = None,
         methods: list[str] | None = None, overrides: list[str] = ()) -> dict[str, dict[str, float]]:
    """Protocol evaluation of a trained module on a prepared dataset's ``split``.

    ``overrides``: ``sampler.*`` / ``eval.*`` ``key=value`` items (e.g. ``sampler.steps=5``).
    Writes ``metrics.json`` ({method: {metric: value}}) and ``metrics.md`` into
    ``out_dir`` (default: the run folder above the checkpoint).
    """
    module = load_module(checkpoint)
    if overrides:
        module.cfg = with_eval_overrides(module.cfg, list(overrides))
    cfg = module.cfg
    cache = MotionCache(cache_dir or cfg.data.cache_dir, cfg.data.skeleton)
    sequences = cache.split_features(split)
    if not sequences:
        raise ValueError(f"{cache.root} has no {split!r} takes")
    results = _score(module, sequences, cache.offsets, cfg, methods)
    gt = evaluate_ground_truth(sequences)
    table = render_table(results, gt)
    metrics = {r.method: r.mean for r in results + [gt]}
    out = Path(out_dir) if out_dir else Path(checkpoint).resolve().parents[1]
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=1))
    (out / "metrics.md").write_text(f"{len(sequences)} {split} takes of {cache.root}\n\n{table}\n")
    print(table)
    return metrics
