"""HAD's composite sampler (Sec. 3.3, Fig. 3): PMR for the first Rp steps, AMR for the last Ra.

- PMR, Eqs. (12)-(13): m_a (HAN-AP) and m_s (HAN-SP) both see the same x_t; the upper
  body's features are taken from m_a's estimate, the lower body's from m_s's, and one
  posterior step is taken from the merged x0 estimate. This equals merging the two
  samples of Eqs. (12)-(13): the posterior mean is affine in x0 feature by feature and the
  noise of each feature is independent either way.
- AMR, Eqs. (14)-(15): m_a at one step, m_s at the next, in turn, starting with m_a.

The networks are callables looked up by name ("ap", "sp"); with one network
(HAN-SP alone, AGRoL) the same loop runs the plain sampler. Nothing here knows the
skeleton: the caller passes the upper-body feature mask.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable, Mapping

import torch
from torch import Tensor

from .samplers import (Denoiser, Generators, KnownRows, SamplerKind, initial_noise, model_timesteps, replace_known,
                       reverse_step)
from .schedule import NoiseSchedule

#: ``(x_t, t, cond) -> (x0_ap, x0_sp)``: both networks of a PMR step in one call (e.g. one batch).
PairDenoiser = Callable[[Tensor, Tensor, Tensor], tuple[Tensor, Tensor]]


class PhasePlan(str, Enum):
    had = "had"  # Rp PMR steps, then Ra AMR steps (the paper's HAD)
    pmr_only = "pmr_only"  # Table 3 "PMR": all R steps parallel
    amr_only = "amr_only"  # Table 3 "AMR": all R steps alternating AP, SP, ...
    single = "single"  # one network for every step (HAN-SP alone, AGRoL)


class StepKind(str, Enum):
    pmr = "pmr"  # Eqs. (12)-(13)
    ap = "ap"  # Eq. (14): m_a alone
    sp = "sp"  # Eq. (15): m_s alone
    single = "single"  # the only network


@dataclass
class SamplerConfig:
    steps: int = 8  # R: Table 4's best setting (25 % PMR, R = 8)
    # Share of the R steps given to PMR: Rp = floor(share·R + 0.5) (round half up, so
    # 25 % of 8 is 2 and 25 % of 5 is 1); Ra = R - Rp. Table 4's best: 25 %.
    pmr_share: float = 0.25
    phases: PhasePlan = PhasePlan.had
    kind: SamplerKind = SamplerKind.ancestral  # Eqs. (12)-(15) are posterior steps with sigma_t², as AGRoL
    eta: float = 0.0  # DDIM's noise scale (kind = ddim only); 0: deterministic
    # x_T ~ N(0, noise_scale² I): 1 the paper's start; < 1 a tighter start (issue 22 §2's
    # diagnosis), 0 a deterministic one. Only x_T: the posterior steps' noise is unchanged.
    noise_scale: float = 1.0
    # K: samples per window, drawn with different noise and averaged in 6D, then each joint
    # made a rotation again (inference.predictor); 1 the paper's single sample. K x the calls.
    samples: int = 1


def pmr_steps(steps: int, share: float) -> int:
    """Rp = floor(share·R + 0.5), clamped to 0..R."""
    return min(max(int(math.floor(share * steps + 0.5)), 0), steps)


def step_plan(config: SamplerConfig) -> list[StepKind]:
    """What each of the R steps runs, in sampling order (first entry: the step from x_T)."""
    r, plan = config.steps, PhasePlan(config.phases)
    if plan is PhasePlan.single:
        return [StepKind.single] * r
    rp = {PhasePlan.had: pmr_steps(r, config.pmr_share), PhasePlan.pmr_only: r, PhasePlan.amr_only: 0}[plan]
    amr = [StepKind.ap if i % 2 == 0 else StepKind.sp for i in range(r - rp)]  # Eqs. (14)-(15)
    return [StepKind.pmr] * rp + amr


def denoiser_calls(config: SamplerConfig) -> int:
    """Network evaluations per window with separate networks: 2·Rp + Ra (1 per step when single)."""
    return sum(2 if s is StepKind.pmr else 1 for s in step_plan(config))


def merge_upper_lower(x0_ap: Tensor, x0_sp: Tensor, upper_mask: Tensor) -> Tensor:
    """PMR's merge: upper-body features (mask True) from AP, the rest from SP. (..., K) each, mask (K,)."""
    return torch.where(upper_mask, x0_ap, x0_sp)


def composite_sample(
    denoisers: Mapping[str, Denoiser],
    cond: Tensor,
    schedule: NoiseSchedule,
    config: SamplerConfig,
    generator: Generators,
    *,
    motion_dim: int,
    upper_mask: Tensor | None = None,
    pair_denoiser: PairDenoiser | None = None,
    known: KnownRows | None = None,
) -> Tensor:
    """cond: (B, N, C) -> x_0: (B, N, motion_dim), from x_T ~ N(0, config.noise_scale² I).

    denoisers: {"ap": m_a, "sp": m_s} for the HAD plans; exactly one entry for ``single``.
    schedule: the training schedule; it is respaced to ``config.steps`` here (respacing an
    already respaced schedule of that length changes nothing). upper_mask: (motion_dim,)
    bool, needed when any step is PMR. pair_denoiser: if given, PMR steps call it once
    instead of calling m_a and m_s apart. known: frames to inpaint around (``KnownRows``:
    (B, N, motion_dim) normalised values, (B, N) or (N,) mask), put into every step's x0
    estimate, after PMR's merge; None: the plain sampler, bit for bit. One sample per row of
    ``cond``: ``config.samples`` is the predictor's to draw.
    """
    plan = step_plan(config)
    spaced = schedule.respace(config.steps)
    if StepKind.pmr in plan:
        if upper_mask is None or upper_mask.shape != (motion_dim,):
            raise ValueError(f"PMR needs upper_mask of shape ({motion_dim},)")
        upper_mask = upper_mask.to(device=cond.device, dtype=torch.bool)
    if PhasePlan(config.phases) is PhasePlan.single and len(denoisers) != 1:
        raise ValueError(f"single mode takes one denoiser, got {sorted(denoisers)}")

    def net(name: str) -> Denoiser:
        if name not in denoisers:
            raise KeyError(f"the {config.phases} plan needs a denoiser named {name!r}; got {sorted(denoisers)}")
        return denoisers[name]

    x = initial_noise((*cond.shape[:-1], motion_dim), cond, generator, config.noise_scale)  # x_T: (B, N, K)
    for k, kind in zip(reversed(range(spaced.num_steps)), plan):
        t = model_timesteps(spaced, k, x)  # (B,) original indices
        if kind is StepKind.pmr:
            x0_ap, x0_sp = pair_denoiser(x, t, cond) if pair_denoiser is not None else (net("ap")(x, t, cond),
                                                                                        net("sp")(x, t, cond))
            x0_hat = merge_upper_lower(x0_ap, x0_sp, upper_mask)  # Eqs. (12)-(13)
        elif kind is StepKind.single:
            x0_hat = next(iter(denoisers.values()))(x, t, cond)
        else:
            x0_hat = net(kind.value)(x, t, cond)  # Eq. (14) for ap, Eq. (15) for sp
        x0_hat = replace_known(x0_hat, known)  # inpainting (KnownRows): the known frames' x0
        x = reverse_step(config.kind, spaced, x, x0_hat, k, generator, config.eta)  # (B, N, K)
    return replace_known(x, known)
