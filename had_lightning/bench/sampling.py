"""Offline sampling cost per pose: whole windows, many per batch, every method, two sizes.

Each method runs through ``MotionModule.predictor``, the path evaluation takes, with
random weights (the cost of a network does not depend on its weights). A "pose" is one
output frame: a (B, N, 54) batch gives B·N poses.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from enum import Enum
from typing import Callable

import torch

from ..config import ExperimentConfig, Method, cpu_agrol, cpu_han, load_config, to_container
from ..diffusion import denoiser_calls
from ..geometry import SPARSE_DIM
from ..models import AGRoLConfig, AvatarPoserConfig, HANConfig, count_parameters
from ..training.module import InferencePrecision, MotionModule
from .flops import count_flops
from .timing import interleaved

#: The methods compared, in table order. HAD and HAN-SP come from one module (the pair).
MODELS = ("had", "han_sp", "agrol", "agrol_mlp", "avatarposer")
_METHOD = {"had": Method.had, "han_sp": Method.had, "agrol": Method.agrol, "agrol_mlp": Method.agrol_mlp,
           "avatarposer": Method.avatarposer}
_NETWORKS = {"had": ("han_ap", "han_sp"), "han_sp": ("han_sp",), "agrol": ("agrol",),
             "agrol_mlp": ("agrol_mlp",), "avatarposer": ("avatarposer",)}


class Size(str, Enum):
    default = "default"  # the CPU-sized main job: config.cpu_han(), config.cpu_agrol()
    paper = "paper"  # the paper's: HANConfig(), AGRoLConfig() (D = 512)
    tiny = "tiny"  # seconds, for tests


def size_config(size: Size | str) -> ExperimentConfig:
    """The experiment config of ``size`` (AvatarPoser has one size: its paper's)."""
    size = Size(size)
    cfg = load_config()
    if size is Size.default:
        return replace(cfg, han=cpu_han(), agrol=cpu_agrol())
    if size is Size.paper:
        return replace(cfg, han=HANConfig(), agrol=AGRoLConfig(), avatarposer=AvatarPoserConfig())
    return load_config([], [
        "data.window=48", "han.latent_dim=32", "han.ife_blocks=1", "han.hmr_dim=16", "han.tfp_scales=[2,4]",
        "agrol.latent_dim=32", "agrol.num_blocks=2", "avatarposer.embed_dim=32", "avatarposer.ffn_dim=64",
        "avatarposer.head_hidden=32", "avatarposer.num_layers=1",
    ])


def build_modules(cfg: ExperimentConfig, seed: int = 0) -> dict[str, MotionModule]:
    """One eval-mode MotionModule per method of MODELS (HAD and HAN-SP share one)."""
    modules: dict[Method, MotionModule] = {}
    for method in dict.fromkeys(_METHOD.values()):
        torch.manual_seed(seed)
        modules[method] = MotionModule(to_container(replace(cfg, method=method))).eval()
    return {name: modules[_METHOD[name]] for name in MODELS}


def network_calls(module: MotionModule, name: str) -> int:
    """Network evaluations per window: 2·Rp + Ra for HAD, R for a HAN alone, 5 for AGRoL."""
    if not module.is_diffusion:
        return 1
    return denoiser_calls(module.sampling_plan(name)[1])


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


def random_sparse(batch: int, frames: int, seed: int = 0) -> torch.Tensor:
    """(batch, frames, 54) a stand-in tracker input (the cost does not depend on the values)."""
    return torch.randn(batch, frames, SPARSE_DIM, generator=torch.Generator().manual_seed(seed))


def predictors(modules: dict[str, MotionModule], precisions: tuple[str, ...], **kwargs
               ) -> dict[tuple[str, str], Callable[[torch.Tensor], torch.Tensor]]:
    return {(name, p): modules[name].predictor(name, precision=p, **kwargs) for name in modules for p in precisions}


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
    calls = predictors(modules, precisions)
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


def batch_scaling(cfg: ExperimentConfig, batches: tuple[int, ...], rounds: int, fast: str) -> dict[str, dict[str, float]]:
    """ms per pose of HAD and AGRoL (``fast`` precision) at each batch size: {str(batch): {model: ms}}."""
    modules = build_modules(cfg)
    frames = cfg.data.window
    calls = {name: modules[name].predictor(name, precision=fast) for name in ("had", "agrol")}
    out = {}
    for batch in batches:
        sparse = random_sparse(batch, frames)
        t = interleaved({n: (lambda f=f: f(sparse)) for n, f in calls.items()}, rounds=rounds)
        out[str(batch)] = {n: t[n].median / (batch * frames) * 1e3 for n in calls}
    return out


#: HAN sizes (latent_dim, ife_blocks, hmr_dim, tfp_scales) for the size study: the default,
#: then smaller ones down to a toy, to show where HAD's cost stops following HAN's size.
HAN_SIZES = ((192, 2, 96, (2, 4, 8)), (128, 1, 64, (2, 4, 8)), (64, 1, 32, (4, 8)), (32, 1, 16, (2, 4, 8)))


def han_size_study(cfg: ExperimentConfig, sizes, batch: int, rounds: int, fast: str) -> list[dict]:
    """HAD at each HAN size of ``sizes`` against AGRoL at ``cfg``'s size, interleaved in pairs:
    [{"latent_dim", "ife_blocks", "hmr_dim", "tfp_scales", "params", "gflop_per_pose",
    "ms_per_pose", "had_vs_agrol"}] (``fast`` precision)."""
    agrol = build_modules(cfg)["agrol"]
    sparse = random_sparse(batch, cfg.data.window)
    agrol_predict = agrol.predictor("agrol", precision=fast)
    out = []
    for latent, ife, hmr, scales in sizes:
        han = replace(cfg.han, latent_dim=latent, ife_blocks=ife, hmr_dim=hmr, tfp_scales=tuple(scales))
        module = build_modules(replace(cfg, han=han))["had"]
        had = module.predictor("had", precision=fast)
        t = interleaved({"had": lambda: had(sparse), "agrol": lambda: agrol_predict(sparse)}, rounds=rounds)
        out.append({
            "latent_dim": latent, "ife_blocks": ife, "hmr_dim": hmr, "tfp_scales": list(scales),
            "params": parameters(module, "had"),
            "gflop_per_pose": count_flops(lambda: module.predictor("had")(sparse[:1])) / cfg.data.window / 1e9,
            "ms_per_pose": t["had"].median / (batch * cfg.data.window) * 1e3,
            "had_vs_agrol": t["had"].median / t["agrol"].median,
        })
    return out
