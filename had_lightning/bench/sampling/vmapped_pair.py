"""PMR's two network calls as one: HAN-AP and HAN-SP vmapped over their stacked weights.

Both HANs of a PMR step see the same (x_t, t, c) (Eqs. 12-13), so their trunks (LSM,
IFE, TFP) and their HMRs, which have the same shapes, can run as one batched call
(``torch.func.stack_module_state`` + ``vmap``); only the prediction heads differ (SP
vs AP) and run apart. The bench times HAD with this pair against two plain calls; it is
not the default path because it is not faster here (see the README's "Speed").
"""

from __future__ import annotations

import copy
from dataclasses import replace
from typing import Callable

import torch
from torch import Tensor, nn
from torch.func import functional_call, stack_module_state, vmap

from ...config import ExperimentConfig
from ...diffusion import PairDenoiser, PhasePlan, composite_sample
from ...geometry import MOTION_DIM
from ...inference import InferencePrecision, predictor, window_generators
from ...models import HAN
from ...training.module import MotionModule
from ..tools.subjects import build_modules, random_sparse
from ..tools.timing import interleaved


class _Trunk(nn.Module):
    """A HAN up to its head: (x_t, t, c) -> (f_t embedding, f_I, f_T)."""

    def __init__(self, han: HAN):
        super().__init__()
        self.embed, self.lsm, self.ife, self.tfp = han.embed, han.lsm, han.ife, han.tfp

    def forward(self, x_t: Tensor, t: Tensor, cond: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        emb = self.embed(t).to(x_t.dtype)  # (B, D)
        f_l = self.lsm(x_t, cond, emb)
        f_i = self.ife(f_l, emb) if self.ife is not None else f_l
        f_t = self.tfp(f_i, emb) if self.tfp is not None else f_i
        return emb, f_i, f_t  # (B, D), (B, N, D), (B, N, D)


class _Refine(nn.Module):
    def __init__(self, han: HAN):
        super().__init__()
        self.hmr = han.hmr

    def forward(self, coarse: Tensor, emb: Tensor) -> Tensor:
        return self.hmr(coarse, emb) if self.hmr is not None else coarse


def _stacked(modules: list[nn.Module], in_dims: tuple) -> Callable:
    """Call the same-shaped ``modules`` as one vmapped call; outputs gain a leading (len,) axis."""
    params, buffers = stack_module_state(modules)
    base = copy.deepcopy(modules[0]).to("meta")

    def one(p, b, *args):
        return functional_call(base, (p, b), args)

    batched = vmap(one, in_dims=(0, 0, *in_dims))
    return lambda *args: batched(params, buffers, *args)


def vmap_pair(ap: HAN, sp: HAN) -> PairDenoiser:
    """(x_t, t, c) -> (x0 of HAN-AP, x0 of HAN-SP), both (B, N, K), in one batched call."""
    trunk = _stacked([_Trunk(ap), _Trunk(sp)], in_dims=(None, None, None))
    refine = _stacked([_Refine(ap), _Refine(sp)], in_dims=(0, 0))

    def pair(x_t: Tensor, t: Tensor, cond: Tensor) -> tuple[Tensor, Tensor]:
        emb, f_i, f_t = trunk(x_t, t, cond)  # (2, B, D), (2, B, N, D), (2, B, N, D)
        coarse = torch.stack([ap.head(f_i[0], f_t[0]), sp.head(f_i[1], f_t[1])])  # (2, B, N, K)
        final = refine(coarse, emb).float()  # (2, B, N, K)
        return final[0], final[1]

    return pair


def had_with_pair(module: MotionModule, precision: InferencePrecision | str = InferencePrecision.fp32,
                  seed: int | None = None) -> Callable[[Tensor], Tensor]:
    """``inference.predictor(module, "had")`` with PMR's two calls made by ``vmap_pair``: the same
    sampler, noise, precision rule (bf16 but for the last step) and de-normalisation."""
    ap, sp = module.networks["han_ap"], module.networks["han_sp"]
    sampler = replace(module.cfg.sampler, phases=PhasePlan.had)
    seed = module.cfg.eval.seed if seed is None else seed
    bf16 = InferencePrecision(precision) is InferencePrecision.bf16
    last_t = int(module.schedule.respace(sampler.steps).timesteps[0])

    def precise(call: Callable) -> Callable:
        def run(x_t, t, cond):
            with torch.autocast(x_t.device.type, torch.bfloat16, enabled=bf16 and int(t[0]) != last_t):
                return call(x_t, t, cond)
        return run

    pair = precise(vmap_pair(ap, sp))
    denoisers = {"ap": precise(lambda x, t, c: ap(x, t, c).final.float()),
                 "sp": precise(lambda x, t, c: sp(x, t, c).final.float())}

    def predict(sparse: Tensor) -> Tensor:
        with torch.inference_mode():
            x0 = composite_sample(denoisers, sparse, module.schedule, sampler, window_generators(sparse, seed),
                                  motion_dim=MOTION_DIM, upper_mask=module.upper_mask, pair_denoiser=pair)
        return x0 * module.std + module.mean

    predict.separate = predictor(module, "had", precision=precision, seed=seed)  # the reference it must match
    return predict


def pair_against_two_calls(cfg: ExperimentConfig, batches: list[int], precisions: tuple[str, ...], rounds: int
                           ) -> dict[str, dict[str, float]]:
    """ms per pose of HAD with the vmapped pair and with two calls, interleaved:
    {str(batch): {"<precision>/pair": ms, "<precision>/two_calls": ms}}."""

    module = build_modules(cfg)["had"]
    out = {}
    for batch in batches:
        sparse = random_sparse(batch, cfg.data.window)
        calls = {}
        for p in precisions:
            paired = had_with_pair(module, p)
            calls[f"{p}/pair"] = lambda f=paired: f(sparse)
            calls[f"{p}/two_calls"] = lambda f=paired.separate: f(sparse)
        timings = interleaved(calls, rounds=rounds)
        poses = batch * cfg.data.window
        out[str(batch)] = {k: t.median / poses * 1e3 for k, t in timings.items()}
    return out
