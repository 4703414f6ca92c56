"""``fit`` and ``test``: run folders, checkpoints, loggers, result tables.

A run folder holds ``config.yaml`` (the resolved config, paths in their portable form),
``checkpoints/`` (``best.ckpt`` by HAD's val MPJPE and ``last.ckpt`` for resuming, written
at every epoch's end and every ``train.checkpoint_every_n_steps`` steps), the logger output
(``logs/metrics.csv``), ``val_history.jsonl`` (one line per validation), ``val_metrics.md``
and ``training_curve.png`` (end of ``fit``). Re-running ``fit`` on a run folder that has
``last.ckpt`` resumes from it (``resume.py``): the same steps as an uninterrupted run, one
log history. ``test`` prints its table and writes ``metrics.json`` / ``metrics.md`` only
into an ``out_dir`` it is given, and replaces a table of something else there only with
``force`` (``scored.py``). A fit that diverges stops with one line (``finite.py``); no
checkpoint, table or history line is ever written with NaN or inf.

Everything a user can get wrong (config values, the machine, the data, the output folder,
the checkpoint file) is checked before any work starts and is one ``ConfigError`` line.
"""

from __future__ import annotations

import json
import os
import re
import sys
from pathlib import Path
from typing import Any

import lightning as L
import torch
import yaml
from lightning.pytorch.callbacks import ModelCheckpoint

from ..config import (EVAL_OVERRIDE_GROUPS, ConfigError, ExperimentConfig, LoggerKind,  # noqa: F401 (re-exported)
                      from_container, portable, to_container, to_yaml, validate, with_eval_overrides)
from .. import inference, provenance
from ..data.cache import load_manifest, prepare
from ..data.dataset import MotionCache
from ..data.features import shifted
from ..data.splits import load_split
from ..evaluation import EvalResult, MeanPosePredictor, evaluate, evaluate_ground_truth, render_table
from ..evaluation.loop import IK_SUFFIX, predict_sequences, score
from ..evaluation.per_source import source_tables, write_source_records
from .callbacks import ProtocolValidation, TakeProgress, TrainingCurve
from .ema import EMA
from .finite import FiniteGuard, NonFiniteError, check_finite_metrics, nonfinite_count
from .scored import ScoredOn, check_same_table, weights_stamp
from .module import MotionModule
from .budget import BudgetCheckpoints
from .branch import check_branch
from .schedule import WarmupStableDecay
from ..inference.checkpoints import first_line, read_checkpoint
from ..inference.model import checkpoint_config, load_weights, loaded_from, run_cache
from .resume import LAST, HistoryCSVLogger, ResumableDataModule, ResumeCheckpoint, ResumePoint, trim_history

#: What a finished ``fit`` leaves beside its checkpoints (cleared when a run starts afresh).
RUN_TABLES = ("val_history.jsonl", "val_metrics.md", "training_curve.png", "budgets.jsonl")


def _loggers(cfg: ExperimentConfig, run_dir: Path, resume: ResumePoint | None) -> list:
    from lightning.pytorch import loggers

    out = []
    for kind in cfg.logger.kinds:
        kind = LoggerKind(kind)
        if kind is LoggerKind.csv:
            out.append(HistoryCSVLogger(save_dir=str(run_dir), name="logs", version="",
                                        keep_until_step=resume.global_step if resume else None))
        elif kind is LoggerKind.tensorboard:
            out.append(loggers.TensorBoardLogger(save_dir=str(run_dir), name="tensorboard", version=""))
        else:
            os.environ.setdefault("WANDB_MODE", cfg.logger.wandb_mode)
            out.append(loggers.WandbLogger(project=cfg.logger.wandb_project, name=cfg.name, save_dir=str(run_dir),
                                           offline=cfg.logger.wandb_mode == "offline"))
    return out


# ---- checks before any work ----------------------------------------------------------

