"""The experiment config: one dataclass tree, composed from the parts' own configs.

``load_config(files, overrides)`` builds it: dataclass defaults (the CPU-sized main
job), then each YAML file, then ``key=value`` overrides; ``experiment=NAME`` loads
``configs/experiment/NAME.yaml`` first. A misspelt key, a wrong type or a value out of
range stops with one line (``ConfigError``). Each part's config lives beside the code it
configures.

Paths (``PATH_KEYS``) are absolute in memory; relative ones in files and overrides are
relative to the project root. What runs store (``to_container``: a run's ``config.yaml``,
a checkpoint's hyper-parameters) holds them portably, and ``from_container`` resolves them
in this checkout: the rules are in ``paths.py``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from .data.config import REPO_ROOT, RESOURCE_ROOT, DataConfig
from .paths import MOCAP_MARK, PATH_KEYS, PROJECT_FOLDERS, absolute, localize, map_paths, mocap_root, portable  # noqa: F401
from .diffusion import SamplerConfig, ScheduleConfig
from .models import AGRoLConfig, AvatarPoserConfig, HANConfig
from .data.units import UNIT_CHOICES
from .models.losses import DiffusionLoss, PositionLossConfig

EXPERIMENT_DIR = RESOURCE_ROOT / "configs" / "experiment"


class Method(str, Enum):
    """What one ``fit`` trains."""

    had = "had"  # the HAN-SP / HAN-AP pair, sampled together by HAD
    han_sp = "han_sp"  # one HAN (Table 2 ablations use this with han.* switches)
    han_ap = "han_ap"
    agrol = "agrol"
    agrol_mlp = "agrol_mlp"
    avatarposer = "avatarposer"


class OptimizerKind(str, Enum):
    adam = "adam"
    adamw = "adamw"


class NonFinite(str, Enum):
    """What ``fit`` does with a non-finite loss or gradient (training/finite.py)."""

    stop = "stop"  # one error line naming the step; last.ckpt stays the last finite one; exit non-zero
    skip = "skip"  # no optimiser update for that batch, counted (train/skipped_nonfinite); non-finite weights still stop


@dataclass
class OptimConfig:
    optimizer: OptimizerKind = OptimizerKind.adam  # the paper: Adam (Sec. 4.3)
    lr: float = 3e-4  # the paper's base learning rate (Sec. 4.3)
    weight_decay: float = 0.0
    # Multiply the lr by decay_factor every decay_every steps (0: constant). AGRoL: /30
    # once after 225k steps; AvatarPoser: halve every 60k.
    decay_every: int = 0
    decay_factor: float = 1.0
    # Gradient-norm clip (0: none). AGRoL's official recipe has none (configs/experiment/agrol.yaml).
    grad_clip: float = 1.0
    # Warmup-stable-decay (training/schedule.py): the lr rises linearly over the first
    # warmup_steps, holds, and falls linearly to lr / cooldown_steps over the last
    # cooldown_steps of the fit (0 and 0: constant, every recipe here until its first decay
    # step). A cooldown can branch from a step checkpoint of a constant-lr fit
    # (train.branch_from), so every budget of one long fit becomes an annealed fit.
    warmup_steps: int = 0
    cooldown_steps: int = 0
    # Clip each network's gradient norm on its own (True), so the HAN pair trains as two
    # independent networks, as in the paper; False clips the pair's joint norm (what this
    # project did before: each network's step then depends on the other's gradients).
    clip_per_network: bool = True


@dataclass
class TrainConfig:
    optim: OptimConfig = field(default_factory=OptimConfig)
    # L_total = L_coarse + L_final (Eq. 16); False trains on L_final alone (Table 2 "w/o IS").
    intermediate_supervision: bool = True
    # The diffusion networks' x0 loss: AGRoL's per-joint L2 or Eq. (3)'s squared L2
    # (models/losses.py). Measured (RESULTS.md "Fidelity switches", 512 steps, val): the
    # squared L2 is worse on both counts (HAD 15.55 cm / jitter 63.6 against 15.25 / 38.1).
    loss: DiffusionLoss = DiffusionLoss.per_joint_l2
    # An FK position term (head-aligned, metres) on the x0 of HAD's HANs, AGRoL and
    # AGRoL-MLP, and an extra one on the wrists (models/losses.py PositionLossConfig; not in
    # the paper). The default is the wrists' term alone (hand_weight 10; the measured case is
    # PositionLossConfig's docstring); train.position_loss.hand_weight=0 is the recipe before it.
    position_loss: PositionLossConfig = field(default_factory=PositionLossConfig)
    # 32 epochs x 64 steps = 2048 optimiser steps: the shipped pretrained/had_default, the
    # largest budget of the budget curve (RESULTS.md). `make fit` on a quiet 2-core machine:
    # see README "Training" for the measured wall time.
    max_epochs: int = 32
    max_steps: int = -1
    # bf16-mixed: ~2.5x faster on this AMX CPU (the note on issue 5 gives its metric cost).
    precision: str = "bf16-mixed"
    seed: int = 0
    # torch.compile each network for training (inductor fuses the LayerNorm/SiLU/add/cast
    # work around the matmuls; ~1 min of compiling first). The same networks and checkpoints.
    # Measured (`bench --training-speedup`, bench.json "training_ways"): HAD 1.01-1.02x
    # samples/s on this AMD CPU, 1.19x on the Intel AMX one (`training_throughput`); it slows
    # AvatarPoser, whose experiment turns it off.
    compile: bool = True
    # checkpoints/last.ckpt is written at every epoch's end and, when > 0, every this many
    # optimiser steps too (0: epochs only): a killed fit loses at most that much work.
    checkpoint_every_n_steps: int = 0
    # Keep checkpoints/step_NNNNNN.ckpt (weights only) every this many steps, with the
    # training seconds each took in budgets.jsonl (0: none): one fit gives every budget of
    # the budget curve while the lr is constant (training/budget.py).
    keep_every_n_steps: int = 0
    # A step checkpoint of another fit (checkpoints/step_NNNNNN.ckpt) to go on from in this
    # run folder: its weights, optimiser state and place in the data, then this config's
    # schedule (a cooldown) to train.max_steps. None: start afresh (or resume last.ckpt).
    branch_from: str | None = None
    # An exponential moving average of the weights (training/ema.py; not in the paper): 0 off,
    # else its decay d < 1 (warmed up: min(d, (1 + n) / (10 + n)) after n steps). Validation,
    # best.ckpt and every checkpoint's weights are then the average.
    ema_decay: float = 0.0
    # A NaN/inf loss or gradient: stop (the default: a diverged run is never silent) or skip
    # the batch (no update, counted); non-finite weights stop either way (training/finite.py).
    on_nonfinite: NonFinite = NonFinite.stop


@dataclass
class EvalConfig:
    # The HAD validation callback's period (and at the last epoch). Validation draws its noise
    # from its own generators, so it never changes what a fit learns; with 4 the default fit
    # (32 epochs) validates 8 times, so training_curve.png is a curve and best.ckpt the best of
    # 8 (each ~40 s for the pair and its parts on 30 val takes here, ~5 min of a ~31 min fit;
    # HAD alone, the default: eval.val_parts, makes 10 of those 26 network calls). Long step-budget
    # fits set their own (the 16k campaign: 32, every 2048 steps).
    every_n_epochs: int = 4
    # Validate HAN-SP and HAN-AP alone too, beside HAD (val/han_sp/*, val/han_ap/*). Off: a
    # pair's validation runs HAD's 10 network calls a window instead of 26 (8 more for each
    # network alone, R = 8), ~60 % less validation time; val_metrics.md at the end scores the
    # parts either way.
    val_parts: bool = False
    # Windows per batch in the protocol loop (many windows at once is the fast path).
    batch_windows: int = 64
    # Seed of the sampler's noise, so a checkpoint always gives the same numbers.
    seed: int = 1234
    # Validate on at most this many val takes (0: all; the 4 h data has 281); the test command
    # uses all.
    max_sequences: int = 30
    # `test` also scores every method with each wrist put on its hand tracker by the arm IK
    # (geometry/arm_ik.py), as extra rows "<method>+ik"; the protocol rows stay network-only.
    arm_ik: bool = False
    # `test` moves every take this many metres along both horizontal axes first, trackers and
    # ground truth alike (data.features.shifted): head-aligned scores of a pose are unchanged,
    # so what moves is the model's response to where in the room the trackers are (issue 22
    # §2's input drift). 0: the protocol.
    shift_m: float = 0.0
    # `test` scores only the takes whose id this regular expression finds (re.search), e.g.
    # "_run_" for bandai2's running clips; scored_on.json lists the takes, so a part never
    # passes for the whole split. "": every take (the protocol).
    takes: str = ""


@dataclass
class TrainerConfig:
    accelerator: str = "cpu"
    # auto: the `fit` command on a CPU with >= 2 cores trains in 2 DDP processes of one
    # thread each (gloo): HAD 1.19x the samples/s of one process with two threads on a quiet
    # machine, 3.5x beside another job (two threads of one process wait on each other;
    # bench.json "training_ways"); in-process
    # callers (sweep trials, the Python API, tests) and other accelerators get Lightning's
    # "auto" (one CPU process; every GPU). An int is Lightning's devices. data.batch_size is
    # the optimiser's batch over all processes either way.
    devices: Any = "auto"
    strategy: str = "auto"
    num_nodes: int = 1
    log_every_n_steps: int = 10
    enable_progress_bar: bool = True
    deterministic: bool = False


class LoggerKind(str, Enum):
    csv = "csv"
    tensorboard = "tensorboard"
    wandb = "wandb"


@dataclass
class LoggerConfig:
    kinds: list[LoggerKind] = field(default_factory=lambda: [LoggerKind.csv])
    wandb_project: str = "had_lightning"
    # offline unless the user says otherwise; tests always use offline/disabled.
    wandb_mode: str = "offline"


def cpu_han() -> HANConfig:
    # The main job's HAN, sized so `make fit` trains the pair in <= 15 minutes on 2 cores.
    return HANConfig(latent_dim=192, ife_blocks=2, hmr_dim=96)


def cpu_agrol() -> AGRoLConfig:
    return AGRoLConfig(latent_dim=256, num_blocks=6)


@dataclass
class ExperimentConfig:
    name: str = "had"
    method: Method = Method.had
    run_dir: str = str(REPO_ROOT / "runs" / "had")
    data: DataConfig = field(default_factory=DataConfig)
    han: HANConfig = field(default_factory=cpu_han)
    agrol: AGRoLConfig = field(default_factory=cpu_agrol)
    avatarposer: AvatarPoserConfig = field(default_factory=AvatarPoserConfig)
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)
    sampler: SamplerConfig = field(default_factory=SamplerConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)


class ConfigError(ValueError):
    """A config that does not fit the dataclasses; ``str()`` is one line."""


def _one_line(err: OmegaConfBaseException) -> str:
    msg = str(err).splitlines()[0]
    key = getattr(err, "full_key", None)
    return f"config error at '{key}': {msg}" if key else f"config error: {msg}"


# ---- paths (the rules are in paths.py) ------------------------------------------------

def _paths_in_memory(cfg: ExperimentConfig, fn) -> ExperimentConfig:
    cfg.run_dir = fn(cfg.run_dir)
    d = cfg.data
    d.sources, d.mappings = [fn(s) for s in d.sources], [fn(m) for m in d.mappings]
    d.cache_dir, d.split = fn(d.cache_dir), fn(d.split)
    d.smplh_model = fn(d.smplh_model) if d.smplh_model else d.smplh_model
    t = cfg.train
    t.branch_from = fn(t.branch_from) if t.branch_from else t.branch_from
    return cfg


# ---- values --------------------------------------------------------------------------

#: Lightning's precision names that train on CPU or GPU.
PRECISIONS = ("32-true", "bf16-mixed", "16-mixed", "64-true", "bf16-true", "16-true", "32", "16", "bf16", "64")
ACCELERATORS = ("cpu", "gpu", "cuda", "mps", "auto")


def _logger_installed(kind: LoggerKind | str) -> bool:
    """The package a logger kind needs is importable (csv needs nothing beyond Lightning)."""
    import importlib.util

    package = {"csv": None, "tensorboard": "tensorboard", "wandb": "wandb"}[LoggerKind(kind).value]
    return package is None or importlib.util.find_spec(package) is not None


def _is_regex(pattern: str) -> bool:
    try:
        re.compile(pattern)
    except re.error:
        return False
    return True


def _devices_ok(devices: Any) -> bool:
    """Lightning's ``devices``: "auto", a count >= 1 (or -1: all), or a non-empty list of ids."""
    if isinstance(devices, str):
        return devices == "auto" or (devices.lstrip("-").isdigit() and (int(devices) >= 1 or int(devices) == -1))
    if isinstance(devices, bool):
        return False
    if isinstance(devices, int):
        return devices >= 1 or devices == -1
    return isinstance(devices, (list, tuple)) and len(devices) > 0


