"""Where the networks of a sampling plan run: PyTorch eager, ``torch.compile``, or ONNX Runtime.

A backend gives the composite sampler its denoisers, ``(x_t, t, cond) -> x0`` callables,
so the sampler loop (``diffusion.composite_sample``) is the same whatever runs them.
ONNX Runtime runs each network's x0 denoiser, exported once per session with
``onnx_export.export_denoiser`` into a temporary folder, on one intra-op thread: it fuses
LayerNorm and the element-wise chains that dominate one small online window in PyTorch
(measured by ``bench``, "Online, one new frame"). Outputs agree with PyTorch to ~1e-6
(``tests/test_apps_onnx.py``).
"""

from __future__ import annotations

import importlib.util
import tempfile
from enum import Enum
from pathlib import Path

import torch

from ..diffusion import SamplerConfig
from .denoisers import Denoiser, InferencePrecision, torch_denoisers
from .networks import Model
from .onnx_export import export_denoiser
from .plan import sampling_plan


class Backend(str, Enum):
    eager = "eager"  # PyTorch
    compiled = "compiled"  # torch.compile of each network (inductor fuses the element-wise work)
    onnxruntime = "onnxruntime"  # each network through ONNX Runtime, one thread, fp32
    auto = "auto"  # onnxruntime where it and the exporter are installed, else eager


def resolve(backend: Backend | str) -> Backend:
    """``auto`` -> the fastest backend installed here."""
    backend = Backend(backend)
    if backend is not Backend.auto:
        return backend
    needed = ("onnxruntime", "onnx", "onnxscript")
    return Backend.onnxruntime if all(importlib.util.find_spec(n) for n in needed) else Backend.eager


class OrtDenoiser:
    """One network's x0 estimate through an ONNX Runtime session (float32 in, float32 out)."""

    def __init__(self, net: torch.nn.Module, window: int, folder: Path, threads: int = 1):
        import onnxruntime as ort

        path = export_denoiser(net, window, folder / "denoiser.onnx")
        options = ort.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.log_severity_level = 3  # errors only: not a warning per CastLike it cannot constant-fold
        self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])

    def __call__(self, x_t: torch.Tensor, t: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        feeds = {"x_t": x_t.float().cpu().numpy(), "t": t.long().cpu().numpy(), "cond": cond.float().cpu().numpy()}
        return torch.from_numpy(self.session.run(None, feeds)[0]).to(x_t.device)


def ort_denoisers(model: Model, keys: dict[str, str], threads: int = 1) -> dict[str, Denoiser]:
    """{sampler name: OrtDenoiser of ``model.networks[key]``} for a sampling plan's ``keys``.

    The exported files live in a temporary folder for as long as the sessions need them
    (ONNX Runtime has read them when the session is made, so the folder goes at once)."""
    with tempfile.TemporaryDirectory(prefix="had_ort_") as tmp:
        out = {}
        for name, key in keys.items():
            folder = Path(tmp) / key
            folder.mkdir()
            out[name] = OrtDenoiser(model.networks[key], int(model.cfg.data.window), folder, threads)
    return out


def sampler_denoisers(model: Model, name: str, sampler: SamplerConfig | None = None, *,
                      backend: Backend | str = Backend.eager,
                      precision: InferencePrecision | str = InferencePrecision.fp32
                      ) -> tuple[dict[str, Denoiser], SamplerConfig]:
    """The denoisers and sampler settings that diffusion method ``name`` samples with
    (``sampler`` default: the run's), the networks run by ``backend`` in ``precision``
    (ONNX Runtime runs fp32 only)."""
    keys, sampler = sampling_plan(model, name, sampler)
    backend = resolve(backend)
    if backend is Backend.onnxruntime:
        if InferencePrecision(precision) is not InferencePrecision.fp32:
            raise ValueError(f"the onnxruntime backend runs fp32 only, not {InferencePrecision(precision).value}")
        return ort_denoisers(model, keys), sampler
    return torch_denoisers(model, keys, sampler, precision, compiled=backend is Backend.compiled), sampler
