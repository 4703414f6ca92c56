"""Does ``torch.compile`` pay for itself? Compile time against the time it saves per window."""

from __future__ import annotations

import os
import tempfile
import time

from ...config import ExperimentConfig
from ...inference import predictor
from ..tools.subjects import build_modules, random_sparse
from ..tools.timing import interleaved


def compile_gain(cfg: ExperimentConfig, batch: int, rounds: int, precision: str,
                 models: tuple[str, ...] = ("had", "agrol"), cold: bool = True) -> dict[str, dict[str, float]]:
    """{model: {"compile_s", "eager_ms_per_pose", "compiled_ms_per_pose", "speedup",
    "break_even_windows"}}. ``cold``: a fresh inductor cache, so compile_s is what a first
    run pays (a warm cache makes later runs cheaper)."""
    previous = os.environ.get("TORCHINDUCTOR_CACHE_DIR")
    tmp = tempfile.TemporaryDirectory(prefix="had_bench_inductor_") if cold else None
    if tmp is not None:
        os.environ["TORCHINDUCTOR_CACHE_DIR"] = tmp.name
    try:
        modules = build_modules(cfg)
        frames = cfg.data.window
        sparse = random_sparse(batch, frames)
        eager = {m: predictor(modules[m], m, precision=precision) for m in models}
        compiled, compile_s = {}, {}
        for m in models:
            start = time.perf_counter()
            eager[m](sparse)
            eager_once = time.perf_counter() - start
            compiled[m] = predictor(modules[m], m, precision=precision, backend="compiled")
            start = time.perf_counter()
            compiled[m](sparse)  # compiles every network the method calls
            compile_s[m] = max(time.perf_counter() - start - eager_once, 0.0)
        timings = interleaved({f"{m}/{kind}": (lambda f=f: f(sparse))
                               for m in models for kind, f in (("eager", eager[m]), ("compiled", compiled[m]))},
                              rounds=rounds)
    finally:
        if tmp is not None:
            if previous is None:
                os.environ.pop("TORCHINDUCTOR_CACHE_DIR", None)
            else:
                os.environ["TORCHINDUCTOR_CACHE_DIR"] = previous
            tmp.cleanup()
    out = {}
    for m in models:
        e, c = timings[f"{m}/eager"].median / batch, timings[f"{m}/compiled"].median / batch  # s per window
        saved = e - c
        out[m] = {
            "compile_s": compile_s[m], "eager_ms_per_pose": e / frames * 1e3, "compiled_ms_per_pose": c / frames * 1e3,
            "speedup": e / c, "break_even_windows": compile_s[m] / saved if saved > 0 else None,  # None: never
        }
    return out
