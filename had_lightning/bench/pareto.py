"""Online HAD's operating points: latency of one new tracking frame on one thread, for each
trained window N, sampler steps R and backend (issue 14).

A new frame re-samples the N-frame window that ends on it (HAD's online mode: the
time-mixing layers fix N) and keeps its last pose. Backends run the same networks:

- ``eager``: PyTorch, fp32, as ``MotionModule.predictor`` runs them;
- ``compiled``: ``torch.compile`` of each network (inductor fuses the element-wise work);
- ``onnxruntime``: each network's x0 denoiser exported to ONNX and run by onnxruntime on
  one thread (``apps.backends``, what ``stream --backend onnxruntime`` runs), with the same
  composite sampler loop in Python calling it (a few element-wise ops per step).

The accuracy of each point (online MPJPE, jitter, hand error) is the causal
reconstructor's, measured apart (``online_accuracy``): the backends give the same numbers
to ~1e-6, so accuracy depends on (N, R) only.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from enum import Enum
from typing import Callable

import torch

from ..threads import torch_threads
from ..training.module import MotionModule
from .flops import count_flops
from .sampling import random_sparse
from .timing import repeated


class Backend(str, Enum):
    eager = "eager"
    compiled = "compiled"
    onnxruntime = "onnxruntime"


@dataclass
class LatencyPoint:
    window: int  # N
    steps: int  # R
    backend: str
    network_calls: int  # per new frame (2 Rp + Ra for HAD)
    pmr_steps: int  # Rp of the run's plan at this R (0: AMR-only, e.g. sampler.pmr_share=0)
    p50_ms: float
    p99_ms: float
    gflop_per_frame: float  # FLOPs of one new frame (PyTorch's counter, eager)
    gflops: float  # achieved: gflop_per_frame / p50


def batch_predictor(module: MotionModule, method: str, steps: int | None, backend: Backend | str,
                    precision: str = "fp32") -> Callable[[torch.Tensor], torch.Tensor]:
    """sparse (B, N, 54) -> real 6D (B, N, 132): ``method`` sampled with R = ``steps`` (None:
    the run's; AGRoL keeps its own 5), each window with its own noise as in evaluation, the
    networks run by ``backend`` (``precision`` applies to eager and compiled; ONNX Runtime
    runs fp32)."""
    backend = Backend(backend)
    sampler = module.cfg.sampler if steps is None else replace(module.cfg.sampler, steps=steps)
    if backend is not Backend.onnxruntime:
        return module.predictor(method, sampler=sampler, compiled=backend is Backend.compiled, precision=precision)
    from ..apps.online import NoiseMode, sampler_predictor

    return sampler_predictor(module, method, NoiseMode.per_window, backend="onnxruntime", sampler=sampler)


def frame_predictor(module: MotionModule, method: str, steps: int, backend: Backend | str
                    ) -> Callable[[torch.Tensor], torch.Tensor]:
    """window (N, 54), newest frame last -> the newest frame's pose (132,) in real 6D (fp32)."""
    predict = batch_predictor(module, method, steps, backend)
    return lambda window: predict(window[None])[0, -1]


def latency_point(module: MotionModule, method: str, steps: int, backend: Backend | str, frames: int) -> LatencyPoint:
    """p50/p99 of ``frames`` consecutive new frames on one thread (after one warm-up)."""
    from ..diffusion import StepKind, denoiser_calls, step_plan

    module.eval()
    n = module.cfg.data.window
    stream = random_sparse(1, n + frames + 1, seed=1)[0]  # (N + frames + 1, 54)
    with torch_threads(1):
        step = frame_predictor(module, method, steps, backend)
        position = iter(range(n, n + frames + 2))

        def next_frame() -> None:
            end = next(position)
            step(stream[end - n:end])

        timing = repeated(next_frame, frames, warmup=1)
        eager = frame_predictor(module, method, steps, Backend.eager)
        flops = count_flops(lambda: eager(stream[:n]))
    _, plan = module.sampling_plan(method, replace(module.cfg.sampler, steps=steps))
    p50 = timing.percentile(50)
    return LatencyPoint(n, steps, Backend(backend).value, denoiser_calls(plan), step_plan(plan).count(StepKind.pmr),
                        p50 * 1e3, timing.percentile(99) * 1e3, flops / 1e9, flops / 1e9 / p50)


def latency_frontier(modules: dict[str, MotionModule], steps: tuple[int, ...], backends: tuple[str, ...],
                     frames: int, method: str = "had") -> list[dict]:
    """Every (run, R, backend) point as a dict, plus its run name."""
    rows = []
    for run, module in modules.items():
        for r in steps:
            for backend in backends:
                rows.append({"run": run, **asdict(latency_point(module, method, r, backend, frames))})
    return rows