def validate(cfg: ExperimentConfig) -> ExperimentConfig:
    """``cfg`` if every value is in range, else ConfigError naming the first key that is not."""
    t, d, e, o = cfg.train, cfg.data, cfg.eval, cfg.train.optim
    checks = [
        ("train.precision", str(t.precision) in PRECISIONS, f"{t.precision!r} is not a precision (one of {', '.join(PRECISIONS[:5])})"),
        ("train.max_epochs", t.max_epochs >= 1 or (t.max_epochs == -1 and t.max_steps >= 1),
         f"{t.max_epochs} (need >= 1, or -1 with train.max_steps > 0)"),
        ("train.max_steps", t.max_steps == -1 or t.max_steps >= 1, f"{t.max_steps} (need >= 1, or -1: no step limit)"),
        ("train.keep_every_n_steps", t.keep_every_n_steps >= 0, f"{t.keep_every_n_steps} (need >= 0; 0: none)"),
        ("train.checkpoint_every_n_steps", t.checkpoint_every_n_steps >= 0, f"{t.checkpoint_every_n_steps} (need >= 0; 0: epochs only)"),
        ("train.optim.lr", o.lr >= 0, f"{o.lr} (need >= 0)"),
        ("train.ema_decay", 0.0 <= t.ema_decay < 1.0, f"{t.ema_decay} (need 0 <= d < 1; 0: no average)"),
        ("train.optim.grad_clip", o.grad_clip >= 0, f"{o.grad_clip} (need >= 0; 0: no clipping)"),
        ("train.optim.warmup_steps", o.warmup_steps >= 0, f"{o.warmup_steps} (need >= 0; 0: none)"),
        ("train.optim.cooldown_steps", o.cooldown_steps >= 0, f"{o.cooldown_steps} (need >= 0; 0: none)"),
        # (a step decay beyond the fit's last step never fires: AGRoL's 225k in a cooldown branch)
        ("train.optim.cooldown_steps", not (o.cooldown_steps or o.warmup_steps) or not o.decay_every
         or 1 <= t.max_steps <= o.decay_every,
         "a warmup/cooldown and train.optim.decay_every within the fit are two schedules: use one"),
        ("train.branch_from", t.branch_from is None or t.max_steps >= 1,
         "a branch needs train.max_steps (where its schedule ends)"),
        ("trainer.devices", _devices_ok(cfg.trainer.devices),
         f"{cfg.trainer.devices!r} (need auto, a positive count, or a list of device ids)"),
        ("data.batch_size", d.batch_size >= 1, f"{d.batch_size} (need >= 1)"),
        ("data.samples_per_epoch", d.samples_per_epoch >= d.batch_size,
         f"{d.samples_per_epoch} is fewer than one batch (data.batch_size={d.batch_size})"),
        ("data.window", d.window >= 2, f"{d.window} (need >= 2 frames)"),
        ("data.num_workers", d.num_workers >= 0, f"{d.num_workers} (need >= 0)"),
        ("data.unit", d.unit in UNIT_CHOICES, f"{d.unit!r} is not a length unit (one of {', '.join(UNIT_CHOICES)})"),
        ("logger.kinds", all(_logger_installed(k) for k in cfg.logger.kinds),
         "; ".join(f"{LoggerKind(k).value} needs pip install 'had_lightning[{LoggerKind(k).value}]'"
                   for k in cfg.logger.kinds if not _logger_installed(k))),
        ("sampler.noise_scale", math.isfinite(cfg.sampler.noise_scale) and cfg.sampler.noise_scale >= 0,
         f"{cfg.sampler.noise_scale} (need a finite scale >= 0; 1: x_T ~ N(0, I))"),
        ("sampler.samples", cfg.sampler.samples >= 1, f"{cfg.sampler.samples} (need >= 1 samples per window)"),
        ("eval.every_n_epochs", e.every_n_epochs >= 1, f"{e.every_n_epochs} (need >= 1)"),
        ("eval.batch_windows", e.batch_windows >= 1, f"{e.batch_windows} (need >= 1)"),
        ("eval.max_sequences", e.max_sequences >= 0, f"{e.max_sequences} (need >= 0; 0: all)"),
        ("eval.takes", _is_regex(e.takes), f"{e.takes!r} is not a regular expression"),
        ("trainer.accelerator", cfg.trainer.accelerator in ACCELERATORS,
         f"{cfg.trainer.accelerator!r} is not an accelerator (one of {', '.join(ACCELERATORS)})"),
        ("trainer.log_every_n_steps", cfg.trainer.log_every_n_steps >= 1, f"{cfg.trainer.log_every_n_steps} (need >= 1)"),
        ("trainer.num_nodes", cfg.trainer.num_nodes >= 1, f"{cfg.trainer.num_nodes} (need >= 1)"),
    ]
    checks += [(f"data.augment.{name}", False, why) for name, why in d.augment.check()]
    for key, ok, why in checks:
        if not ok:
            raise ConfigError(f"config error at '{key}': {why}")
    return cfg


