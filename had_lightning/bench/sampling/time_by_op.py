"""Where a sampler's time goes: matmuls against everything the FLOP counter counts as 0."""

from __future__ import annotations

from typing import Any, Callable

from torch.profiler import ProfilerActivity, profile

from ...config import ExperimentConfig
from ...inference import predictor
from ..tools.subjects import build_modules, random_sparse

#: Ops that run a GEMM kernel: their self time is the matmul time (bf16 ``linear`` calls
#: oneDNN's matmul inside its own frame, so it is on the list with its children).
MATMUL_OPS = frozenset({"aten::linear", "aten::matmul", "aten::addmm", "aten::mm", "aten::bmm", "aten::baddbmm", "aten::mkldnn_convolution",
                        "aten::_scaled_dot_product_flash_attention_for_cpu", "aten::_native_multi_head_attention"})


def time_by_op(call: Callable[[], Any], flops: float, top: int = 8) -> dict:
    """One profiled ``call``: {"matmul_share" (of the self CPU time), "matmul_gflops" (``flops``
    over the matmuls' own time), "ops": the ``top`` ops by share}."""
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        call()
    events = [e for e in prof.key_averages() if e.self_cpu_time_total > 0]
    total = sum(e.self_cpu_time_total for e in events)  # µs
    matmul = sum(e.self_cpu_time_total for e in events if e.key in MATMUL_OPS)
    ranked = sorted(events, key=lambda e: e.self_cpu_time_total, reverse=True)[:top]
    return {
        "matmul_share": matmul / total,
        "matmul_gflops": flops / (matmul * 1e-6) / 1e9 if matmul else None,
        "ops": {e.key.removeprefix("aten::"): e.self_cpu_time_total / total for e in ranked},
    }


def sampler_time_by_op(cfg: ExperimentConfig, batch: int, precisions: tuple[str, ...],
                       gflop_per_pose: dict[str, float]) -> dict[str, dict]:
    """time_by_op of each method of ``gflop_per_pose`` (HAD, AGRoL) in each precision:
    {"<method>/<precision>": {...}}, one ``batch``-window call each after a warm-up."""

    modules = build_modules(cfg)
    sparse = random_sparse(batch, cfg.data.window)
    poses = batch * cfg.data.window
    out = {}
    for name, gflop in gflop_per_pose.items():
        for p in precisions:
            predict = predictor(modules[name], name, precision=p)
            predict(sparse)  # warm-up
            out[f"{name}/{p}"] = time_by_op(lambda: predict(sparse), gflop * 1e9 * poses)
    return out