def check_output_dir(path: str | Path, what: str) -> Path:
    """``path`` if it is (or can be made) a writable folder, else one ConfigError line."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{what} {path} is a file, not a folder")
    existing = next(p for p in (path, *path.parents) if p.exists())
    if not existing.is_dir() or not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError(f"{what} {path} is not writable ({existing} does not let us write)")
    return path


def check_machine(cfg: ExperimentConfig) -> None:
    """The accelerator the config asks for is on this machine."""
    accelerator = cfg.trainer.accelerator
    if accelerator in ("gpu", "cuda") and not torch.cuda.is_available():
        raise ConfigError(f"config error at 'trainer.accelerator': {accelerator!r}, but torch sees no CUDA GPU on "
                          "this machine (use trainer.accelerator=cpu or auto)")
    if accelerator == "mps" and not torch.backends.mps.is_available():
        raise ConfigError("config error at 'trainer.accelerator': 'mps', but this machine has no MPS device "
                          "(use trainer.accelerator=cpu or auto)")
    if accelerator in ("gpu", "cuda") and isinstance(cfg.trainer.devices, int) and \
            cfg.trainer.devices > torch.cuda.device_count():
        raise ConfigError(f"config error at 'trainer.devices': {cfg.trainer.devices} GPUs asked, "
                          f"this machine has {torch.cuda.device_count()}")


def check_data_sources(cfg: ExperimentConfig) -> None:
    """What ``data prepare`` would read exists (asked only when the cache must be made)."""
    d = cfg.data
    if not d.auto_prepare:
        raise ConfigError(f"config error at 'data.cache_dir': no dataset cache at {d.cache_dir} and "
                          "data.auto_prepare=false (run `python -m had_lightning data prepare`)")
    missing = [s for s in d.sources if not Path(s).exists()]
    if missing or not d.sources:
        raise ConfigError(f"config error at 'data.sources': no such file or folder {missing[0] if missing else '(none given)'}")
    if not Path(d.split).is_file():
        raise ConfigError(f"config error at 'data.split': no such split file {d.split}")


def _resume_point(cfg: ExperimentConfig, run_dir: Path) -> ResumePoint | None:
    """The checkpoint a fit on ``run_dir`` resumes from (None: a fresh start), after checking
    that the folder's run is this config's."""
    last, saved = run_dir / "checkpoints" / LAST, run_dir / "config.yaml"
    if not last.exists():
        if (run_dir / "checkpoints" / "best.ckpt").exists():
            raise ConfigError(f"config error: {run_dir} holds a finished run without {LAST} to resume from "
                              "(pick a new run_dir)")
        return None
    if saved.exists():
        try:
            stored = yaml.safe_load(saved.read_text())
        except yaml.YAMLError:
            raise ConfigError(f"config error: {saved}: not valid YAML (fix it, or pick a new run_dir)") from None
        previous, current = to_container(from_container(stored)), to_container(cfg)
        previous.pop("trainer"), current.pop("trainer")  # devices and the like may change on resume
        if previous != current:
            changed = sorted(k for k in current if previous.get(k) != current[k])
            raise ConfigError(f"config error: {run_dir} holds a run of another config (differs in: "
                              f"{', '.join(changed)}); resume needs the same config (or pick a new run_dir)")
    try:
        return ResumePoint.read(last)
    except Exception as err:  # noqa: BLE001 - any unreadable file is the same fault for the user
        raise ConfigError(f"{last} is unreadable ({first_line(err)}); delete it to train from the start") from None


def _clear_fresh_run(run_dir: Path) -> None:
    """A folder without last.ckpt: what a killed start left there is not a history to keep."""
    for name in RUN_TABLES:
        (run_dir / name).unlink(missing_ok=True)


# ---- fit -----------------------------------------------------------------------------

def training_processes(cfg: ExperimentConfig, launch: bool) -> tuple[Any, str]:
    """Lightning's (devices, strategy) for ``cfg.trainer`` (see TrainerConfig.devices): with
    ``devices=auto`` a caller that may re-launch itself (``launch``: the ``fit`` command) trains
    in 2 DDP processes on a CPU with >= 2 cores; everyone else gets one process (or Lightning's
    own choice on an accelerator)."""
    t = cfg.trainer
    if t.devices != "auto":
        return t.devices, t.strategy
    if t.accelerator != "cpu":
        return "auto", t.strategy
    if launch and (os.cpu_count() or 1) >= 2:
        return 2, "ddp" if t.strategy == "auto" else t.strategy
    return 1, t.strategy


def _world_size(devices: Any, cfg: ExperimentConfig) -> int:
    """How many training processes ``devices`` makes (before Lightning is asked)."""
    if isinstance(devices, (list, tuple)):
        count = len(devices)
    elif str(devices) in ("auto", "-1"):
        count = torch.cuda.device_count() if cfg.trainer.accelerator in ("gpu", "cuda", "auto") else 1
    else:
        count = int(devices)
    return max(count, 1) * cfg.trainer.num_nodes


def check_batch(cfg: ExperimentConfig, world: int) -> None:
    """data.batch_size is the optimiser's batch over all ``world`` processes: it must split evenly."""
    if cfg.data.batch_size % world:
        raise ConfigError(f"config error at 'data.batch_size': {cfg.data.batch_size} does not split over {world} "
                          f"training processes (pick a multiple of {world}, or trainer.devices=1)")


