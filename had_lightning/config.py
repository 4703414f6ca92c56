"""The experiment config: one dataclass tree, composed from the parts' own configs.

``load_config(files, overrides)`` builds it: dataclass defaults (the CPU-sized main
job), then each YAML file, then ``key=value`` overrides; ``experiment=NAME`` loads
``configs/experiment/NAME.yaml`` first. A misspelt key or a wrong type stops with one
line (``ConfigError``). Each part's config lives beside the code it configures.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from .data.datamodule import REPO_ROOT, DataConfig
from .diffusion import SamplerConfig, ScheduleConfig
from .models import AGRoLConfig, AvatarPoserConfig, HANConfig

EXPERIMENT_DIR = REPO_ROOT / "configs" / "experiment"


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


@dataclass
class OptimConfig:
    optimizer: OptimizerKind = OptimizerKind.adam  # the paper: Adam (Sec. 4.3)
    lr: float = 3e-4  # the paper's base learning rate (Sec. 4.3)
    weight_decay: float = 0.0
    # Multiply the lr by decay_factor every decay_every steps (0: constant). AGRoL: /30
    # once after 225k steps; AvatarPoser: halve every 60k.
    decay_every: int = 0
    decay_factor: float = 1.0
    grad_clip: float = 1.0


@dataclass
class TrainConfig:
    optim: OptimConfig = field(default_factory=OptimConfig)
    # L_total = L_coarse + L_final (Eq. 16); False trains on L_final alone (Table 2 "w/o IS").
    intermediate_supervision: bool = True
    # 16 epochs x 64 steps: the shipped pretrained/had_default. `make fit` on a quiet
    # 2-core machine: see README "Training" for the measured wall time.
    max_epochs: int = 16
    max_steps: int = -1
    # bf16-mixed: ~2.5x faster on this AMX CPU (the note on issue 5 gives its metric cost).
    precision: str = "bf16-mixed"
    seed: int = 0


@dataclass
class EvalConfig:
    every_n_epochs: int = 3  # the HAD validation callback's period
    # Windows per batch in the protocol loop (many windows at once is the fast path).
    batch_windows: int = 64
    # Seed of the sampler's noise, so a checkpoint always gives the same numbers.
    seed: int = 1234
    # Validate on at most this many val takes (0: all); the test command uses all.
    max_sequences: int = 0


@dataclass
class TrainerConfig:
    accelerator: str = "cpu"
    devices: Any = 1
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
            if not path.exists():
                raise ConfigError(f"config error: no such file {path}")
            cfg = OmegaConf.merge(cfg, OmegaConf.load(path))
        for item in overrides:
            if "=" not in item:
                raise ConfigError(f"config error: override {item!r} is not key=value")
        cfg = OmegaConf.merge(cfg, OmegaConf.from_dotlist(overrides))
        return OmegaConf.to_object(cfg)
    except OmegaConfBaseException as err:
        raise ConfigError(_one_line(err)) from None


def apply_overrides(cfg: ExperimentConfig, overrides: list[str]) -> ExperimentConfig:
    """``cfg`` with ``key=value`` overrides merged in, checked as ``load_config`` checks them."""
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"config error: override {item!r} is not key=value")
    try:
        merged = OmegaConf.merge(OmegaConf.structured(cfg), OmegaConf.from_dotlist(list(overrides)))
        return OmegaConf.to_object(merged)
    except OmegaConfBaseException as err:
        raise ConfigError(_one_line(err)) from None


def from_container(data: dict) -> ExperimentConfig:
    """A saved plain-dict config (checkpoint, run folder) -> ExperimentConfig, or ConfigError."""
    try:
        return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(ExperimentConfig), data))
    except OmegaConfBaseException as err:
        raise ConfigError(
            _one_line(err) + " (the checkpoint was written by a different version of the config;"
            " re-train, or fix the key in its config.yaml)"
        ) from None


def to_container(cfg: ExperimentConfig | DictConfig) -> dict:
    """Plain dict (enums as strings): what checkpoints and run folders store."""
    return OmegaConf.to_container(OmegaConf.structured(cfg), enum_to_str=True)


def to_yaml(cfg: ExperimentConfig) -> str:
    return OmegaConf.to_yaml(OmegaConf.structured(cfg))
