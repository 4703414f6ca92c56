"""The one path from tracking windows to poses: ``predictor(model, name)``, sparse (B, N, 54)
-> real 6D (B, N, 132); a diffusion model's also takes known rows to inpaint around
(``known_rot6d`` (B, N, 132) real 6D, ``known_mask`` (B, N) or (N,) bool: ``diffusion.KnownRows``).

Evaluation (``training``'s validation and ``test``), the apps (``reconstruct``, ``stream``,
the API) and ``bench`` all call :func:`predictor`; what differs between them is its options:
the sampler settings, the seed, the noise (:class:`plan.NoiseMode`), the precision
(:class:`denoisers.InferencePrecision`) and the backend (:class:`backends.Backend`).
"""

from __future__ import annotations

from typing import Callable

import torch

from ..diffusion import KnownRows, SamplerConfig, composite_sample
from ..geometry import MOTION_DIM, NUM_JOINTS, ROT6D_DIM, mean_rot6d
from .backends import Backend, resolve, sampler_denoisers
from .denoisers import InferencePrecision, inference_network
from .networks import Model, is_diffusion
from .plan import NoiseMode, noise_generators, sample_generators, with_steps

#: sparse (B, N, 54) -> real 6D (B, N, 132); keywords ``known_rot6d``, ``known_mask`` (diffusion only).
Predictor = Callable[..., torch.Tensor]
#: sparse (B, N, 54) -> K samples in real 6D (K, B, N, 132); the same keywords.
SamplePredictor = Callable[..., torch.Tensor]


class CannotInpaint(ValueError):
    """Known rows given to a method that samples no diffusion (it makes a window in one pass)."""


def predictor(model: Model, name: str, sampler: SamplerConfig | None = None, seed: int | None = None, *,
              noise: NoiseMode | str = NoiseMode.per_window,
              precision: InferencePrecision | str = InferencePrecision.fp32,
              backend: Backend | str = Backend.eager) -> Predictor:
    """sparse (B, N, 54) -> real 6D (B, N, 132) for method ``name`` (``networks.method_names``).

    Runs under ``torch.inference_mode`` and returns a normal tensor. ``sampler`` (default:
    the run's) and ``seed`` (default: ``cfg.eval.seed``) set the diffusion sampling, ``noise``
    how the windows of a batch draw their noise (per window: the protocol's). ``precision=bf16``
    runs the networks under bf16 autocast, but for a diffusion model's last step (see
    InferencePrecision); the sampler's posterior math stays fp32. ``backend``: what runs the
    networks (``compiled``: ``torch.compile``, once per model and network and once more per
    new batch size; ``onnxruntime``: the diffusion networks only, fp32; a regressor then runs
    eager). The defaults give the fp32 numbers every table is computed with.

    ``sampler.samples`` = K > 1: K samples per window (each its own noise,
    ``plan.sample_generators``), drawn in one batch of K·B windows (K x the network calls),
    and their mean in 6D with each joint made a rotation again (:func:`mean_of_samples`);
    K = 1 is the single sample. A regressor ignores K and ``sampler.noise_scale``.

    The returned predictor's keywords ``known_rot6d`` (B, N, 132) real 6D and ``known_mask``
    (B, N) or (N,) bool give a diffusion model frames to inpaint around (``diffusion.KnownRows``,
    normalised here); the output's known frames are those values (to fp32 rounding of the
    normalisation). A regressor raises :class:`CannotInpaint` when given them.
    """
    sampler = sampler or model.cfg.sampler
    seed = model.cfg.eval.seed if seed is None else seed
    backend = resolve(backend)
    if not is_diffusion(model):
        bf16 = InferencePrecision(precision) is not InferencePrecision.fp32
        regress = inference_network(model, name, backend is Backend.compiled)

        def predict_direct(sparse: torch.Tensor, known_rot6d: torch.Tensor | None = None,
                           known_mask: torch.Tensor | None = None) -> torch.Tensor:
            if known_rot6d is not None:
                raise CannotInpaint(f"{name} regresses each window in one pass: it cannot be conditioned on known "
                                    "rows (inpainting needs a diffusion method)")
            with torch.inference_mode(), torch.autocast(sparse.device.type, torch.bfloat16, enabled=bf16):
                out = regress(sparse.to(model.device)).float()  # (B, N, 132)
            return out.clone()  # a normal tensor, usable outside inference mode

        return predict_direct

    draw = _sampler(model, name, sampler, seed, noise, precision, backend)

    def predict(sparse: torch.Tensor, known_rot6d: torch.Tensor | None = None,
                known_mask: torch.Tensor | None = None) -> torch.Tensor:
        samples = draw(sparse, known_rot6d, known_mask)  # (K, B, N, 132)
        return samples[0] if samples.shape[0] == 1 else mean_of_samples(samples)

    return predict


