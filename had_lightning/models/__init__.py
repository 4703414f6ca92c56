"""The networks: HAN (HAN-SP, HAN-AP) and the baselines AGRoL, AGRoL-MLP, AvatarPoser.

Plain ``nn.Module``s with no Lightning in them; ``build_model`` is the one place a
network is built from its config.
"""

from __future__ import annotations

from dataclasses import replace
from enum import Enum
from typing import NamedTuple

import torch
from torch import nn

from .agrol import AGRoL, AGRoLConfig, AGRoLMLP
from .avatarposer import AvatarPoser, AvatarPoserConfig
from .blocks import BasicBlock, TimestepEmbedder, sinusoidal_embedding
from .han import HAN, HANConfig, HANOutput, HeadKind, HMRPartition, TFPUpsample, table2_variants, upper_body_feature_mask


class ModelKind(str, Enum):
    han = "han"
    agrol = "agrol"
    agrol_mlp = "agrol_mlp"
    avatarposer = "avatarposer"


ModelConfig = HANConfig | AGRoLConfig | AvatarPoserConfig

_CONFIG_OF: dict[ModelKind, type] = {
    ModelKind.han: HANConfig,
    ModelKind.agrol: AGRoLConfig,
    ModelKind.agrol_mlp: AGRoLConfig,
    ModelKind.avatarposer: AvatarPoserConfig,
}


def build_model(kind: ModelKind | str, config: ModelConfig | None = None) -> nn.Module:
    """The network of ``kind`` from ``config`` (its defaults, paper size, when None)."""
    kind = ModelKind(kind)
    expected = _CONFIG_OF[kind]
    config = expected() if config is None else config
    if not isinstance(config, expected):
        raise TypeError(f"{kind.value} takes a {expected.__name__}, got {type(config).__name__}")
    if kind is ModelKind.han:
        return HAN(config)
    if kind is ModelKind.agrol:
        return AGRoL(config)
    if kind is ModelKind.agrol_mlp:
        return AGRoLMLP(config)
    return AvatarPoser(config)


def count_parameters(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


class ParameterRow(NamedTuple):
    name: str
    params: int


def parameter_table() -> list[ParameterRow]:
    """Parameter counts of the compared networks at paper size (built on the meta device: no memory)."""
    rows = [
        ("HAN-SP", ModelKind.han, replace(HANConfig(), head=HeadKind.sp)),
        ("HAN-AP", ModelKind.han, replace(HANConfig(), head=HeadKind.ap)),
        ("AGRoL", ModelKind.agrol, AGRoLConfig()),
        ("AGRoL-MLP", ModelKind.agrol_mlp, AGRoLConfig()),
        ("AvatarPoser", ModelKind.avatarposer, AvatarPoserConfig()),
    ]
    with torch.device("meta"):
        return [ParameterRow(name, count_parameters(build_model(kind, cfg))) for name, kind, cfg in rows]


__all__ = [
    "AGRoL",
    "AGRoLConfig",
    "AGRoLMLP",
    "AvatarPoser",
    "AvatarPoserConfig",
    "BasicBlock",
    "HAN",
    "HANConfig",
    "HANOutput",
    "HeadKind",
    "HMRPartition",
    "TFPUpsample",
    "ModelConfig",
    "ModelKind",
    "ParameterRow",
    "TimestepEmbedder",
    "build_model",
    "count_parameters",
    "parameter_table",
    "sinusoidal_embedding",
    "table2_variants",
    "upper_body_feature_mask",
]
