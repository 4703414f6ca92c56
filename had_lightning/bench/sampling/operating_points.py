"""Offline operating points: HAD at several sampler steps R against AGRoL, each as
(ms per pose, val MPJPE, jitter), so that "as cheap as AGRoL at equal accuracy" is measured.

The cost is timed on the checkpoints' own networks (their size and window), or on random
weights at the bench's size where no checkpoint is given (a network's cost does not depend on
its weights), HAD at each R and AGRoL at its own 5 steps interleaved in the same rounds.
Each backend runs both methods the same way (the ratio is the figure, issue 14):

- ``eager_bf16``: PyTorch under bf16 autocast (the bench's fast precision, the default);
- ``eager_fp32``: PyTorch, fp32 (what every table is computed with);
- ``compiled_bf16``: ``torch.compile`` (inductor fuses the element-wise chains), bf16;
- ``onnxruntime``: each network's x0 denoiser through ONNX Runtime on one thread (its
  fused LayerNorm and element-wise kernels), fp32, the same sampler loop around it.

The accuracy of each R comes from a trained HAD checkpoint on the val split, sampled in
fp32 eager (the sampler's steps are a test-time choice: no retraining; the backends agree
to ~1e-6, ``tests/test_apps_onnx.py``), and AGRoL's from a trained AGRoL checkpoint when
one is given.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import torch

from ...config import ExperimentConfig
from ...diffusion import denoiser_calls
from ...inference import Backend, InferencePrecision, batch_predictor, predictor, sampling_plan, with_steps
from ...training.module import MotionModule
from ..tools.subjects import build_modules, random_sparse, trained_module
from ..tools.timing import interleaved

#: Offline backends: name -> (``inference.Backend``, precision).
BACKENDS = {"eager_bf16": (Backend.eager, InferencePrecision.bf16),
            "eager_fp32": (Backend.eager, InferencePrecision.fp32),
            "compiled_bf16": (Backend.compiled, InferencePrecision.bf16),
            "onnxruntime": (Backend.onnxruntime, InferencePrecision.fp32)}


@dataclass
class OperatingPoint:
    method: str  # "had" (or another sampler of the pair: "amr_only", "pmr_only") or "agrol"
    steps: int  # R
    network_calls: int  # per window
    ms_per_pose: float
    vs_agrol: float  # ms_per_pose / AGRoL's in the same backend (timed in the same rounds)
    val_mpjpe: float | None  # cm, on the checkpoint's val takes (None: no checkpoint)
    val_jitter: float | None  # 10² m/s³
    backend: str = "eager_bf16"  # a key of BACKENDS


def _val_scorer(module: MotionModule | None, cache: str | Path | None, max_sequences: int):
    """(method, steps) -> MPJPE and jitter on a trained module's val takes, loaded once; None
    without a module or a prepared cache."""
    if module is None:
        return None
    from ...evaluation import evaluate
    from ...inference.model import run_cache

    cache = cache or module.cfg.data.cache_dir  # default: the run's own data
    if not (Path(cache) / "manifest.json").exists():
        return None
    sequences = run_cache(module, cache).split_features("val")  # the run's own skeleton and normalisation
    sequences = sequences[:max_sequences] if max_sequences else sequences

    def score(method: str, steps: int | None) -> dict[str, float]:
        with torch.inference_mode():
            result = evaluate(predictor(module, method, with_steps(module, steps)), sequences, module.offsets,
                              window=module.cfg.data.window, batch_size=module.cfg.eval.batch_windows, method=method)
        return {"mpjpe": result.mean["mpjpe"], "jitter": result.mean["jitter"]}

    return score


def operating_points(cfg: ExperimentConfig, steps: tuple[int, ...], batch: int, rounds: int, fast: str,
                     had_checkpoint: str | Path | None, agrol_checkpoint: str | Path | None, cache: str | Path | None,
                     max_sequences: int = 0, backends: tuple[str, ...] | None = None,
                     extra: tuple[tuple[str, int], ...] = ()) -> list[dict]:
    """HAD at each of ``steps``, then each ``extra`` (method of the pair, R), e.g.
    ("amr_only", 5): Table 3's sampler without PMR), and AGRoL, as OperatingPoint dicts, per
    backend (AGRoL last in each). ``backends``: keys of BACKENDS (default: eager at ``fast``)."""
    backends = backends or (f"eager_{fast}",)
    unknown = [b for b in backends if b not in BACKENDS]
    if unknown:
        raise ValueError(f"unknown backend {unknown[0]!r} (one of {', '.join(BACKENDS)})")
    trained_had, trained_agrol = trained_module(had_checkpoint), trained_module(agrol_checkpoint)
    # Each method timed at its checkpoint's own size and window: a leaner or a paper-size run
    # costs what it is, not what ``cfg`` says.
    built = build_modules(cfg) if trained_had is None or trained_agrol is None else {}
    had, agrol = trained_had or built["had"], trained_agrol or built["agrol"]
    points = [("had", r) for r in steps] + list(extra)
    network_calls = {(m, r): denoiser_calls(sampling_plan(had, m, with_steps(had, r))[1])
                     for m, r in points}
    agrol_plan = sampling_plan(agrol, "agrol")[1]
    agrol_key = ("agrol", agrol_plan.steps)
    windows = {"had": had.cfg.data.window, "agrol": agrol.cfg.data.window}
    sparse = {name: random_sparse(batch, n) for name, n in windows.items()}
    calls = {}
    for b in backends:
        kind, precision = BACKENDS[b]
        calls |= {(b, m, r): batch_predictor(had, m, r, kind, precision) for m, r in points}
        calls[(b, *agrol_key)] = batch_predictor(agrol, "agrol", None, kind, precision)
    network = {k: "agrol" if k[1] == "agrol" else "had" for k in calls}
    timings = interleaved({k: (lambda f=f, x=sparse[network[k]]: f(x)) for k, f in calls.items()}, rounds=rounds)
    ms = {k: t.median / (batch * windows[network[k]]) * 1e3 for k, t in timings.items()}
    score_had, score_agrol = _val_scorer(trained_had, cache, max_sequences), _val_scorer(trained_agrol, cache, max_sequences)
    had_acc = {(m, r): score_had(m, r) if score_had else {} for m, r in points}
    agrol_acc = score_agrol("agrol", None) if score_agrol else {}
    rows = []
    for b in backends:
        base = ms[(b, *agrol_key)]
        for m, r in points:
            rows.append(OperatingPoint(m, r, network_calls[(m, r)], ms[(b, m, r)], ms[(b, m, r)] / base,
                                       had_acc[(m, r)].get("mpjpe"), had_acc[(m, r)].get("jitter"), b))
        rows.append(OperatingPoint("agrol", agrol_plan.steps, denoiser_calls(agrol_plan), base, 1.0,
                                   agrol_acc.get("mpjpe"), agrol_acc.get("jitter"), b))
    return [asdict(r) for r in rows]


def main(argv: list[str] | None = None) -> int:
    """``python -m had_lightning.bench.sampling.operating_points``: the operating points of two trained runs alone
    (the full ``bench`` times them on the CMU pair), on one thread by default, as JSON."""
    import argparse
    import json
    import sys

    from ...config import load_config
    from ...threads import torch_threads

    parser = argparse.ArgumentParser(prog="python -m had_lightning.bench.sampling.operating_points", description=main.__doc__)
    parser.add_argument("--had", default="pretrained/had_default/checkpoints/best.ckpt", help="HAD checkpoint")
    parser.add_argument("--agrol", default="pretrained/agrol/checkpoints/best.ckpt", help="AGRoL checkpoint")
    parser.add_argument("--steps", default="8,5,4,3,2", help="HAD's sampler steps R to try")
    parser.add_argument("--extra", default="", help="more points of the pair as METHOD:R, comma-separated, "
                                                    "e.g. amr_only:5 (Table 3's sampler without PMR)")
    parser.add_argument("--backends", default="eager_bf16",
                        help=f"comma-separated, each timed for both methods: {', '.join(BACKENDS)}")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--out", help="write the rows as JSON here")
    args = parser.parse_args(argv)
    with torch_threads(args.threads):
        rows = operating_points(load_config(), tuple(int(s) for s in args.steps.split(",")), batch=16,
                                rounds=args.rounds, fast="bf16", had_checkpoint=args.had, agrol_checkpoint=args.agrol,
                                cache=None, backends=tuple(args.backends.split(",")),
                                extra=tuple((m, int(r)) for m, r in (p.split(":") for p in args.extra.split(",") if p)))
    for row in rows:
        print(json.dumps(row))
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        command = " ".join(["python -m had_lightning.bench.sampling.operating_points", *(sys.argv[1:] if argv is None else argv)])
        Path(args.out).write_text(json.dumps({"command": command,
                                              "had": args.had, "agrol": args.agrol, "threads": args.threads,
                                              "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
