"""A network as the sampler's denoiser ``(x_t (B, N, 132), t (B,), cond (B, N, 54)) -> x0 (B, N, 132)``,
in PyTorch: fp32 or bf16 autocast, eager or ``torch.compile``d.

The sampler loop (``diffusion.composite_sample``) only ever sees these callables, so the
same loop drives any backend (``backends``: these, or ONNX Runtime sessions).
"""

from __future__ import annotations

from enum import Enum
from typing import Callable

import torch

from ..diffusion import SamplerConfig
from ..models import HANOutput
from .networks import Model

Denoiser = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


class InferencePrecision(str, Enum):
    """What a predictor runs the networks in (``predictors.predictor``'s ``precision``)."""

    fp32 = "fp32"
    # bf16 autocast: matmuls in bf16 (AMX); LayerNorm, the residual stream and the sampler in
    # fp32. A diffusion model's last step (t = 0, whose x0 estimate is the output) runs in
    # fp32: rounding the output to bf16 adds frame-to-frame noise that jitter, a third
    # difference x 60³, magnifies (+2.6 % jitter when every step is bf16, none this way).
    # 1.5-2x faster on batches of windows on this CPU, slower on one window (the casts
    # outweigh the matmuls); numbers in the README's "Speed" section.
    bf16 = "bf16"
    bf16_all = "bf16_all"  # bf16 at every step, the last too: what the fp32 last step buys


def inference_network(model: Model, name: str, compiled: bool) -> Callable:
    """``model.networks[name]``, or its ``torch.compile``d twin, made once per model."""
    net = model.networks[name]
    if not compiled:
        return net
    cache = model.__dict__.setdefault("_compiled_networks", {})  # a plain dict: not registered as submodules
    if name not in cache:
        cache[name] = torch.compile(net, dynamic=False)
    return cache[name]


def x0_denoiser(net: Callable, bf16: bool = False, last_t: int = 0, last_net: Callable | None = None) -> Denoiser:
    """A network as the sampler's denoiser: its x0 estimate (HAN's final) in fp32. With
    ``bf16``, under bf16 autocast at every step but the one at ``last_t`` (InferencePrecision),
    which runs ``last_net`` (the eager network when ``net`` is compiled: one fp32 step does
    not pay for a second compile)."""
    def call(x_t, t, cond):
        last = bf16 and int(t[0]) == last_t
        with torch.autocast(x_t.device.type, torch.bfloat16, enabled=bf16 and not last):
            out = (last_net if last and last_net is not None else net)(x_t, t, cond)
        out = out.final if isinstance(out, HANOutput) else out
        return out.float()
    return call


def torch_denoisers(model: Model, keys: dict[str, str], sampler: SamplerConfig,
                    precision: InferencePrecision | str = InferencePrecision.fp32, compiled: bool = False
                    ) -> dict[str, Denoiser]:
    """{sampler name: x0 denoiser of ``model.networks[key]``} for a plan (``plan.sampling_plan``)."""
    precision = InferencePrecision(precision)
    bf16 = precision is not InferencePrecision.fp32
    last_t = int(model.schedule.respace(sampler.steps).timesteps[0])  # the step that returns its x0
    last_t = -1 if precision is InferencePrecision.bf16_all else last_t
    return {k: x0_denoiser(inference_network(model, v, compiled), bf16, last_t, model.networks[v]) for k, v in keys.items()}
