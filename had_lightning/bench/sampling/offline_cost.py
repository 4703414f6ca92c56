"""What does one pose cost offline? Whole windows, many per batch, every method, each size.

Each method runs through ``inference.predictor``, the path evaluation takes, with
random weights (the cost of a network does not depend on its weights). A "pose" is one
output frame: a (B, N, 54) batch gives B·N poses.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from ...config import ExperimentConfig
from ...diffusion import denoiser_calls
from ...inference import InferencePrecision, predictor, sampling_plan
from ...models import count_parameters
from ...training.module import MotionModule
from ..tools.flops import count_flops
from ..tools.subjects import MODELS, build_modules, random_sparse
from ..tools.timing import interleaved

#: The networks each method runs (HAD: both HANs of the pair).
_NETWORKS = {"had": ("han_ap", "han_sp"), "han_sp": ("han_sp",), "agrol": ("agrol",),
             "agrol_mlp": ("agrol_mlp",), "avatarposer": ("avatarposer",)}


def network_calls(module: MotionModule, name: str) -> int:
    """Network evaluations per window: 2·Rp + Ra for HAD, R for a HAN alone, 5 for AGRoL."""
    if not module.is_diffusion:
        return 1
    return denoiser_calls(sampling_plan(module, name)[1])


def parameters(module: MotionModule, name: str) -> int:
    return sum(count_parameters(module.networks[n]) for n in _NETWORKS[name])


@dataclass
class ModelCost:
    """One method at one size; ``ms_per_pose``/``gflops`` on the fast path (``precision``)."""

    ms_per_pose: float
    gflops: float  # achieved: counted FLOPs / measured time
    gflop_per_pose: float  # PyTorch's FLOP counter on one window, / N
    params: int
    network_calls: int  # per window
    precision: str
    peak_fraction: float  # gflops / the matmul peak in ``precision``
    fp32_ms_per_pose: float
    fp32_gflops: float
    fp32_peak_fraction: float  # fp32_gflops / the fp32 matmul peak
    batch_windows: int  # windows per timed call


#: AvatarPoser's (B, N, 54) call already runs B·N causal windows of 40 frames, one per pose
#: (196 sequences for one window): one window a call is a full batch for it, and 16 would
#: take ~10 s a call here for the same cost per pose.
OWN_BATCH = {"avatarposer": 1}


def offline_costs(cfg: ExperimentConfig, batch: int, rounds: int, peaks: dict[str, float],
                  fast: InferencePrecision | str = InferencePrecision.bf16, models: tuple[str, ...] = MODELS
                  ) -> dict[str, ModelCost]:
    """ModelCost of each of ``models`` at ``cfg``'s sizes, ``batch`` windows a call (OWN_BATCH
    for AvatarPoser). fp32 and the ``fast`` precision of all methods are timed interleaved in
    the same rounds."""
    fast = InferencePrecision(fast).value
    modules = {name: module for name, module in build_modules(cfg).items() if name in models}
    frames = cfg.data.window
    batches = {name: min(OWN_BATCH.get(name, batch), batch) for name in models}
    sparse = random_sparse(batch, frames)
    precisions = tuple(dict.fromkeys(("fp32", fast)))
    calls = {(n, p): predictor(modules[n], n, precision=p) for n in modules for p in precisions}
    timings = interleaved({f"{n}/{p}": (lambda f=f, b=batches[n]: f(sparse[:b])) for (n, p), f in calls.items()},
                          rounds=rounds)
    one = sparse[:1]
    out = {}
    for name in models:
        flop_per_pose = count_flops(lambda: calls[(name, "fp32")](one)) / frames
        poses = batches[name] * frames
        sec = {p: timings[f"{name}/{p}"].median / poses for p in precisions}
        gflops = {p: flop_per_pose / sec[p] / 1e9 for p in precisions}
        out[name] = ModelCost(
            ms_per_pose=sec[fast] * 1e3, gflops=gflops[fast], gflop_per_pose=flop_per_pose / 1e9,
            params=parameters(modules[name], name), network_calls=network_calls(modules[name], name),
            precision=fast, peak_fraction=gflops[fast] / peaks[fast],
            fp32_ms_per_pose=sec["fp32"] * 1e3, fp32_gflops=gflops["fp32"],
            fp32_peak_fraction=gflops["fp32"] / peaks["fp32"], batch_windows=batches[name],
        )
    return out


def size_entry(costs: dict[str, ModelCost], peaks: dict[str, float], fast: str, batch: int) -> dict:
    """bench.json's block of one size: {"<model>": {...}, "peak_gflops": ..., ratios}."""
    had, agrol = costs["had"], costs["agrol"]
    return {
        **{name: asdict(cost) for name, cost in costs.items()},
        "batch_windows": batch,
        "peak_gflops": peaks[fast],
        "had_vs_agrol": had.ms_per_pose / agrol.ms_per_pose,
        "had_vs_agrol_fp32": had.fp32_ms_per_pose / agrol.fp32_ms_per_pose,
        "han_call_vs_agrol_call": (had.ms_per_pose / had.network_calls) / (agrol.ms_per_pose / agrol.network_calls),
        "had_peak_fraction": had.gflops / peaks[fast],
        "had_peak_fraction_fp32": had.fp32_peak_fraction,
    }