# ---- loading and storing -------------------------------------------------------------

def load_config(files: list[str | Path] = (), overrides: list[str] = ()) -> ExperimentConfig:
    """Defaults < experiment=NAME < each file < key=value overrides -> ExperimentConfig."""
    overrides = list(overrides)
    experiments = [o.split("=", 1)[1] for o in overrides if o.startswith("experiment=")]
    overrides = [o for o in overrides if not o.startswith("experiment=")]
    layers: list[Path] = []
    for name in experiments:
        path = EXPERIMENT_DIR / f"{name}.yaml"
        if not path.exists():
            known = ", ".join(sorted(p.stem for p in EXPERIMENT_DIR.glob("*.yaml")))
            raise ConfigError(f"config error: no experiment {name!r} (known: {known})")
        layers.append(path)
    layers += [Path(f) for f in files]
    try:
        cfg = OmegaConf.structured(ExperimentConfig)
        for path in layers:
            if not path.is_file():
                raise ConfigError(f"config error: no such file {path}")
            cfg = OmegaConf.merge(cfg, _load_yaml(path))
        for item in overrides:
            if "=" not in item:
                raise ConfigError(f"config error: override {item!r} is not key=value")
        cfg = OmegaConf.merge(cfg, OmegaConf.from_dotlist(overrides))
        return validate(_paths_in_memory(OmegaConf.to_object(cfg), absolute))
    except OmegaConfBaseException as err:
        raise ConfigError(_one_line(err)) from None