def mean_of_samples(samples: torch.Tensor) -> torch.Tensor:
    """(K, ..., 132) real 6D samples -> (..., 132): their mean in 6D, each joint's made a
    rotation again (``geometry.mean_rot6d``: Gram-Schmidt, then ``matrix_to_rot6d``)."""
    joints = samples.unflatten(-1, (NUM_JOINTS, ROT6D_DIM))  # (K, ..., 22, 6)
    return mean_rot6d(joints, dim=0).flatten(-2)  # (..., 132)


def sample_predictor(model: Model, name: str, sampler: SamplerConfig | None = None, seed: int | None = None, *,
                     noise: NoiseMode | str = NoiseMode.per_window,
                     precision: InferencePrecision | str = InferencePrecision.fp32,
                     backend: Backend | str = Backend.eager) -> SamplePredictor:
    """sparse (B, N, 54) -> the K = ``sampler.samples`` samples (K, B, N, 132) in real 6D that
    :func:`predictor` (same options) averages: sample 0 is K = 1's output bit for bit, and its
    mean (:func:`mean_of_samples`) is the predictor's for K > 1. Diffusion methods only (a
    regressor gives one deterministic pose: ValueError). Keywords as :func:`predictor`'s."""
    if not is_diffusion(model):
        raise ValueError(f"{name} regresses each window in one pass: it draws no samples")
    return _sampler(model, name, sampler or model.cfg.sampler, model.cfg.eval.seed if seed is None else seed,
                    noise, precision, resolve(backend))


def _sampler(model: Model, name: str, sampler: SamplerConfig, seed: int, noise: NoiseMode | str,
             precision: InferencePrecision | str, backend: Backend) -> SamplePredictor:
    """The K samples of a window in one batch of K·B windows, noise per sample (``plan.sample_generators``)."""
    denoisers, sampler = sampler_denoisers(model, name, sampler, backend=backend, precision=precision)
    k = int(sampler.samples)

    def draw(sparse: torch.Tensor, known_rot6d: torch.Tensor | None = None,
             known_mask: torch.Tensor | None = None) -> torch.Tensor:
        batch = sparse.shape[0]
        with torch.inference_mode():
            sparse = sparse.to(model.device)
            per_sample = sample_generators(noise_generators(noise, sparse, seed), k)  # K lists of B
            generators = [g for sample in per_sample for g in sample]  # K·B, sample-major
            cond = sparse if k == 1 else sparse.repeat(k, 1, 1)  # (K·B, N, 54), sample-major
            known = None
            if known_rot6d is not None:
                normalised = (known_rot6d.to(device=model.device, dtype=model.mean.dtype) - model.mean) / model.std
                mask = known_mask.to(model.device)  # (B, N) or (N,)
                if k > 1:
                    normalised = normalised.repeat(k, 1, 1)
                    mask = mask.repeat(k, 1) if mask.dim() == 2 else mask
                known = KnownRows(normalised, mask)  # (K·B, N, 132), (K·B, N) or (N,)
            x0 = composite_sample(denoisers, cond, model.schedule, sampler, generators, motion_dim=MOTION_DIM,
                                  upper_mask=model.upper_mask, known=known)  # (K·B, N, 132) normalised
        return (x0 * model.std + model.mean).unflatten(0, (k, batch))  # outside inference mode: a normal tensor

    return draw


def batch_predictor(model: Model, method: str, steps: int | None, backend: Backend | str = Backend.eager,
                    precision: InferencePrecision | str = InferencePrecision.fp32) -> Predictor:
    """:func:`predictor` sampled with R = ``steps`` (None: the run's; AGRoL keeps its own 5),
    each window with its own noise as in evaluation."""
    return predictor(model, method, with_steps(model, steps), backend=backend, precision=precision)


def frame_predictor(model: Model, method: str, steps: int | None, backend: Backend | str = Backend.eager
                    ) -> Callable[[torch.Tensor], torch.Tensor]:
    """window (N, 54), newest frame last -> the newest frame's pose (132,) in real 6D (fp32)."""
    predict = batch_predictor(model, method, steps, backend)
    return lambda window: predict(window[None])[0, -1]
