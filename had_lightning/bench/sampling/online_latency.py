"""Online latency per new frame on one thread: a sliding window over a tracker stream.

Every new frame, the diffusion models and AGRoL-MLP sample the whole N-frame window that
ends on it and keep its last pose (AGRoL's online mode; their time-mixing layers fix N);
AvatarPoser runs its own 40-frame causal window once (``AvatarPoser.newest_pose``).
"""

from __future__ import annotations

from typing import Callable

import torch

from ...config import ExperimentConfig
from ...inference import InferencePrecision, predictor
from ...models import AvatarPoser
from ...threads import torch_threads
from ...training.module import MotionModule
from ..tools.subjects import MODELS, build_modules, random_sparse
from ..tools.timing import Timing, repeated


def frame_step(module: MotionModule, name: str, precision: InferencePrecision | str) -> Callable[[torch.Tensor], torch.Tensor]:
    """window (N, 54), newest frame last -> (132,) the newest frame's pose."""
    net = module.networks[name] if name in module.networks else None
    bf16 = InferencePrecision(precision) is InferencePrecision.bf16
    if isinstance(net, AvatarPoser):
        w = net.config.window

        def causal(window: torch.Tensor) -> torch.Tensor:
            with torch.inference_mode(), torch.autocast(window.device.type, torch.bfloat16, enabled=bf16):
                return net.newest_pose(window[None, -w:])[0].float()
        return causal
    predict = predictor(module, name, precision=precision)
    return lambda window: predict(window[None])[0, -1]


def frame_latency(module: MotionModule, name: str, frames: int, precision: InferencePrecision | str,
                  num_threads: int = 1) -> Timing:
    """Seconds per new frame over ``frames`` consecutive frames of a stream (after one warm-up)."""
    n = module.cfg.data.window
    stream = random_sparse(1, n + frames, seed=1)[0]  # (N + frames, 54)
    step = frame_step(module, name, precision)
    position = iter(range(n, n + frames + 1))

    def next_frame() -> None:
        end = next(position)
        step(stream[end - n : end])

    with torch_threads(num_threads):
        return repeated(next_frame, frames, warmup=1)


def online_latencies(cfg: ExperimentConfig, frames: int, precisions: tuple[str, ...]) -> dict:
    """{"threads", "frames", "window", "<method>": {"<precision>": {"p50_ms", "p99_ms"}, and the
    faster precision's p50_ms, p99_ms, precision}} for every method of MODELS."""
    modules = build_modules(cfg)
    out: dict = {"threads": 1, "frames": frames, "window": cfg.data.window}
    for name in MODELS:
        row = {}
        for p in precisions:
            t = frame_latency(modules[name], name, frames, p)
            row[p] = {"p50_ms": t.percentile(50) * 1e3, "p99_ms": t.percentile(99) * 1e3}
        best = min(row, key=lambda p: row[p]["p50_ms"])
        out[name] = {**row, **row[best], "precision": best}
    return out
