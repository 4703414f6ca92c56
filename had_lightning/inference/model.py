"""A trained run as inference runs it, with no Lightning: :class:`TrainedModel` and :func:`load_model`.

A checkpoint of ``fit`` holds the experiment config (``hyper_parameters.config``) and the
module's ``state_dict``: the networks under ``networks.*`` and four buffers (``mean``,
``std``: the target normalisation; ``offsets``: the skeleton; ``upper_mask``: PMR's upper
body). ``TrainedModel`` is those, and nothing of training: the same state_dict keys as
``training.MotionModule``, so it loads every checkpoint ``fit`` writes and its weights
hash (``training.scored.weights_stamp``) is the module's. The apps and the Python API run
it, so inference needs torch but not Lightning or torchmetrics.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from ..config import ConfigError, ExperimentConfig, Method, from_container
from ..data.dataset import MotionCache, Normalizer
from ..diffusion import NoiseSchedule, SamplerConfig
from ..geometry import MOTION_DIM, NUM_JOINTS
from ..models import upper_body_feature_mask
from ..paths import portable
from .checkpoints import first_line, read_checkpoint
from .networks import build_networks, is_diffusion, method_names
from .predictors import Predictor, predictor


def checkpoint_config(ckpt: dict, checkpoint: str | Path) -> ExperimentConfig:
    """The experiment config a checkpoint was trained with, or one ConfigError line."""
    try:
        return from_container(ckpt["hyper_parameters"]["config"])
    except ConfigError as err:
        raise ConfigError(f"checkpoint {checkpoint}: {err}") from None


def load_weights(target: nn.Module, ckpt: dict, checkpoint: str | Path) -> None:
    """``ckpt``'s state_dict into ``target``, or one ConfigError line when they do not match."""
    try:
        target.load_state_dict(ckpt["state_dict"])
    except (RuntimeError, KeyError) as err:
        raise ConfigError(f"checkpoint {checkpoint} does not match this code's networks: {first_line(err)}") from None


def loaded_from(ckpt: dict, checkpoint: str | Path) -> dict:
    """What results files record of the checkpoint: its file (portable), step and epoch."""
    return {"checkpoint": portable(str(Path(checkpoint).resolve())), "step": ckpt.get("global_step"),
            "epoch": ckpt.get("epoch")}


class TrainedModel(nn.Module):
    """A trained run's networks, schedule and buffers (:class:`networks.Model`), in eval mode.

    ``predictor(name)``: sparse (B, N, 54) -> real 6D (B, N, 132) for any of
    ``method_names()``; ``cfg`` is the run's config (its ``sampler`` may be changed in place).
    """

    def __init__(self, cfg: ExperimentConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.method = Method(cfg.method)
        self.networks = build_networks(cfg)
        self.schedule = NoiseSchedule.from_config(cfg.schedule)
        self.register_buffer("mean", torch.zeros(MOTION_DIM))  # (132,) target normalisation
        self.register_buffer("std", torch.ones(MOTION_DIM))
        self.register_buffer("offsets", torch.zeros(NUM_JOINTS, 3))  # (22, 3) the skeleton
        self.register_buffer("upper_mask", upper_body_feature_mask())
        self.loaded_from: dict | None = None
        self.eval()

    @property
    def device(self) -> torch.device:
        return self.mean.device

    @property
    def is_diffusion(self) -> bool:
        return is_diffusion(self)

    def method_names(self, ablations: bool = True) -> list[str]:
        return method_names(self, ablations)

    def predictor(self, name: str, sampler: SamplerConfig | None = None, seed: int | None = None,
                  **options) -> Predictor:
        return predictor(self, name, sampler, seed, **options)


def load_model(checkpoint: str | Path) -> TrainedModel:
    """A ``fit`` checkpoint -> :class:`TrainedModel` in eval mode, or one clear error line."""
    ckpt = read_checkpoint(checkpoint)
    model = TrainedModel(checkpoint_config(ckpt, checkpoint))
    load_weights(model, ckpt, checkpoint)
    model.loaded_from = loaded_from(ckpt, checkpoint)
    return model.eval()


def run_cache(model, cache_dir: str | Path) -> MotionCache:
    """``cache_dir`` opened with the run's own skeleton and normalisation (from its checkpoint),
    so any folder of prepared takes (no training takes needed) scores the run as its own did.
    ``model``: a :class:`TrainedModel` or a ``training.MotionModule``."""
    return MotionCache(cache_dir, model.cfg.data.skeleton, offsets=model.offsets.double(),
                       normalizer=Normalizer(model.mean.clone(), model.std.clone()))