def _load_yaml(path: Path) -> DictConfig:
    """A config file as OmegaConf reads it, or one line naming the file and its fault."""
    import yaml

    try:
        data = OmegaConf.load(path)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise ConfigError(f"config error: {path}{where}: not valid YAML ({problem})") from None
    except (UnicodeDecodeError, OSError) as err:
        raise ConfigError(f"config error: {path}: unreadable ({err.__class__.__name__})") from None
    if not isinstance(data, DictConfig):
        raise ConfigError(f"config error: {path}: holds a {type(data).__name__}, not a mapping of config keys")
    return data


def apply_overrides(cfg: ExperimentConfig, overrides: list[str]) -> ExperimentConfig:
    """``cfg`` with ``key=value`` overrides merged in, checked as ``load_config`` checks them."""
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"config error: override {item!r} is not key=value")
    try:
        merged = OmegaConf.merge(OmegaConf.structured(cfg), OmegaConf.from_dotlist(list(overrides)))
        return validate(_paths_in_memory(OmegaConf.to_object(merged), absolute))
    except OmegaConfBaseException as err:
        raise ConfigError(_one_line(err)) from None


#: Config groups an evaluation may change on a trained model: how it is sampled and scored.
EVAL_OVERRIDE_GROUPS = ("sampler", "eval")


