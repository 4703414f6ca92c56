"""The noise schedule: forward noising q(x_t | x_0) and the posterior q(x_{t-1} | x_t, x_0).

Math as in improved-diffusion (Nichol & Dhariwal 2021), which AGRoL runs; quantities
are held in float64 and cast to the data's dtype and device where they are used.
A schedule may be *respaced*: R of the T training steps, with ``timesteps`` mapping
its local step k = 0..R-1 to the original index a network was trained on.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import torch
from torch import Tensor


class ScheduleKind(str, Enum):
    cosine = "cosine"  # Nichol & Dhariwal 2021; AGRoL's
    linear = "linear"  # Ho et al. 2020 (DDPM)


@dataclass
class ScheduleConfig:
    kind: ScheduleKind = ScheduleKind.cosine  # AGRoL's schedule (protocol.md)
    steps: int = 1000  # T: AGRoL's 1000 training steps


def cosine_betas(steps: int, s: float = 0.008, max_beta: float = 0.999) -> Tensor:
    """(T,) float64: beta_i = 1 - abar((i+1)/T)/abar(i/T), abar(u) = cos²((u+s)/(1+s)·π/2), clipped."""
    def f(u: float) -> float:
        return math.cos((u + s) / (1 + s) * math.pi / 2) ** 2

    betas = [min(1 - f((i + 1) / steps) / f(i / steps), max_beta) for i in range(steps)]
    return torch.tensor(betas, dtype=torch.float64)


def linear_betas(steps: int) -> Tensor:
    """(T,) float64: DDPM's 1e-4 .. 0.02 at T=1000, scaled by 1000/T (improved-diffusion)."""
    scale = 1000 / steps
    return torch.linspace(scale * 1e-4, scale * 0.02, steps, dtype=torch.float64)


@dataclass
class Posterior:
    """q(x_{t-1} | x_t, x_0) = N(mean, variance I); variance and log_variance broadcast to mean."""

    mean: Tensor
    variance: Tensor
    log_variance: Tensor


class NoiseSchedule:
    """betas: (R,) float64 over the steps ``timesteps`` (R,) long of the training schedule."""

    def __init__(self, betas: Tensor, timesteps: Tensor | None = None):
        self.betas = betas.to(torch.float64)
        self.timesteps = torch.arange(len(betas)) if timesteps is None else timesteps.long()
        alphas = 1 - self.betas
        self.alphas_cumprod = torch.cumprod(alphas, dim=0)  # ᾱ_k
        self.alphas_cumprod_prev = torch.cat([torch.ones(1, dtype=torch.float64), self.alphas_cumprod[:-1]])
        abar, abar_prev = self.alphas_cumprod, self.alphas_cumprod_prev
        # Sec. 3.1: sigma_t² = (1 - ᾱ_{t-1}) / (1 - ᾱ_t) · β_t, the posterior variance.
        self.posterior_variance = self.betas * (1 - abar_prev) / (1 - abar)
        # log of the variance with step 0's (zero) replaced by step 1's, as improved-diffusion.
        pv = self.posterior_variance
        clipped = torch.cat([pv[1:2], pv[1:]]) if len(pv) > 1 else pv
        self.posterior_log_variance = torch.log(clipped)
        self.posterior_coef_x0 = self.betas * abar_prev.sqrt() / (1 - abar)
        self.posterior_coef_xt = (1 - abar_prev) * alphas.sqrt() / (1 - abar)
        self._tables: dict[tuple, Tensor] = {}  # (name, device, dtype) -> table cast and moved once

    def _at(self, name: str, k: int | Tensor, like: Tensor) -> Tensor | float:
        """Table ``name`` at step k, ready to multiply ``like``: a float for one step of the whole
        batch, (B, 1, ..., 1) for per-sample k. The table is moved to the data's device once and
        cached, so a training step indexes it there without a host sync."""
        values = getattr(self, name)
        if isinstance(k, int):
            return float(values[k])
        key = (name, like.device, like.dtype)
        if key not in self._tables:
            self._tables[key] = values.to(dtype=like.dtype).to(device=like.device)
        table = self._tables[key]
        return table[k.to(table.device)].reshape(-1, *([1] * (like.dim() - 1)))  # (B, 1, ..., 1)

    @classmethod
    def from_config(cls, config: ScheduleConfig) -> NoiseSchedule:
        kind = ScheduleKind(config.kind)
        betas = cosine_betas(config.steps) if kind is ScheduleKind.cosine else linear_betas(config.steps)
        return cls(betas)

    @property
    def num_steps(self) -> int:
        return len(self.betas)

    def q_sample(self, x0: Tensor, k: Tensor, noise: Tensor | None = None) -> Tensor:
        """Eq. (1) in closed form: x_k = sqrt(ᾱ_k) x0 + sqrt(1 - ᾱ_k) noise. x0: (B, ...), k: (B,) long."""
        noise = torch.randn_like(x0) if noise is None else noise
        abar = self._at("alphas_cumprod", k, x0)
        return abar**0.5 * x0 + (1 - abar) ** 0.5 * noise

    def posterior(self, x0: Tensor, x_t: Tensor, k: int | Tensor) -> Posterior:
        """q(x_{k-1} | x_k, x0) at local step k (an int for the whole batch, or (B,) long)."""
        mean = self._at("posterior_coef_x0", k, x_t) * x0 + self._at("posterior_coef_xt", k, x_t) * x_t
        var = torch.as_tensor(self._at("posterior_variance", k, x_t), device=x_t.device, dtype=x_t.dtype)
        log_var = torch.as_tensor(self._at("posterior_log_variance", k, x_t), device=x_t.device, dtype=x_t.dtype)
        return Posterior(mean=mean, variance=var.expand_as(mean), log_variance=log_var.expand_as(mean))

    def respace(self, steps: int) -> NoiseSchedule:
        """R = ``steps`` of these steps, t_k = floor(k·T/R) for k = 0..R-1, new betas from ᾱ ratios.

        R=5 of T=1000 keeps t = 0, 200, 400, 600, 800: AGRoL's test schedule (protocol.md).
        For R dividing T this is improved-diffusion's "ddimR" spacing; ᾱ at each kept step
        is the original one, so a network trained on T steps is called with its own t.
        """
        if not 1 <= steps <= self.num_steps:
            raise ValueError(f"cannot respace {self.num_steps} steps to {steps}")
        use = [k * self.num_steps // steps for k in range(steps)]
        abar = self.alphas_cumprod[use]
        prev = torch.cat([torch.ones(1, dtype=torch.float64), abar[:-1]])
        return NoiseSchedule(1 - abar / prev, self.timesteps[use])

    def sample_timesteps(self, batch: int, device: torch.device | str,
                         generator: torch.Generator | None = None) -> Tensor:
        """(batch,) long, uniform over the local steps 0..R-1: the training draw of t."""
        gen_device = generator.device if generator is not None else device
        return torch.randint(0, self.num_steps, (batch,), generator=generator, device=gen_device).to(device)
