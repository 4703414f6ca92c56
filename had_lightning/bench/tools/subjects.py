"""What the bench times: every method at a named size, with random weights, on random input.

A network's cost does not depend on its weights or on the values it is fed, so the bench
builds each method's ``MotionModule`` at a size (``Size``) and feeds it random tracker
windows; the trained runs are only needed where accuracy is measured.
"""

from __future__ import annotations

from dataclasses import replace
from enum import Enum
from pathlib import Path

import torch

from ...config import ExperimentConfig, Method, cpu_agrol, cpu_han, load_config, to_container
from ...geometry import SPARSE_DIM
from ...models import AGRoLConfig, AvatarPoserConfig, HANConfig
from ...training.module import MotionModule

#: The methods compared, in table order. HAD and HAN-SP come from one module (the pair).
MODELS = ("had", "han_sp", "agrol", "agrol_mlp", "avatarposer")
METHOD = {"had": Method.had, "han_sp": Method.had, "agrol": Method.agrol, "agrol_mlp": Method.agrol_mlp,
          "avatarposer": Method.avatarposer}


class Size(str, Enum):
    default = "default"  # the CPU-sized main job: config.cpu_han(), config.cpu_agrol()
    paper = "paper"  # the paper's: HANConfig(), AGRoLConfig() (D = 512)
    tiny = "tiny"  # seconds, for tests


def size_config(size: Size | str) -> ExperimentConfig:
    """The experiment config of ``size`` (AvatarPoser has one size: its paper's)."""
    size = Size(size)
    cfg = load_config()
    if size is Size.default:
        return replace(cfg, han=cpu_han(), agrol=cpu_agrol())
    if size is Size.paper:
        return replace(cfg, han=HANConfig(), agrol=AGRoLConfig(), avatarposer=AvatarPoserConfig())
    return load_config([], [
        "data.window=48", "han.latent_dim=32", "han.ife_blocks=1", "han.hmr_dim=16", "han.tfp_scales=[2,4]",
        "agrol.latent_dim=32", "agrol.num_blocks=2", "avatarposer.embed_dim=32", "avatarposer.ffn_dim=64",
        "avatarposer.head_hidden=32", "avatarposer.num_layers=1",
    ])


def build_modules(cfg: ExperimentConfig, seed: int = 0) -> dict[str, MotionModule]:
    """One eval-mode MotionModule per method of MODELS (HAD and HAN-SP share one)."""
    modules: dict[Method, MotionModule] = {}
    for method in dict.fromkeys(METHOD.values()):
        torch.manual_seed(seed)
        modules[method] = MotionModule(to_container(replace(cfg, method=method))).eval()
    return {name: modules[METHOD[name]] for name in MODELS}


def random_sparse(batch: int, frames: int, seed: int = 0) -> torch.Tensor:
    """(batch, frames, 54) a stand-in tracker input (the cost does not depend on the values)."""
    return torch.randn(batch, frames, SPARSE_DIM, generator=torch.Generator().manual_seed(seed))


def trained_module(checkpoint: str | Path | None) -> MotionModule | None:
    """The eval-mode module of a trained ``checkpoint``; None without one (or where it does not exist)."""
    if not checkpoint or not Path(checkpoint).exists():
        return None
    from ...inference.model import load_model

    return load_model(checkpoint)