def fit(cfg: ExperimentConfig, callbacks: list[L.Callback] = (), launch: bool = False) -> Path:
    """Train ``cfg`` in ``cfg.run_dir`` (resuming from its last.ckpt, or branching from
    ``train.branch_from``); returns the run folder.

    ``callbacks`` run after the HAD validation callback at each epoch's end, so they see
    its ``val/<method>/<metric>`` values (the sweeps' pruning callback reads them).
    ``launch``: this process may start copies of its own command line, so
    ``trainer.devices=auto`` trains in several processes (``training_processes``).
    """
    validate(cfg)
    check_machine(cfg)
    devices, strategy = training_processes(cfg, launch)
    check_batch(cfg, _world_size(devices, cfg))
    run_dir = check_output_dir(cfg.run_dir, "run_dir")
    resume = _resume_point(cfg, run_dir)
    branch = check_branch(cfg, read_checkpoint(cfg.train.branch_from)) if resume is None and cfg.train.branch_from \
        else None
    if not (Path(cfg.data.cache_dir) / "manifest.json").exists():
        check_data_sources(cfg)

    L.seed_everything(cfg.train.seed, workers=True, verbose=False)
    datamodule = ResumableDataModule(cfg.data, seed=cfg.train.seed)
    datamodule.prepare_data()
    cache = MotionCache(cfg.data.cache_dir, cfg.data.skeleton)
    datamodule.cache = cache
    train_takes = cache.split_features("train")
    longest = max((s.num_frames for s in train_takes), default=0)
    if longest < cfg.data.window:
        raise ConfigError(f"config error at 'data.window': {cfg.data.window} frames is longer than every training "
                          f"take of {cache.root} ({len(train_takes)} takes, the longest {longest} frames)")
    val_sequences = cache.split_features("val")
    if not val_sequences:
        raise ConfigError(f"config error at 'data.split': {cache.root} has no 'val' takes to validate on")
    if cfg.eval.max_sequences:
        val_sequences = val_sequences[: cfg.eval.max_sequences]
    datamodule.setup("fit")

    # Everything checked: from here on the run folder is written.
    ckpt_dir = run_dir / "checkpoints"
    ckpt_dir.mkdir(parents=True, exist_ok=True)
    if resume is None:
        _clear_fresh_run(run_dir)
    else:
        trim_history(run_dir / "val_history.jsonl", resume)
        print(f"resuming {run_dir} from {LAST} (epoch {resume.epoch}, step {resume.global_step})", file=sys.stderr)
    if branch is not None:
        print(f"branching {run_dir} from {cfg.train.branch_from} (step {branch.global_step})", file=sys.stderr)
    (run_dir / "config.yaml").write_text(to_yaml(cfg))

    module = MotionModule(to_container(cfg), cache.normalizer.mean, cache.normalizer.std, cache.offsets)
    t = cfg.trainer
    history = run_dir / "val_history.jsonl"
    ema = EMA(cfg.train.ema_decay) if cfg.train.ema_decay else None
    primary = module.method_names()[0]
    validation = ProtocolValidation(val_sequences, cache.offsets, cfg.data.window, cfg.eval.every_n_epochs,
                                    cfg.eval.batch_windows, methods=None if cfg.eval.val_parts else [primary],
                                    history_file=history, progress=t.enable_progress_bar,
                                    weights=ema.averaged if ema else None)
    curve = TrainingCurve(run_dir / "training_curve.png", history, primary, t.log_every_n_steps)
    best = ModelCheckpoint(dirpath=ckpt_dir, filename="best", monitor=f"val/{primary}/mpjpe", mode="min",
                           save_top_k=1, save_on_train_epoch_end=True, auto_insert_metric_name=False)
    o = cfg.train.optim
    if o.warmup_steps or o.cooldown_steps:
        callbacks = [*callbacks, WarmupStableDecay(o.lr, o.warmup_steps, o.cooldown_steps)]
    trainer = L.Trainer(
        default_root_dir=str(run_dir), max_epochs=cfg.train.max_epochs, max_steps=cfg.train.max_steps,
        precision=cfg.train.precision, accelerator=t.accelerator, devices=devices, strategy=strategy,
        num_nodes=t.num_nodes, log_every_n_steps=t.log_every_n_steps, enable_progress_bar=t.enable_progress_bar,
        deterministic=t.deterministic, gradient_clip_val=cfg.train.optim.grad_clip or None,
        callbacks=[FiniteGuard(cfg.train.on_nonfinite, ckpt_dir / LAST),  # first: before any checkpoint of a step
                   *([ema] if ema else []),  # the average moves before any checkpoint of the step holds it
                   validation, *callbacks, curve, BudgetCheckpoints(run_dir, cfg.train.keep_every_n_steps, log_last=cfg.train.optim.cooldown_steps > 0), best,
                   ResumeCheckpoint(ckpt_dir, cfg.train.checkpoint_every_n_steps)],
        logger=_loggers(cfg, run_dir, resume), limit_val_batches=0,
        num_sanity_val_steps=0, enable_model_summary=t.enable_progress_bar,
        use_distributed_sampler=False,  # MotionDataModule shards its crops itself (in order)
    )
    start = str(ckpt_dir / LAST) if resume else cfg.train.branch_from if branch else None
    trainer.fit(module, datamodule=datamodule, ckpt_path=start)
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


