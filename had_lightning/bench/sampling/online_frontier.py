"""Online HAD's operating points: latency of one new tracking frame on one thread, for each
trained window N, sampler steps R and backend (issue 14).

A new frame re-samples the N-frame window that ends on it (HAD's online mode: the
time-mixing layers fix N) and keeps its last pose. Backends run the same networks:

- ``eager``: PyTorch, fp32, as ``inference.predictor`` runs them by default;
- ``compiled``: ``torch.compile`` of each network (inductor fuses the element-wise work);
- ``onnxruntime``: each network's x0 denoiser exported to ONNX and run by onnxruntime on
  one thread (``inference.backends``, what ``stream --backend onnxruntime`` runs), with the
  same composite sampler loop in Python calling it (a few element-wise ops per step).

The predictors are ``inference.frame_predictor``'s; this file only times them.

The accuracy of each point (online MPJPE, jitter, hand error) is the causal
reconstructor's, measured apart (``online_accuracy``): the backends give the same numbers
to ~1e-6, so accuracy depends on (N, R) only.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

from ...config import ExperimentConfig
from ...diffusion import StepKind, denoiser_calls, step_plan
from ...inference import Backend, frame_predictor, sampling_plan, with_steps
from ...threads import torch_threads
from ...training.module import MotionModule
from ..tools.flops import count_flops
from ..tools.subjects import build_modules, random_sparse, trained_module
from ..tools.timing import repeated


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


def latency_point(module: MotionModule, method: str, steps: int, backend: Backend | str, frames: int) -> LatencyPoint:
    """p50/p99 of ``frames`` consecutive new frames on one thread (after one warm-up)."""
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
    _, plan = sampling_plan(module, method, with_steps(module, steps))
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


def run_frontier(runs: tuple[str, ...], cfg: ExperimentConfig, steps: tuple[int, ...], backends: tuple[str, ...],
                 frames: int) -> list[dict]:
    """The latency frontier of the trained ``runs`` (run folders) that exist here (random
    weights at ``cfg``'s size, named "untrained", when none does: the quick mode)."""
    trained = {Path(run).name: trained_module(Path(run) / "checkpoints" / "best.ckpt") for run in runs}
    modules = {name: module for name, module in trained.items() if module is not None}
    if not modules:
        modules = {"untrained": build_modules(cfg)["had"]}
    return latency_frontier(modules, steps, backends, frames)
