"""ONNX export: each denoiser, the whole sampler unrolled for a fixed R, and the step recipe.

Files written by :func:`export` into one folder:

* ``<network>_denoiser.onnx`` for each diffusion network (HAN-SP, HAN-AP, AGRoL):
  ``(x_t (B, N, 132) float32, t (B,) int64, cond (B, N, 54) float32) -> x0 (B, N, 132)``, the
  network's x0 estimate in normalised space (HAN's final, after HMR); B is dynamic, N is
  fixed by the networks' time-mixing convolutions. A regressor (AGRoL-MLP, AvatarPoser)
  is ``<network>.onnx``: ``cond -> motion`` in real 6D;
* ``<method>_sampler_R<R>.onnx``: the whole sampler, every step unrolled,
  ``(cond (B, N, 54), noise (R, B, N, 132)) -> motion (B, N, 132)`` in real 6D (de-normalised).
  ``noise[0]`` is x_T and ``noise[s]`` the noise added after step s - 1 (for s = 1..R-1);
  the sampler has no randomness of its own. ``fixed_noise.npy`` holds the noise the
  online reconstructor uses (:class:`plan.NoiseMode` ``fixed``) for B = 1;
* ``<method>_sampler.json``: the same loop step by step, for running the denoisers
  yourself: per step the network (``pmr``: both, upper-body features from AP, the rest
  from SP; ``ap``/``sp``/``single``: one), its t, and the coefficients of
  ``x <- coef_x0 * x0 + coef_xt * x + coef_noise * z``; then ``motion = x * std + mean``.

Each step is the composite sampler's own (``diffusion.composite``; ancestral: Eq. (2)'s
posterior mean and sigma; DDIM: Song et al.), with its coefficients read off the respaced
schedule, so the unrolled model equals ``composite_sample`` with the same noise; the
tests check that, and onnxruntime against PyTorch to 1e-4.

The files come from ``torch.onnx.export(..., dynamo=True)`` (torch.export, then onnxscript's
torchlib), not the deprecated TorchScript exporter. It needs the ``[export]`` extra (onnx,
onnxscript; onnxruntime for the check); without it :func:`export` stops with one line.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from ..diffusion import NoiseSchedule, SamplerConfig, SamplerKind, StepKind, step_plan
from ..geometry import MOTION_DIM, SPARSE_DIM
from ..models import HANOutput
from .networks import Model, default_method, is_diffusion
from .plan import fixed_generators, sampling_plan

#: The opset written. 18: the dynamo exporter's own (torchlib). Lower is not possible for
#: these networks: their LayerNorm becomes LayerNormalization (opset 17), and the version
#: converter stops on it ("No Previous Version of LayerNormalization exists", measured with
#: torch 2.13 / onnx 1.23), leaving an opset-18 file whatever was asked.
OPSET = 18
#: onnxruntime must reproduce PyTorch to this (max abs difference of the outputs).
TOLERANCE = 1e-4


class X0Denoiser(nn.Module):
    """A diffusion network as ``(x_t, t, cond) -> x0`` (HAN's final estimate)."""

    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net

    def forward(self, x_t: Tensor, t: Tensor, cond: Tensor) -> Tensor:
        out = self.net(x_t, t, cond)
        return out.final if isinstance(out, HANOutput) else out


@dataclass
class SamplerStep:
    """One reverse step: x <- coef_x0 · x0_hat + coef_xt · x + coef_noise · z, x0_hat from ``kind``'s network(s) at t."""

    kind: str
    t: int
    coef_x0: float
    coef_xt: float
    coef_noise: float


def sampler_steps(schedule: NoiseSchedule, config: SamplerConfig) -> list[SamplerStep]:
    """The R steps of ``composite_sample`` as affine maps (see ``diffusion.samplers``)."""
    spaced = schedule.respace(config.steps)
    steps = []
    for k, kind in zip(reversed(range(spaced.num_steps)), step_plan(config)):
        t = int(spaced.timesteps[k])
        if SamplerKind(config.kind) is SamplerKind.ddim:
            abar, prev = float(spaced.alphas_cumprod[k]), float(spaced.alphas_cumprod_prev[k])
            sigma = config.eta * math.sqrt((1 - prev) / (1 - abar)) * math.sqrt(1 - abar / prev)
            eps_scale = math.sqrt(max(1 - prev - sigma**2, 0.0)) / math.sqrt(1 - abar)  # eps = (x - sqrt(abar) x0) / sqrt(1 - abar)
            coef_x0, coef_xt = math.sqrt(prev) - eps_scale * math.sqrt(abar), eps_scale
            noise = sigma if (sigma != 0.0 and k > 0) else 0.0
        else:  # Eq. (2): the posterior mean, plus sigma_k z except at the last step
            coef_x0, coef_xt = float(spaced.posterior_coef_x0[k]), float(spaced.posterior_coef_xt[k])
            noise = math.exp(0.5 * float(spaced.posterior_log_variance[k])) if k > 0 else 0.0
        steps.append(SamplerStep(kind=StepKind(kind).value, t=t, coef_x0=coef_x0, coef_xt=coef_xt, coef_noise=noise))
    return steps


class UnrolledSampler(nn.Module):
    """``(cond (B, N, 54), noise (R, B, N, 132)) -> motion (B, N, 132)`` in real 6D: R steps, no randomness."""

    def __init__(self, denoisers: dict[str, nn.Module], steps: list[SamplerStep], upper_mask: Tensor, mean: Tensor,
                 std: Tensor):
        super().__init__()
        self.denoisers = nn.ModuleDict(denoisers)  # "ap" and "sp", or "single"
        self.steps = steps
        self.register_buffer("upper_mask", upper_mask.bool().clone())
        self.register_buffer("mean", mean.float().clone())
        self.register_buffer("std", std.float().clone())

    def forward(self, cond: Tensor, noise: Tensor) -> Tensor:
        x = noise[0]  # x_T: (B, N, K)
        for s, step in enumerate(self.steps):
            t = torch.full_like(x[:, 0, 0], step.t, dtype=torch.long)  # (B,)
            if step.kind == StepKind.pmr.value:  # Eqs. (12)-(13)
                x0 = torch.where(self.upper_mask, self.denoisers["ap"](x, t, cond), self.denoisers["sp"](x, t, cond))
            else:  # Eq. (14) ap, Eq. (15) sp, or the only network
                x0 = self.denoisers["single" if step.kind == StepKind.single.value else step.kind](x, t, cond)
            x = step.coef_x0 * x0 + step.coef_xt * x  # (B, N, K)
            if step.coef_noise:
                x = x + step.coef_noise * noise[s + 1]
        return x * self.std + self.mean


def _one_plain_sample(config: SamplerConfig) -> SamplerConfig:
    """``config`` if it is one sample from x_T ~ N(0, I), what the exported loop runs; else ValueError."""
    if config.noise_scale != 1.0 or config.samples != 1:
        raise ValueError(f"the exported sampler draws one sample from x_T ~ N(0, I), not sampler.samples="
                         f"{config.samples}, sampler.noise_scale={config.noise_scale:g}")
    return config


def unrolled_sampler(module: Model, method: str) -> UnrolledSampler:
    """The sampler ``predictor(module, method)`` runs, unrolled (diffusion methods)."""
    config = _one_plain_sample(sampling_plan(module, method)[1])
    if method in ("had", "pmr_only", "amr_only"):
        nets = {"ap": X0Denoiser(module.networks["han_ap"]), "sp": X0Denoiser(module.networks["han_sp"])}
    else:
        nets = {"single": X0Denoiser(module.networks[method])}
    sampler = UnrolledSampler(nets, sampler_steps(module.schedule, config), module.upper_mask, module.mean, module.std)
    return sampler.eval()


def sampler_recipe(module: Model, method: str, files: dict[str, str]) -> dict:
    """The step-by-step JSON recipe (module doc) for running the denoiser files yourself."""
    config = _one_plain_sample(sampling_plan(module, method)[1])
    mask = module.upper_mask.bool()
    return {
        "method": method,
        "window": int(module.cfg.data.window),
        "motion_dim": MOTION_DIM,
        "sparse_dim": SPARSE_DIM,
        "denoisers": files,
        "sampler": {"kind": SamplerKind(config.kind).value, "steps": config.steps, "phases": str(config.phases.value)},
        "steps": [asdict(s) for s in sampler_steps(module.schedule, config)],
        "pmr_upper_features": torch.nonzero(mask).flatten().tolist(),
        "mean": module.mean.tolist(),
        "std": module.std.tolist(),
        "loop": ["x = noise[0]  (x_T ~ N(0, I), shape (B, N, 132))",
                 "for s, step in enumerate(steps): t = step.t for every window;",
                 "  x0 = denoiser(x, t, cond)  (pmr: ap's x0 on pmr_upper_features, sp's elsewhere)",
                 "  x = coef_x0 * x0 + coef_xt * x + coef_noise * noise[s + 1]",
                 "motion = x * std + mean  (22 local rotations in 6D: first two matrix columns, joint 0 global)"],
    }


class Regressor(nn.Module):
    """A non-diffusion network as ``cond -> motion`` (real 6D)."""

    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net

    def forward(self, cond: Tensor) -> Tensor:
        return self.net(cond)


class ExportDependencyError(ValueError):
    """The [export] extra is missing; ``str()`` is one line (a ValueError: the commands print it as one)."""


def require_export_packages(check: bool) -> None:
    """Stop with one line before any work when onnx/onnxscript (or, to check, onnxruntime) are missing."""
    import importlib.util

    needed = ["onnx", "onnxscript"] + (["onnxruntime"] if check else [])
    missing = [name for name in needed if importlib.util.find_spec(name) is None]
    if missing:
        raise ExportDependencyError(f"export needs {', '.join(missing)}: pip install 'had_lightning[export]'")


def _export(model: nn.Module, args: tuple[Tensor, ...], path: Path, inputs: list[str], dynamic: dict[str, dict[int, str]]) -> None:
    import logging
    import warnings

    quiet = logging.getLogger("torch.onnx")
    level = quiet.level
    quiet.setLevel(logging.ERROR)  # e.g. "torchvision is not installed. Skipping torchvision::..."
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # torch.export's and torchlib's notes
            # optimize=False: onnxscript's graph optimiser doubles the export time (35 s -> 64 s for
            # the unrolled R = 8 sampler on 2 cores) for constant folding any runtime does itself.
            torch.onnx.export(model, args, str(path), dynamo=True, optimize=False, verbose=False, input_names=inputs,
                              output_names=["out"], dynamic_axes=dynamic | {"out": {0: "batch"}}, opset_version=OPSET)
    finally:
        quiet.setLevel(level)


def export_denoiser(net: nn.Module, frames: int, path: str | Path) -> Path:
    """``net``'s x0 estimate as ``path``: (x_t (B, N, 132), t (B,) int64, cond (B, N, 54)) -> (B, N, 132)."""
    path = Path(path)
    example = (torch.randn(2, frames, MOTION_DIM), torch.tensor([10, 500]), torch.randn(2, frames, SPARSE_DIM))
    _export(X0Denoiser(net).eval(), example, path, ["x_t", "t", "cond"],
            {"x_t": {0: "batch"}, "t": {0: "batch"}, "cond": {0: "batch"}})
    return path


def _ort_diff(path: Path, model: nn.Module, feeds: dict[str, Tensor]) -> float:
    import onnxruntime as ort

    options = ort.SessionOptions()
    options.intra_op_num_threads = 1
    session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    got = session.run(None, {k: v.numpy() for k, v in feeds.items()})[0]
    with torch.no_grad():
        want = model(*feeds.values()).numpy()
    return float(np.abs(got - want).max())


@dataclass
class ExportReport:
    """The files written and, per ONNX file, onnxruntime's max abs difference to PyTorch (batch 3)."""

    folder: Path
    files: list[Path] = field(default_factory=list)
    max_abs_diff: dict[str, float] = field(default_factory=dict)


def export(module: Model, out_dir: str | Path, method: str | None = None, check: bool = True, seed: int | None = None
           ) -> ExportReport:
    """Export ``module``'s networks and ``method``'s sampler (module doc) into ``out_dir``."""
    require_export_packages(check)
    module = module.eval()
    method = method or default_method(module)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    report = ExportReport(folder=out)
    n = int(module.cfg.data.window)
    gen = torch.Generator().manual_seed(0)

    def feeds(batch: int, **shapes: tuple[int, ...]) -> dict[str, Tensor]:
        return {name: torch.randn((batch, *shape), generator=gen) for name, shape in shapes.items()}

    if not is_diffusion(module):
        path = out / f"{method}.onnx"
        model = Regressor(module.networks[method]).eval()
        _export(model, (torch.randn(2, n, SPARSE_DIM),), path, ["cond"], {"cond": {0: "batch"}})
        report.files.append(path)
        if check:
            report.max_abs_diff[path.name] = _ort_diff(path, model, feeds(3, cond=(n, SPARSE_DIM)))
        return report

    files = {}
    for name, net in module.networks.items():
        path = export_denoiser(net, n, out / f"{name}_denoiser.onnx")
        model = X0Denoiser(net).eval()
        report.files.append(path)
        files[{"han_ap": "ap", "han_sp": "sp"}.get(name, "single")] = path.name
        if check:
            f = feeds(3, x_t=(n, MOTION_DIM), cond=(n, SPARSE_DIM))
            f = {"x_t": f["x_t"], "t": torch.tensor([0, 333, 999]), "cond": f["cond"]}
            report.max_abs_diff[path.name] = _ort_diff(path, model, f)

    sampler = unrolled_sampler(module, method)
    steps = len(sampler.steps)
    path = out / f"{method}_sampler_R{steps}.onnx"
    _export(sampler, (torch.randn(2, n, SPARSE_DIM), torch.randn(steps, 2, n, MOTION_DIM)), path, ["cond", "noise"],
            {"cond": {0: "batch"}, "noise": {1: "batch"}})
    report.files.append(path)
    if check:
        f = {"cond": torch.randn(3, n, SPARSE_DIM, generator=gen), "noise": torch.randn(steps, 3, n, MOTION_DIM, generator=gen)}
        report.max_abs_diff[path.name] = _ort_diff(path, sampler, f)

    recipe = out / f"{method}_sampler.json"
    recipe.write_text(json.dumps(sampler_recipe(module, method, files), indent=1))
    report.files.append(recipe)
    seed = module.cfg.eval.seed if seed is None else seed
    noise = np.stack([torch.randn(n, MOTION_DIM, generator=g).numpy() for g in fixed_generators(1, seed) for _ in range(steps)])
    np.save(out / "fixed_noise.npy", noise[:, None].astype(np.float32))  # (R, 1, N, 132)
    report.files.append(out / "fixed_noise.npy")
    return report
