"""Diffusion math, independent of any network, dataset or skeleton.

Imports nothing from the rest of the package: networks come in as callables and the
upper-body feature mask as a tensor.
"""

from .composite import (
    PairDenoiser,
    PhasePlan,
    SamplerConfig,
    StepKind,
    composite_sample,
    denoiser_calls,
    merge_upper_lower,
    pmr_steps,
    step_plan,
)
from .samplers import (
    Denoiser,
    KnownRows,
    SamplerKind,
    ancestral_step,
    ddim_step,
    gaussian,
    initial_noise,
    model_timesteps,
    replace_known,
    reverse_step,
    sample_loop,
)
from .schedule import NoiseSchedule, Posterior, ScheduleConfig, ScheduleKind, cosine_betas, linear_betas

__all__ = [
    "Denoiser",
    "KnownRows",
    "NoiseSchedule",
    "PairDenoiser",
    "PhasePlan",
    "Posterior",
    "SamplerConfig",
    "SamplerKind",
    "ScheduleConfig",
    "ScheduleKind",
    "StepKind",
    "ancestral_step",
    "composite_sample",
    "cosine_betas",
    "ddim_step",
    "denoiser_calls",
    "gaussian",
    "initial_noise",
    "linear_betas",
    "merge_upper_lower",
    "model_timesteps",
    "pmr_steps",
    "replace_known",
    "reverse_step",
    "sample_loop",
    "step_plan",
]
