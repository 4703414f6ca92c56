"""Which networks a method has, and which methods a trained model can be run as.

A *model* here is anything with the attributes of :class:`Model` (``training.MotionModule``
is one): inference reads the networks, the schedule and the normalisation off it and never
needs Lightning.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Protocol

import torch
from torch import nn

from ..config import ExperimentConfig, Method
from ..diffusion import NoiseSchedule
from ..models import AGRoL, AGRoLMLP, AvatarPoser, HAN, HeadKind

#: The methods sampled by the diffusion sampler (the others regress the motion directly).
DIFFUSION_METHODS = (Method.had, Method.han_sp, Method.han_ap, Method.agrol)


class Model(Protocol):
    """What inference reads off a trained model."""

    cfg: ExperimentConfig
    method: Method
    networks: nn.ModuleDict  # {network name: plain module}, as build_networks makes them
    schedule: NoiseSchedule
    mean: torch.Tensor  # (132,) target normalisation
    std: torch.Tensor  # (132,)
    upper_mask: torch.Tensor  # (132,) bool: the upper body's 6D features (PMR, Eq. 12)
    offsets: torch.Tensor  # (22, 3) the skeleton

    @property
    def device(self) -> torch.device: ...


def build_networks(cfg: ExperimentConfig) -> nn.ModuleDict:
    """The networks one ``fit`` of ``cfg.method`` trains, keyed by name."""
    frames = cfg.data.window  # the time-mixing convs fix N: the data's window rules
    han = replace(cfg.han, frames=frames)
    method = Method(cfg.method)
    if method is Method.had:
        return nn.ModuleDict({"han_sp": HAN(replace(han, head=HeadKind.sp)), "han_ap": HAN(replace(han, head=HeadKind.ap))})
    if method in (Method.han_sp, Method.han_ap):
        head = HeadKind.sp if method is Method.han_sp else HeadKind.ap
        return nn.ModuleDict({method.value: HAN(replace(han, head=head))})
    if method is Method.agrol:
        return nn.ModuleDict({"agrol": AGRoL(replace(cfg.agrol, frames=frames))})
    if method is Method.agrol_mlp:
        return nn.ModuleDict({"agrol_mlp": AGRoLMLP(replace(cfg.agrol, frames=frames))})
    return nn.ModuleDict({"avatarposer": AvatarPoser(cfg.avatarposer)})


def is_diffusion(model: Model) -> bool:
    """Whether ``model``'s networks are sampled (True) or regress the motion (False)."""
    return Method(model.method) in DIFFUSION_METHODS


def method_names(model: Model, ablations: bool = True) -> list[str]:
    """Every method ``model`` can be run as: HAD and each network alone, and with
    ``ablations`` the sampler's PMR-only and AMR-only plans (Table 3)."""
    if Method(model.method) is Method.had:
        return ["had", "han_sp", "han_ap"] + (["pmr_only", "amr_only"] if ablations else [])
    return list(model.networks.keys())


def default_method(model: Model) -> str:
    """HAD for the HAN pair, else the model's only network."""
    return method_names(model, ablations=False)[0]


def check_method(model: Model, method: str | None) -> str:
    """``method`` (default :func:`default_method`) if the model has it, else a ValueError."""
    method = method or default_method(model)
    if method not in method_names(model):
        raise ValueError(f"method {method!r} is not in this run; it has {method_names(model)}")
    return method
