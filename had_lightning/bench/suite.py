"""The whole bench, in one process: its options, the run, and bench.json's dict."""

from __future__ import annotations

import os
import platform
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import torch

from ..config import Method
from ..roots import RESOURCE_ROOT
from .sampling.cost_scaling import HAN_SIZES, batch_scaling, han_size_study
from .sampling.offline_cost import offline_costs, size_entry
from .tools.subjects import MODELS, size_config


@dataclass
class BenchOptions:
    sizes: tuple[str, ...] = ("default", "paper")
    precision: str = "bf16"  # the fast path's; fp32 is always timed beside it
    threads: int = 0  # offline and training threads (0: torch's default, the cores)
    batch: dict[str, int] = field(default_factory=lambda: {"default": 16, "paper": 8, "tiny": 4})
    rounds: int = 5  # interleaved rounds of the offline timings
    peak_size: int = 2048
    scaling_batches: tuple[int, ...] = (1, 4, 16, 64)  # HAD and AGRoL at the first size
    pair: bool = True  # time PMR's vmapped pair against two calls
    online_frames: int = 100  # per model and precision, one thread
    training_steps: int = 4  # measured steps per round (plus one warm-up)
    training_rounds: int = 3
    training_size: str = "default"
    # Steps/s of each method's training, eager against train.compile (0: skip). The quick
    # mode times the tiny size and only AGRoL-MLP (the cheapest compile), so that the test stays short.
    throughput_steps: int = 6
    throughput_methods: tuple[str, ...] = ("had", "agrol", "agrol_mlp", "avatarposer")
    # Offline operating points: HAD at these R against AGRoL, (ms/pose, val MPJPE, jitter);
    # the accuracy from `checkpoint` (HAD) and `agrol_checkpoint` on their own val takes.
    operating_steps: tuple[int, ...] = (8, 5, 4)
    # ... and these (method of the pair, R): the AMR-only sampler at AGRoL's 5 calls (RESULTS.md session 6)
    operating_extra: tuple[tuple[str, int], ...] = (("amr_only", 5),)
    agrol_checkpoint: str = str(RESOURCE_ROOT / "pretrained" / "agrol_cmu" / "checkpoints" / "best.ckpt")
    # Online latency frontier: these trained runs x online_steps x online_backends, 1 thread.
    online_runs: tuple[str, ...] = (str(RESOURCE_ROOT / "pretrained" / "had_cmu"), str(RESOURCE_ROOT / "pretrained" / "had_online"))
    online_steps: tuple[int, ...] = (8, 6, 5, 4, 2)  # 6: the shipped had_online's R
    online_backends: tuple[str, ...] = ("eager", "compiled", "onnxruntime")
    frontier_frames: int = 60
    compile: bool = False  # cold torch.compile of HAD and AGRoL at the first size (~3 min more)
    han_sizes: bool = True  # HAD at smaller HANs against AGRoL
    kernels: bool = True
    profile: bool = True  # matmul share of HAD's and AGRoL's time
    arm_ik: bool = True  # geometry.solve_arms per pose, one thread (~2 s)
    # The trained HAD of the accuracy checks (bf16 effect, operating points): the shipped CMU pair
    # (had_cmu, agrol_cmu: what bench.json measured; 7 val takes, so the accuracy runs are short),
    # on its own data (cache None: the run's own cache_dir; the data loader study reads it too).
    checkpoint: str = str(RESOURCE_ROOT / "pretrained" / "had_cmu" / "checkpoints" / "best.ckpt")
    cache: str | None = None
    accuracy: bool = True
    accuracy_takes: int = 0  # 0: every val take

    @classmethod
    def quick(cls) -> BenchOptions:
        """Seconds, not minutes: tiny networks, one thread, few rounds, no checkpoint (the test's run)."""
        return cls(sizes=("tiny",), threads=1, rounds=2, peak_size=512, scaling_batches=(1, 4), online_frames=8,
                   training_steps=2, training_rounds=1, training_size="tiny", accuracy=False,
                   throughput_steps=2, throughput_methods=("agrol_mlp",), operating_steps=(2,),
                   operating_extra=(("amr_only", 2),),
                   online_runs=(), online_steps=(2,), online_backends=("eager", "onnxruntime"), frontier_frames=4,
                   arm_ik=False)


def _log(message: str) -> None:
    print(f"[bench {time.strftime('%H:%M:%S')}] {message}", flush=True)


def machine() -> dict:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "threads": torch.get_num_threads(), "torch": torch.__version__,
            "load_average_at_start": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


def run_bench(options: BenchOptions, command: str = "python -m had_lightning bench") -> dict:
    """Everything the bench measures, as bench.json's dict (the thread count is restored after)."""
    threads = torch.get_num_threads()
    if options.threads:
        torch.set_num_threads(options.threads)
    try:
        return _run(options, command)
    finally:
        torch.set_num_threads(threads)