def _score(module: MotionModule, sequences, offsets, cfg: ExperimentConfig, methods=None,
           progress: bool = False) -> list[EvalResult]:
    module.eval()
    results, with_ik = [], []
    with torch.inference_mode():
        for name in methods or module.method_names():
            bar = TakeProgress(sequences, cfg.data.window, f"test {name}", enabled=progress)
            try:
                predictions = predict_sequences(bar.wrap(module.predictor(name)), sequences, window=cfg.data.window,
                                                batch_size=cfg.eval.batch_windows)
            finally:
                bar.close()
            results.append(score(predictions, sequences, offsets, method=name))
            if cfg.eval.arm_ik:  # the same predictions, each wrist on its tracker: rows of their own
                with_ik.append(score(predictions, sequences, offsets, method=f"{name}{IK_SUFFIX}", arm_ik=True))
        results += with_ik
        results.append(evaluate(MeanPosePredictor(module.mean.double()), sequences, offsets, window=cfg.data.window,
                                batch_size=cfg.eval.batch_windows, method="mean pose"))
    return results


# ---- checkpoints ---------------------------------------------------------------------

def load_module(checkpoint: str | Path) -> MotionModule:
    """A trained MotionModule (to train or inspect its losses) from a checkpoint, or one clear
    error line (ConfigError). To run a model, ``inference.load_model`` needs no Lightning."""
    ckpt = read_checkpoint(checkpoint)
    module = MotionModule(to_container(checkpoint_config(ckpt, checkpoint)))
    load_weights(module, ckpt, checkpoint)
    module.loaded_from = loaded_from(ckpt, checkpoint)
    return module


# ---- test ----------------------------------------------------------------------------

def _usable_cache(cache_dir: str | None, cfg: ExperimentConfig) -> Path:
    """The cache to evaluate on: the one asked for (it must exist), else the run's own (its
    path resolved in this checkout), prepared from the run's sources and split if missing."""
    if cache_dir:
        load_manifest(Path(cache_dir))  # FileNotFoundError naming it
        return Path(cache_dir)
    cache = Path(cfg.data.cache_dir)
    if not (cache / "manifest.json").exists():
        check_data_sources(cfg)
        print(f"no dataset cache at {cache}: preparing it from {', '.join(cfg.data.sources)}", file=sys.stderr)
        report = prepare([Path(s) for s in cfg.data.sources], cache, load_split(cfg.data.split))
        if not report.usable:
            raise ConfigError(f"no take converted into {cache}")
    return cache


def score_record(module: MotionModule, cache: MotionCache, methods: list[str]) -> dict:
    """``provenance.record`` for a table of ``methods`` of ``module`` on ``cache``: the
    checkpoint's file and step, each row's sampling plan and the split (the run's split file
    and its sha1, and a hash of the scored folder's take -> side assignment)."""
    split_file = module.cfg.data.split
    sides = {e["take"]: e["split"] for e in cache.manifest["takes"] if e.get("file")}
    return provenance.record(
        checkpoint=getattr(module, "loaded_from", None),
        plans={name: inference.plan_record(module, name) for name in methods},
        split={"name": cache.manifest.get("split"), "run_split_file": portable(str(split_file)),
               "run_split_file_sha1": provenance.file_sha1(split_file), "sides_sha1": provenance.sides_sha1(sides)},
    )


