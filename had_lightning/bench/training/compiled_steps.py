"""Training throughput: optimiser steps per second of each method, eager (today's path)
against ``train.compile`` (the networks through ``torch.compile``), in one run.

Both variants start from the same weights and take the same steps on the same fixed
batch (the module's own losses, backward, per-network clip, Adam, in the config's
precision), their steps interleaved, so a background job slows both alike. The losses
after the last step are compared: compiling must not change what is learnt (the
difference is float rounding in fused kernels, reported as a relative difference).
"""

from __future__ import annotations

import copy
import statistics
import time
from dataclasses import asdict, dataclass, replace

import torch

from ...config import ExperimentConfig, Method, to_container
from ...training.module import MotionModule
from .lightning_overhead import plain_step, synthetic_batch

#: The methods whose training is timed, in table order.
TRAINED = (Method.had, Method.agrol, Method.agrol_mlp, Method.avatarposer)


@dataclass
class Throughput:
    method: str
    eager_steps_per_s: float  # median over the measured steps
    compiled_steps_per_s: float
    ratio: float  # compiled / eager: the speed-up of train.compile
    compile_s: float  # the first compiled step (compilation)
    loss_eager: float  # the loss at the last measured step
    loss_compiled: float
    loss_rel_diff: float  # |compiled - eager| / eager at that step


def method_throughput(cfg: ExperimentConfig, method: Method, steps: int, seed: int = 0) -> Throughput:
    """Eager against compiled training of ``method`` at ``cfg``'s sizes, ``steps`` each."""
    cfg = replace(cfg, method=method)
    torch.manual_seed(seed)
    eager = MotionModule(to_container(replace(cfg, train=replace(cfg.train, compile=False)))).train()
    compiled = MotionModule(to_container(replace(cfg, train=replace(cfg.train, compile=True)))).train()
    compiled.load_state_dict(copy.deepcopy(eager.state_dict()))
    batch = synthetic_batch(cfg.data.batch_size, cfg.data.window, seed)
    run_eager, run_compiled = plain_step(eager, cfg, batch), plain_step(compiled, cfg, batch)
    start = time.perf_counter()
    run_compiled()  # compiles forward and backward
    compile_s = time.perf_counter() - start
    run_eager()  # the same first step, so both stay in step
    times = {"eager": [], "compiled": []}
    losses = {}
    for i in range(steps):
        order = (("eager", run_eager), ("compiled", run_compiled))
        for name, run in order if i % 2 == 0 else order[::-1]:
            start = time.perf_counter()
            losses[name] = run()
            times[name].append(time.perf_counter() - start)
    e, c = statistics.median(times["eager"]), statistics.median(times["compiled"])
    return Throughput(method.value, 1 / e, 1 / c, e / c, compile_s, losses["eager"], losses["compiled"],
                      abs(losses["compiled"] - losses["eager"]) / abs(losses["eager"]))


def training_throughput(cfg: ExperimentConfig, steps: int, methods=TRAINED) -> dict[str, dict]:
    """{method: Throughput as a dict} for each of ``methods``."""
    return {m.value: asdict(method_throughput(cfg, m, steps)) for m in methods}
