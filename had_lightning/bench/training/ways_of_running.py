"""Training samples per second by way of running, as ratios measured in one run.

Ways (``WAYS``): one process with torch's default threads (the ``fit`` of before, the
baseline), the same with ``train.compile``, and two DDP processes of one thread each (gloo,
the gradients all-reduced as ``DistributedDataParallel`` does), eager and compiled. Every way
trains the same module from the same weights on the same fixed batch of ``batch`` samples
(each of W processes takes every W-th sample, as ``fit``'s loader does), with the module's
own losses, precision, per-network clip and Adam.

``POSITION_TERM_WAYS`` prices the wrists' FK loss term (``train.position_loss``,
``configs/remedy/hands.yaml``) the same way: ``fit``'s default way with and without it (the
module's stand-in skeleton: the FK's cost does not depend on the bone lengths).

Each way's processes are started once and kept (compiling happens once); the parent then
runs rounds, each way taking ``steps`` steps in turn, the order rotating, so a background
job slows all alike. Idle ways wait on a pipe and use no CPU. Per way: samples/s (the median
step), and the loss after the same number of samples: the ways must learn the same (their
losses differ by float rounding only, reported as a relative difference to the baseline).
"""

from __future__ import annotations

import os
import socket
import statistics
import time
from dataclasses import asdict, dataclass, replace

import torch
import torch.multiprocessing as mp

from ...config import ExperimentConfig, Method, from_container, to_container


@dataclass(frozen=True)
class Way:
    name: str
    processes: int
    threads: int  # per process; 0: torch's default (the cores)
    compile: bool
    hand_weight: float = 0.0  # train.position_loss.hand_weight: the wrists' FK term (0: off)


WAYS = (
    Way("eager_1proc", 1, 0, False),  # the fit before: one process, every core's thread
    Way("compiled_1proc", 1, 0, True),
    Way("ddp2_eager", 2, 1, False),
    Way("ddp2_compiled", 2, 1, True),  # `fit`'s default on a 2-core CPU (trainer.devices=auto, train.compile)
)
BASELINE = "eager_1proc"
#: ``fit``'s default way without and with configs/remedy/hands.yaml's wrists' term (weight 10).
POSITION_TERM_WAYS = (
    Way("ddp2_compiled", 2, 1, True),
    Way("ddp2_compiled_hands", 2, 1, True, hand_weight=10.0),
)


def default_way(method: Method | str) -> str:
    """The way ``fit`` trains ``method`` by default on a 2-core CPU: two processes, compiled
    unless the method's experiment file turns ``train.compile`` off (AvatarPoser's does)."""
    from ...config import EXPERIMENT_DIR, load_config

    method = Method(method)
    experiment = [f"experiment={method.value}"] if (EXPERIMENT_DIR / f"{method.value}.yaml").exists() else []
    return "ddp2_compiled" if load_config([], experiment).train.compile else "ddp2_eager"


@dataclass
class WayResult:
    way: str
    processes: int
    threads: int
    compile: bool
    samples_per_s: float  # batch / median step seconds
    step_ms: float
    loss: float  # after every way's same steps on the same samples
    loss_rel_diff: float  # |loss - baseline's| / baseline's
    speedup: float  # samples/s over the baseline's


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _worker(rank: int, way: Way, config: dict, batch: int, seed: int, port: int, conns) -> None:
    """One process of ``way``: build, warm up, then run steps when the parent asks."""
    import torch.distributed as dist
    from torch import nn

    from ...training.module import MotionModule
    from .lightning_overhead import plain_step, synthetic_batch

    conn = conns[rank]
    torch.set_num_threads(way.threads or os.cpu_count() or 1)
    world = way.processes
    if world > 1:
        dist.init_process_group("gloo", init_method=f"tcp://127.0.0.1:{port}", rank=rank, world_size=world)
    cfg = from_container(config)
    cfg = replace(cfg, train=replace(cfg.train, compile=way.compile,
                                     position_loss=replace(cfg.train.position_loss, hand_weight=way.hand_weight)))
    torch.manual_seed(seed)
    module = MotionModule(to_container(cfg)).train()
    shard = {k: v[rank::world] for k, v in synthetic_batch(batch, cfg.data.window, seed).items()}
    if world > 1:
        class Losses(nn.Module):  # DDP's forward: the module's losses, so its hooks all-reduce the grads
            def __init__(self, inner: MotionModule):
                super().__init__()
                self.inner = inner

            def forward(self, b):
                losses = self.inner._diffusion_losses(b) if self.inner.is_diffusion else self.inner._regression_losses(b)
                return losses

        ddp = nn.parallel.DistributedDataParallel(Losses(module))
        step = plain_step(module, cfg, shard, losses_of=ddp)
    else:
        step = plain_step(module, cfg, shard)
    step()  # compiles (forward and backward)
    conn.send(("ready", None))
    while True:
        command, count = conn.recv()
        if command == "stop":
            break
        times, loss = [], 0.0
        for _ in range(count):
            start = time.perf_counter()
            loss = step()
            times.append(time.perf_counter() - start)
        if world > 1:  # the mean loss over the processes' shards: the whole batch's loss
            value = torch.tensor([loss])
            dist.all_reduce(value)
            loss = float(value) / world
        conn.send(("done", (times, loss)))
    if world > 1:
        dist.destroy_process_group()


