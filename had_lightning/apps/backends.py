"""Where the networks of a diffusion sampler run: PyTorch (eager), or ONNX Runtime.

A backend gives the composite sampler its denoisers, ``(x_t, t, cond) -> x0`` callables,
so the sampler loop (``diffusion.composite_sample``) is the same whatever runs them.
ONNX Runtime runs each network's x0 denoiser, exported once per session with
``apps.onnx_export.export_denoiser`` into a temporary folder, on one intra-op thread: it
fuses LayerNorm and the element-wise chains that dominate one small online window in
PyTorch (measured by ``bench``, "Online, one new frame"). Outputs agree with PyTorch to
~1e-6 (``tests/test_apps_onnx.py``).
"""

from __future__ import annotations

import importlib.util
import tempfile
from enum import Enum
from pathlib import Path
from typing import Callable

import torch

Denoiser = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]


class Backend(str, Enum):
    eager = "eager"  # PyTorch, fp32
    onnxruntime = "onnxruntime"  # each network through ONNX Runtime, one thread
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

        from .onnx_export import export_denoiser

        path = export_denoiser(net, window, folder / "denoiser.onnx")
        options = ort.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.log_severity_level = 3  # errors only: not a warning per CastLike it cannot constant-fold
        self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])

    def __call__(self, x_t: torch.Tensor, t: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        feeds = {"x_t": x_t.float().cpu().numpy(), "t": t.long().cpu().numpy(), "cond": cond.float().cpu().numpy()}
        return torch.from_numpy(self.session.run(None, feeds)[0]).to(x_t.device)


def ort_denoisers(module, keys: dict[str, str], threads: int = 1) -> dict[str, Denoiser]:
    """{sampler name: OrtDenoiser of ``module.networks[key]``} for a sampling plan's ``keys``.

    The exported files live in a temporary folder for as long as the sessions need them
    (ONNX Runtime has read them when the session is made, so the folder goes at once)."""
    with tempfile.TemporaryDirectory(prefix="had_ort_") as tmp:
        out = {}
        for name, key in keys.items():
            folder = Path(tmp) / key
            folder.mkdir()
            out[name] = OrtDenoiser(module.networks[key], int(module.cfg.data.window), folder, threads)
    return out
