"""Inference: a trained model -> poses, with no Lightning in the way.

This package owns the path from a checkpoint to poses, one implementation of each step:

* ``checkpoints``: which file a run folder runs (``find_checkpoint``), a checkpoint file read
  and checked (``read_checkpoint``), the runs shipped under ``pretrained/`` (``resolve_run``);
* ``model``: a checkpoint as a model to run (``load_model`` -> ``TrainedModel``: the
  networks and buffers, no Lightning; ``training.run.load_module`` builds the Lightning
  module from the same helpers when a checkpoint is to be trained), and a prepared folder
  opened with a model's own skeleton and normalisation (``run_cache``);
* ``networks``: which networks a method has (``build_networks``, ``DIFFUSION_METHODS``), the
  methods a model can run as (``method_names``, ``default_method``, ``check_method``), and
  :class:`networks.Model`, what inference reads off a model (``training.MotionModule`` is one);
* ``plan``: the sampling plan of a method (``sampling_plan``: denoisers and settings;
  ``plan_record``: the same as a results file records it) and its
  noise (``NoiseMode``, ``window_generators``, ``fixed_generators``);
* ``denoisers``: a network as the sampler's x0 denoiser in PyTorch (``InferencePrecision``,
  fp32 or bf16, eager or ``torch.compile``d once per model);
* ``backends``: what runs the denoisers (``Backend``: eager, compiled, onnxruntime, auto);
* ``predictors``: ``predictor(model, name, ...)``, sparse (B, N, 54) -> real 6D (B, N, 132),
  the one predictor that evaluation, the apps and the benchmarks call (a diffusion model's
  also inpaints around known rows: ``known_rot6d``, ``known_mask``, and averages
  ``sampler.samples`` samples); ``sample_predictor``: those samples themselves;
* ``onnx_export``: the networks and the unrolled sampler as ONNX files, and the step recipe.

It may import ``config``, ``data``, ``diffusion``, ``geometry`` and ``models`` (and anything on
their floors: ``version``, ``roots``, ``threads``, ``metrics``, ``evaluation``, ``paths``), torch,
and ONNX Runtime / onnxscript lazily; never ``lightning``, ``training``, ``apps``, ``bench``
or ``sweeps`` (``tests/test_layers.py`` holds the floors).
"""

from .backends import Backend, OrtDenoiser, ort_denoisers, resolve, sampler_denoisers
from .denoisers import Denoiser, InferencePrecision, inference_network, torch_denoisers, x0_denoiser
from .networks import DIFFUSION_METHODS, Model, build_networks, check_method, default_method, is_diffusion, method_names
from .plan import (NoiseMode, fixed_generators, noise_generators, plan_record, sample_generators, sampling_plan,
                   window_generators, with_steps)
from .predictors import (CannotInpaint, Predictor, SamplePredictor, batch_predictor, frame_predictor, mean_of_samples,
                         predictor, sample_predictor)
from .model import TrainedModel, load_model, run_cache

__all__ = [
    "DIFFUSION_METHODS", "Backend", "CannotInpaint", "TrainedModel", "load_model", "run_cache", "Denoiser", "InferencePrecision", "Model", "NoiseMode", "OrtDenoiser", "Predictor",
    "batch_predictor", "build_networks", "check_method", "default_method", "fixed_generators", "frame_predictor",
    "inference_network", "is_diffusion", "mean_of_samples", "method_names", "noise_generators", "ort_denoisers", "plan_record",
    "predictor", "resolve", "SamplePredictor", "sample_generators", "sample_predictor", "sampler_denoisers",
    "sampling_plan", "torch_denoisers", "window_generators", "with_steps", "x0_denoiser",
]