def with_eval_overrides(cfg: ExperimentConfig, overrides: list[str]) -> ExperimentConfig:
    """``cfg`` with ``sampler.*`` / ``eval.*`` overrides (Tables 3 and 4: no retraining)."""
    for item in overrides:
        if item.split("=", 1)[0].split(".", 1)[0] not in EVAL_OVERRIDE_GROUPS:
            raise ConfigError(f"config error: {item!r}: an evaluation can only change "
                              f"{', '.join(g + '.*' for g in EVAL_OVERRIDE_GROUPS)} (the rest needs a new fit)")
    return apply_overrides(cfg, overrides)


#: Keys whose default changed after runs were stored without them: a stored config that
#: lacks one meant the value before the change (so an old checkpoint builds the networks and
#: the training it was made with). key path -> the former default.
FORMER_DEFAULTS = {
    ("han", "tfp_upsample"): "time_mlp",  # default interp_mlp since issue 13's measurement
    ("train", "optim", "clip_per_network"): False,  # runs before issue 13 clipped the pair jointly
    # the 6D loss alone: runs before train.position_loss existed (its default is now the wrists' term)
    ("train", "position_loss"): {"weight": 0.0, "hand_weight": 0.0},
}


def _with_former_defaults(data: dict) -> dict:
    """``data`` with FORMER_DEFAULTS filled in where a stored section lacks the key (a copy)."""
    import copy

    data = copy.deepcopy(data)
    for path, value in FORMER_DEFAULTS.items():
        node = data
        for name in path[:-1]:
            node = node.get(name) if isinstance(node, dict) else None
        if isinstance(node, dict) and path[-1] not in node:
            node[path[-1]] = copy.deepcopy(value)  # a section (position_loss) is not shared between calls
    return data


