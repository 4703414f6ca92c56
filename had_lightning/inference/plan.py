"""What the sampler runs for a method: which networks, which settings, which noise.

A *plan* is ``({sampler denoiser name: network key}, SamplerConfig)``: HAD's plans use both
HANs (``ap``, ``sp``), a network alone is the single plan. The noise of a batch of windows
comes from one ``torch.Generator`` per window (:class:`NoiseMode`).
"""

from __future__ import annotations

import zlib
from dataclasses import replace
from enum import Enum

import torch

from ..diffusion import PhasePlan, SamplerConfig, step_plan
from .networks import Model, is_diffusion

#: HAD's sampling plans by method name (Table 3's ablations: PMR or AMR alone).
HAD_PLANS = {"had": PhasePlan.had, "pmr_only": PhasePlan.pmr_only, "amr_only": PhasePlan.amr_only}
#: AGRoL samples with its own number of test-time steps (protocol.md).
AGROL_STEPS = 5


def sampling_plan(model: Model, name: str, sampler: SamplerConfig | None = None) -> tuple[dict[str, str], SamplerConfig]:
    """What the sampler runs for diffusion method ``name``: {sampler denoiser name: network
    key} and the sampler settings (``sampler`` default: the run's; HAD's plans use both HANs;
    a network alone is the single plan, AGRoL with its own 5 test-time steps)."""
    sampler = sampler or model.cfg.sampler
    if name in HAD_PLANS:
        return {"ap": "han_ap", "sp": "han_sp"}, replace(sampler, phases=HAD_PLANS[name])
    steps = AGROL_STEPS if name == "agrol" else sampler.steps
    return {name: name}, replace(sampler, phases=PhasePlan.single, steps=steps)


def plan_record(model: Model, name: str) -> dict:
    """What method ``name`` runs, as a results file records it: the denoisers, the phases,
    R, the sampler kind, x_T's scale, the samples averaged per window (K) and each step in
    order (e.g. pmr, pmr, ap, sp, ...); a regression network is one forward pass."""
    if not is_diffusion(model):
        return {"network": name, "sampled": False}
    denoisers, sampler = sampling_plan(model, name)
    return {"denoisers": denoisers, "phases": PhasePlan(sampler.phases).value, "steps": sampler.steps,
            "pmr_share": sampler.pmr_share, "kind": str(getattr(sampler.kind, "value", sampler.kind)),
            "eta": sampler.eta, "noise_scale": sampler.noise_scale, "samples": sampler.samples,
            "step_plan": [s.value for s in step_plan(sampler)]}


def with_steps(model: Model, steps: int | None) -> SamplerConfig:
    """The run's sampler settings with R = ``steps`` (None: the run's own R)."""
    return model.cfg.sampler if steps is None else replace(model.cfg.sampler, steps=steps)


class NoiseMode(str, Enum):
    """How the windows of one batch draw their noise."""

    fixed = "fixed"  # one noise for every window: consecutive poses agree (the online default)
    per_window = "per_window"  # the protocol's: each window's own seed (evaluation, the tables)


def window_generators(sparse: torch.Tensor, seed: int) -> list[torch.Generator]:
    """One noise generator per window (B, N, 54), seeded by the seed and the window's own
    input: a window gets the same sample whatever batch, order or process it is in."""
    windows = sparse.detach().float().cpu().contiguous().numpy()
    return [torch.Generator().manual_seed(zlib.crc32(w.tobytes(), seed)) for w in windows]


def fixed_generators(count: int, seed: int) -> list[torch.Generator]:
    """``count`` generators in the same state: every window draws the same noise."""
    return [torch.Generator().manual_seed(seed) for _ in range(count)]


def noise_generators(noise: NoiseMode | str, sparse: torch.Tensor, seed: int) -> list[torch.Generator]:
    """The generators of a batch of windows (B, N, 54) under ``noise``."""
    if NoiseMode(noise) is NoiseMode.per_window:
        return window_generators(sparse, seed)
    return fixed_generators(sparse.shape[0], seed)


def sample_generators(generators: list[torch.Generator], samples: int) -> list[list[torch.Generator]]:
    """The generators of each of K = ``samples`` samples of a batch, sample by sample.

    Sample 0 draws from ``generators`` themselves (K = 1 is the single sample, bit for bit);
    sample k > 0 of a window from a generator seeded by that window's seed and k. So every
    sample's noise is its own and reproducible, whatever the batch, and the first K samples
    of a larger K are the same ones (K = 1, 2, 4, 8 are nested). ``generators`` must be fresh
    (``noise_generators``): the seed is read with ``initial_seed``.
    """
    out = [list(generators)]
    for k in range(1, samples):
        out.append([torch.Generator(device=g.device).manual_seed(zlib.crc32(f"sample {k}".encode(),
                                                                            g.initial_seed() & 0xFFFFFFFF))
                    for g in generators])
    return out
