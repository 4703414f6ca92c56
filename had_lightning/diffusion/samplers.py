"""Reverse diffusion with an x0-predicting denoiser: one step, and the plain loop.

The sampler never owns the network: a denoiser is any callable
``(x_t (B, N, K), t (B,) long, cond (B, N, C)) -> x0_hat (B, N, K)`` with t the ORIGINAL
training-step index (the respaced schedule's ``timesteps[k]``). Randomness comes only
from the ``torch.Generator`` passed in.

Inpainting: a window some of whose frames are known (:class:`KnownRows`) is sampled with
the known values put into the x0 estimate at every step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Callable, Sequence

import torch
from torch import Tensor

from .schedule import NoiseSchedule

Denoiser = Callable[[Tensor, Tensor, Tensor], Tensor]
#: One generator for the whole batch, or one per sample (see ``gaussian``).
Generators = torch.Generator | Sequence[torch.Generator]


class SamplerKind(str, Enum):
    ancestral = "ancestral"  # DDPM posterior step with the posterior variance: AGRoL's test-time sampler
    ddim = "ddim"  # Song et al. 2021; eta = 0 makes it deterministic


@dataclass
class KnownRows:
    """Frames of a window whose clean value is known: the sampler inpaints the others.

    x0: (B, N, K) the known clean values, in the sampler's space (the normalised features);
    only the known frames are read. mask: (B, N) or (N,) bool, True on a known frame.

    RePaint-style replacement (Lugmayr et al. 2022, "RePaint: Inpainting using Denoising
    Diffusion Probabilistic Models"), done on the x0 estimate, as these denoisers predict x0:
    at every reverse step the denoiser's x0_hat takes ``x0`` at the known frames before the
    step to x_{t-1}. RePaint puts the known values noised by q(x_{t-1} | x0) into x_{t-1}
    instead; here the posterior step q(x_{t-1} | x_t, x0) draws the known frames of x_{t-1},
    which has the same law when x_t's known frames follow q(x_t | x0) (nearly so for
    x_T ~ N(0, I), its ᾱ near 0, and then for every step after it). The unknown frames see the known ones through the network.
    No resampling (RePaint's jumps back): the network calls stay R. The sample's known
    frames are ``x0``'s exactly (:meth:`apply` on the last x too).
    """

    x0: Tensor
    mask: Tensor

    def apply(self, x0_hat: Tensor) -> Tensor:
        """(B, N, K) x0 estimate -> the same with the known frames set to ``x0``."""
        if self.x0.shape != x0_hat.shape or self.mask.shape not in (x0_hat.shape[:2], x0_hat.shape[1:2]):
            raise ValueError(f"known rows {tuple(self.x0.shape)}, mask {tuple(self.mask.shape)} for a sample of "
                             f"{tuple(x0_hat.shape)}: need (B, N, K) and (B, N) or (N,)")
        known = self.mask.to(device=x0_hat.device, dtype=torch.bool)[..., None]  # (B, N, 1) or (N, 1)
        return torch.where(known, self.x0.to(device=x0_hat.device, dtype=x0_hat.dtype), x0_hat)


def replace_known(x0_hat: Tensor, known: KnownRows | None) -> Tensor:
    """``known.apply(x0_hat)``; ``x0_hat`` itself (the very tensor) without known rows."""
    return x0_hat if known is None else known.apply(x0_hat)


def gaussian(shape: tuple[int, ...], like: Tensor, generator: Generators) -> Tensor:
    """N(0, I) of ``shape``, drawn on the generator's device and moved to ``like``'s device and
    dtype: a CPU generator gives the same numbers whatever device the networks run on.

    ``generator`` may also be one generator per sample (a sequence of ``shape[0]``): then
    every sample's noise is its own, whichever batch or process it is sampled in.
    """
    if isinstance(generator, torch.Generator):
        z = torch.randn(shape, generator=generator, device=generator.device)
    else:
        if len(generator) != shape[0]:
            raise ValueError(f"{len(generator)} generators for a batch of {shape[0]}")
        z = torch.stack([torch.randn(shape[1:], generator=g, device=g.device) for g in generator])
    return z.to(device=like.device, dtype=like.dtype)


def initial_noise(shape: tuple[int, ...], like: Tensor, generator: Generators, scale: float = 1.0) -> Tensor:
    """x_T ~ N(0, scale² I) of ``shape`` (``gaussian``'s draw, scaled). The draw is taken
    whatever ``scale`` (0 too), so the steps after it see the same noise stream; ``scale`` = 1
    is ``gaussian`` itself, bit for bit."""
    z = gaussian(shape, like, generator)
    return z if scale == 1.0 else z * scale


def model_timesteps(schedule: NoiseSchedule, k: int, like: Tensor) -> Tensor:
    """(B,) long: the original training index of local step k, for every sample of ``like``."""
    return torch.full((like.shape[0],), int(schedule.timesteps[k]), dtype=torch.long, device=like.device)


def ancestral_step(schedule: NoiseSchedule, x_t: Tensor, x0_hat: Tensor, k: int,
                   generator: Generators) -> Tensor:
    """Eq. (2): x_{k-1} ~ N(mu(x_t, x0_hat), sigma_k² I), mu the posterior mean; no noise at k = 0."""
    post = schedule.posterior(x0_hat, x_t, k)
    if k == 0:
        return post.mean
    return post.mean + torch.exp(0.5 * post.log_variance) * gaussian(tuple(x_t.shape), x_t, generator)


def ddim_step(schedule: NoiseSchedule, x_t: Tensor, x0_hat: Tensor, k: int, generator: Generators,
              eta: float = 0.0) -> Tensor:
    """DDIM: x_{k-1} = sqrt(ᾱ_prev) x0_hat + sqrt(1 - ᾱ_prev - σ²) eps_hat + σ z.

    eps_hat is the noise implied by x0_hat; σ = eta·sqrt((1-ᾱ_prev)/(1-ᾱ))·sqrt(1-ᾱ/ᾱ_prev).
    At k = 0, ᾱ_prev = 1 and the step returns x0_hat itself.
    """
    abar, abar_prev = float(schedule.alphas_cumprod[k]), float(schedule.alphas_cumprod_prev[k])
    eps = (x_t - math.sqrt(abar) * x0_hat) / math.sqrt(1 - abar)
    sigma = eta * math.sqrt((1 - abar_prev) / (1 - abar)) * math.sqrt(1 - abar / abar_prev)
    mean = math.sqrt(abar_prev) * x0_hat + math.sqrt(max(1 - abar_prev - sigma**2, 0.0)) * eps
    if sigma == 0.0 or k == 0:
        return mean
    return mean + sigma * gaussian(tuple(x_t.shape), x_t, generator)


def reverse_step(kind: SamplerKind, schedule: NoiseSchedule, x_t: Tensor, x0_hat: Tensor, k: int,
                 generator: Generators, eta: float = 0.0) -> Tensor:
    """One reverse step from local step k to k-1, given the x0 estimate at x_t."""
    if SamplerKind(kind) is SamplerKind.ddim:
        return ddim_step(schedule, x_t, x0_hat, k, generator, eta)
    return ancestral_step(schedule, x_t, x0_hat, k, generator)


def sample_loop(denoiser: Denoiser, cond: Tensor, schedule: NoiseSchedule, generator: Generators, *,
                motion_dim: int, kind: SamplerKind = SamplerKind.ancestral, eta: float = 0.0,
                known: KnownRows | None = None, noise_scale: float = 1.0) -> Tensor:
    """x_T ~ N(0, noise_scale² I) of shape (B, N, motion_dim), then R = schedule.num_steps reverse steps.

    ``schedule`` is already respaced (NoiseSchedule.respace); returns x_0: (B, N, motion_dim).
    ``known``: frames to inpaint around (:class:`KnownRows`); None: the plain sampler.
    ``noise_scale``: x_T's only (the steps' posterior noise is the schedule's).
    """
    x = initial_noise((*cond.shape[:-1], motion_dim), cond, generator, noise_scale)  # (B, N, K)
    for k in reversed(range(schedule.num_steps)):
        x0_hat = replace_known(denoiser(x, model_timesteps(schedule, k, x), cond), known)  # (B, N, K)
        x = reverse_step(kind, schedule, x, x0_hat, k, generator, eta)
    return replace_known(x, known)