def test(checkpoint: str | Path, cache_dir: str | None = None, split: str = "test", out_dir: str | Path | None = None,
         methods: list[str] | None = None, overrides: list[str] = (), progress: bool = False,
         force: bool = False) -> dict[str, dict[str, float]]:
    """Protocol evaluation of a trained module on a prepared dataset's ``split``.

    ``cache_dir``: any prepared folder (default: the run's); the run's skeleton and
    normalisation are used, never the folder's. ``overrides``: ``sampler.*`` / ``eval.*``
    ``key=value`` items (e.g. ``sampler.steps=5``). Prints the table; writes
    ``metrics.json`` ({method: {metric: value}}) and ``metrics.md`` only into ``out_dir``
    when one is given, with ``scored_on.json`` saying what they were scored on; an ``out_dir``
    holding a table of something else is refused unless ``force`` (``scored.py``). A
    non-finite checkpoint or score is a NonFiniteError line; nothing is written then.
    ``progress``: a per-take bar on stderr.
    """
    module = load_module(checkpoint)
    wrong, total = nonfinite_count(module.state_dict().values())
    if wrong:
        raise NonFiniteError(f"checkpoint {checkpoint} holds {wrong:,} non-finite values of {total:,} "
                             "(a diverged run): it cannot be scored")
    own = to_container(module.cfg)
    if overrides:
        module.cfg = with_eval_overrides(module.cfg, list(overrides))
    cfg = module.cfg
    if methods:
        unknown = [m for m in methods if m not in module.method_names()]
        if unknown:
            raise ConfigError(f"{checkpoint} has no method {unknown[0]!r} (it has: {', '.join(module.method_names())})")
    out = check_output_dir(out_dir, "--out") if out_dir else None
    cache = run_cache(module, _usable_cache(cache_dir, cfg))
    sequences = cache.split_features(split)
    if not sequences:
        raise ValueError(f"{cache.root} has no {split!r} takes")
    if cfg.eval.takes:  # a part of the split, e.g. one motion type
        sequences = [s for s in sequences if re.search(cfg.eval.takes, s.name)]
        if not sequences:
            raise ValueError(f"eval.takes={cfg.eval.takes!r} finds none of {cache.root}'s {split!r} takes")
    if cfg.eval.shift_m:  # a probe, not the protocol: each take moved across the room
        sequences = [shifted(s, cfg.eval.shift_m) for s in sequences]
    if out is not None:  # what the table will be of, checked against what the folder holds
        names = methods or module.method_names()
        rows = [*names, *([f"{n}{IK_SUFFIX}" for n in names] if cfg.eval.arm_ik else []), "mean pose", "GT"]
        scored = ScoredOn(weights_stamp(module.state_dict()), portable(str(cache.root)), split,
                          [s.name for s in sequences], rows, to_container(cfg)["sampler"], cfg.eval.seed,
                          record=score_record(module, cache, names), shift_m=cfg.eval.shift_m)
        if not force:
            check_same_table(out, scored, own)
    results = _score(module, sequences, cache.offsets, cfg, methods, progress=progress)
    gt = evaluate_ground_truth(sequences)
    sources = {e["take"]: e["source"] for e in cache.manifest["takes"] if e.get("source")}
    table = render_table(results, gt)
    per_source = source_tables(results, gt, sources)  # "" when every take has one source
    table = f"{table}\n\n{per_source}" if per_source else table
    metrics = {r.method: r.mean for r in results + [gt]}
    check_finite_metrics(metrics, f"test of {checkpoint} on {split}")
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "metrics.json").write_text(json.dumps(metrics, indent=1, allow_nan=False))
        write_source_records(out, results + [gt], sources)  # metrics_by_source.json, per_take.json
        scored.write(out)
        # The cache as a portable path (relative to the project, or ${mocap:}/...), like config.yaml.
        (out / "metrics.md").write_text(f"{len(sequences)} {split} takes of {portable(str(cache.root))}\n\n{table}\n")
    print(f"{len(sequences)} {split} takes of {cache.root}\n\n{table}")
    return metrics