class _Running:
    """A way's processes, started and warmed up, waiting for steps."""

    def __init__(self, way: Way, cfg: ExperimentConfig, batch: int, seed: int):
        ctx = mp.get_context("spawn")
        pairs = [ctx.Pipe() for _ in range(way.processes)]
        self.way, self.conns = way, [parent for parent, _ in pairs]
        self.context = mp.start_processes(_worker, args=(way, to_container(cfg), batch, seed, _free_port(),
                                                          [child for _, child in pairs]),
                                          nprocs=way.processes, join=False, start_method="spawn")
        for conn in self.conns:
            assert conn.recv()[0] == "ready"

    def run(self, steps: int) -> tuple[list[float], float]:
        for conn in self.conns:
            conn.send(("run", steps))
        replies = [conn.recv()[1] for conn in self.conns]
        return replies[0]  # rank 0's step times and the batch's loss

    def stop(self) -> None:
        for conn in self.conns:
            conn.send(("stop", 0))
        self.context.join()


def method_speedup(cfg: ExperimentConfig, method: Method, steps: int, rounds: int, ways=WAYS,
                   seed: int = 0) -> dict[str, WayResult]:
    """{way name: WayResult} of ``method`` at ``cfg``'s sizes and batch."""
    cfg = replace(cfg, method=method)
    batch = cfg.data.batch_size
    running = [_Running(way, cfg, batch, seed) for way in ways]
    times: dict[str, list[float]] = {w.name: [] for w in ways}
    losses: dict[str, float] = {}
    try:
        for r in range(rounds):
            order = running[r % len(running):] + running[: r % len(running)]
            for run in order:
                step_times, losses[run.way.name] = run.run(steps)
                times[run.way.name] += step_times
    finally:
        for run in running:
            run.stop()
    base_ms = statistics.median(times[ways[0].name]) * 1e3
    out = {}
    for way in ways:
        ms = statistics.median(times[way.name]) * 1e3
        base_loss = losses[ways[0].name]
        out[way.name] = WayResult(way.name, way.processes, way.threads, way.compile, batch / ms * 1e3, ms,
                                  losses[way.name], abs(losses[way.name] - base_loss) / abs(base_loss), base_ms / ms)
    return out


def position_term_cost(cfg: ExperimentConfig, methods, steps: int = 4, rounds: int = 3) -> dict:
    """bench.json's ``position_term_cost``: {method: the default way's step ms without and with
    the wrists' FK term, and their ratio (``cost``: with / without), measured in one run}."""
    out = {}
    for m in methods:
        per = method_speedup(cfg, Method(m), steps, rounds, ways=POSITION_TERM_WAYS)
        plain, hands = (per[w.name] for w in POSITION_TERM_WAYS)
        out[Method(m).value] = {"step_ms": plain.step_ms, "step_ms_hands": hands.step_ms,
                                "cost": hands.step_ms / plain.step_ms, "loss": plain.loss, "loss_hands": hands.loss}
    return {"position_term_cost": out,
            "position_term_cost_setup": {"ways": [asdict(w) for w in POSITION_TERM_WAYS], "batch": cfg.data.batch_size,
                                         "frames": cfg.data.window, "precision": str(cfg.train.precision),
                                         "steps_per_round": steps, "rounds": rounds}}


def training_speedup(cfg: ExperimentConfig, methods, steps: int = 4, rounds: int = 3) -> dict:
    """bench.json's ``training_ways`` ({method: {way: WayResult}}) and ``training_speedup``
    ({method: samples/s of its default way (``default_way``) / the baseline's})."""
    ways = {Method(m).value: method_speedup(cfg, Method(m), steps, rounds) for m in methods}
    return {
        "training_ways": {m: {w: asdict(r) for w, r in per.items()} for m, per in ways.items()},
        "training_speedup": {m: per[default_way(m)].speedup for m, per in ways.items()},
        "training_speedup_setup": {"baseline": BASELINE, "default": {m: default_way(m) for m in ways},
                                   "batch": cfg.data.batch_size,
                                   "frames": cfg.data.window, "precision": str(cfg.train.precision),
                                   "steps_per_round": steps, "rounds": rounds},
    }