def _run(options: BenchOptions, command: str) -> dict:
    from .sampling.arm_ik_cost import arm_ik_cost
    from .sampling.bf16_accuracy import precision_effect
    from .sampling.compile_payoff import compile_gain
    from .sampling.kernel_swaps import han_tfp_swap, kernel_swaps, tfp_up_swap
    from .sampling.online_frontier import run_frontier
    from .sampling.online_latency import online_latencies
    from .sampling.operating_points import operating_points
    from .sampling.time_by_op import sampler_time_by_op
    from .sampling.vmapped_pair import pair_against_two_calls
    from .tools.matmul_peak import matmul_peaks
    from .training.compiled_steps import training_throughput
    from .training.lightning_overhead import training_cost

    started = time.perf_counter()
    fast = options.precision
    result: dict = {"command": command, "machine": machine(), "precision": fast}
    load = result["machine"]["load_average_at_start"]
    if load and load[0] > 0.5 * (os.cpu_count() or 1) and torch.get_num_threads() > 1:
        _log(f"warning: the machine is busy (load {load[0]:.1f} on {os.cpu_count()} cores); with "
             f"{torch.get_num_threads()} threads OpenMP waits on the other jobs and small ops slow down "
             "many-fold; --threads 1 gives steadier ratios")

    _log(f"matmul peak {options.peak_size}^3")
    peaks = matmul_peaks(options.peak_size)
    result["peak_gflops"] = peaks[fast]
    result["peak_gflops_by_dtype"] = peaks
    result["peak_size"] = options.peak_size

    first = options.sizes[0]
    for size in options.sizes:
        cfg = size_config(size)
        batch = options.batch[size]
        # AvatarPoser has one size (its paper's): timed once, at the first size.
        models = MODELS if size == first else tuple(m for m in MODELS if m != "avatarposer")
        _log(f"offline sampling, {size} size, {batch} windows per call")
        costs = offline_costs(cfg, batch, options.rounds, peaks, fast, models=models)
        if "avatarposer" not in costs:
            costs["avatarposer"] = result[first]["_costs"]["avatarposer"]
        result[size] = {**size_entry(costs, peaks, fast, batch), "_costs": costs}
    for size in options.sizes:
        result[size].pop("_costs")
    result["had_vs_agrol"] = result[first]["had_vs_agrol"]
    result["had_peak_fraction"] = result[first]["had_peak_fraction"]
    result["size"] = first
    result["window"] = size_config(first).data.window

    cfg = size_config(first)
    batch = options.batch[first]
    precisions = tuple(dict.fromkeys(("fp32", fast)))
    if options.profile:
        _log("time by op (one profiled call each)")
        result["time_by_op"] = sampler_time_by_op(
            cfg, batch, precisions, {m: result[first][m]["gflop_per_pose"] for m in ("had", "agrol")})
    if options.scaling_batches:
        _log("batch scaling")
        result["batch_scaling"] = batch_scaling(cfg, options.scaling_batches, max(options.rounds // 2, 1), fast)
    if options.han_sizes and first == "default":
        _log("HAN sizes: HAD against AGRoL")
        result["han_sizes"] = han_size_study(cfg, HAN_SIZES, batch, max(options.rounds - 1, 1), fast)
    if options.pair:
        _log("PMR pair (vmap) against two calls")
        result["pmr_pair"] = pair_against_two_calls(cfg, sorted({1, batch}), precisions, options.rounds)
    if options.online_frames:
        _log(f"online latency, {options.online_frames} frames per model, 1 thread")
        result["online"] = online_latencies(cfg, options.online_frames, precisions)
    if options.training_steps:
        _log("training: Lightning against a bare loop; data waiting")
        tcfg = size_config(options.training_size)
        if options.training_size == "tiny":
            tcfg = replace(tcfg, data=replace(tcfg.data, batch_size=8))
        result["training"] = asdict(training_cost(tcfg, options.training_steps, options.training_rounds,
                                                  options.cache or tcfg.data.cache_dir))
    if options.throughput_steps:
        _log(f"training steps/s, eager against train.compile: {', '.join(options.throughput_methods)}")
        tcfg = size_config(options.training_size)
        if options.training_size == "tiny":
            tcfg = replace(tcfg, data=replace(tcfg.data, batch_size=8))
        result["training_throughput"] = training_throughput(
            tcfg, options.throughput_steps, tuple(Method(m) for m in options.throughput_methods))
    if options.operating_steps:
        _log(f"offline operating points: HAD at R = {', '.join(map(str, options.operating_steps))} against AGRoL")
        result["operating_points"] = operating_points(
            cfg, options.operating_steps, batch, options.rounds, fast, options.checkpoint, options.agrol_checkpoint,
            options.cache, options.accuracy_takes, extra=options.operating_extra)
        had_at = {row["steps"]: row for row in result["operating_points"] if row["method"] == "had"}
        result["had_vs_agrol_at"] = {str(r): row["vs_agrol"] for r, row in had_at.items()}
    if options.online_steps:
        _log("online latency frontier (1 thread): runs x R x backends")
        result["online_frontier"] = run_frontier(options.online_runs, cfg, options.online_steps, options.online_backends,
                                                 options.frontier_frames)
    if options.compile:
        _log("torch.compile (cold cache)")
        result["compile"] = compile_gain(cfg, batch, options.rounds, fast)
    if options.kernels:
        _log("kernel swaps")
        result["kernels"] = kernel_swaps(batch, cfg.data.window, cfg.han.latent_dim, options.rounds) | \
            tfp_up_swap(batch, cfg.data.window, cfg.han.latent_dim, options.rounds) | \
            {"han_tfp_up": han_tfp_swap(cfg.han, batch, options.rounds)}
    if options.arm_ik:
        _log("arm IK (geometry.solve_arms), 1 thread")
        result["arm_ik"] = arm_ik_cost(options.rounds)
    if options.accuracy:
        _log("bf16 against fp32 on the checkpoint's val takes")
        result["bf16_metrics"] = precision_effect(options.checkpoint, options.cache, max_sequences=options.accuracy_takes)
    else:
        result["bf16_metrics"] = {"skipped": "not asked for (--quick)"}
    result["seconds"] = time.perf_counter() - started
    return result