def from_container(data: dict) -> ExperimentConfig:
    """A stored plain-dict config (checkpoint, run folder) -> ExperimentConfig, or ConfigError.

    Its paths are resolved in this checkout (``localize``): relative ones against the
    project root, ``${mocap:}`` against the mocap root, another checkout's mapped here.
    """
    if not isinstance(data, dict):
        raise ConfigError(f"config error: a stored config is a mapping of keys, not a {type(data).__name__}")
    data = _with_former_defaults(data)
    try:
        cfg = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(ExperimentConfig), data))
    except OmegaConfBaseException as err:
        raise ConfigError(
            _one_line(err) + " (the checkpoint was written by a different version of the config;"
            " re-train, or fix the key in its config.yaml)"
        ) from None
    return _paths_in_memory(cfg, localize)


def to_container(cfg: ExperimentConfig | DictConfig) -> dict:
    """Plain dict (enums as strings), paths in their portable form: what checkpoints and run
    folders store."""
    return map_paths(OmegaConf.to_container(OmegaConf.structured(cfg), enum_to_str=True), portable)


def to_yaml(cfg: ExperimentConfig) -> str:
    """The portable YAML a run folder's ``config.yaml`` holds."""
    return OmegaConf.to_yaml(OmegaConf.create(to_container(cfg)))
