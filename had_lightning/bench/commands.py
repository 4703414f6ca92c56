"""``python -m had_lightning bench``: writes bench.json and prints the markdown table."""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

#: The full bench's roofline-style figure (README "Speed"); the repo root is two folders up.
ROOFLINE = Path(__file__).resolve().parents[2] / "docs" / "images" / "bench_roofline.png"


def register(subparsers) -> None:
    bench = subparsers.add_parser("bench", help="speed of HAD and its peers on this machine (bench.json + table)")
    bench.add_argument("--out", help="where the results go (default: ./bench.json for the full bench; "
                       "--quick writes nothing unless --out is given, so it never replaces the shipped bench.json)")
    bench.add_argument("--quick", action="store_true", help="about a minute: tiny networks, few rounds")
    bench.add_argument("--precision", choices=("bf16", "fp32"), help="the fast path's precision (default: bf16)")
    bench.add_argument("--threads", type=int, help="intra-op threads (default: all cores; online is always 1)")
    bench.add_argument("--no-compile-training", action="store_true",
                       help="skip the compiled-training steps/s study (~1 min of compiling per method)")
    bench.add_argument("--size", action="append", choices=("default", "paper", "tiny"),
                       help="network sizes, first one leads (repeatable; default: default, paper)")
    bench.add_argument("--checkpoint", help="trained HAD checkpoint for the bf16 check and the operating points' "
                       "accuracy (default: pretrained/had_cmu/checkpoints/best.ckpt)")
    bench.add_argument("--cache", help="prepared data for those checks and the data loader (default: the run's own)")
    bench.add_argument("--compile", action="store_true", help="add the torch.compile study (cold cache, ~3 min more)")
    bench.add_argument("--no-training", action="store_true", help="skip the training measurements")
    bench.add_argument("--training-speedup", action="store_true",
                       help="only the training samples/s of each way of running (1 process, compiled, 2 DDP "
                            "processes), merged into --out (default bench.json) as training_ways/training_speedup")
    bench.add_argument("--position-term-cost", action="store_true",
                       help="only the step time of fit's default way with and without the wrists' FK loss term "
                            "(configs/remedy/hands.yaml), merged into --out (default bench.json) as position_term_cost")
    bench.add_argument("--joins", action="store_true",
                       help="only the seam and cost of the two offline joins (blend, inpaint) of had_default on the "
                            "salsa example and a bandai2 clip (~1 min); with --out, merged into that file as 'joins'")
    bench.add_argument("--methods", default="had,agrol,agrol_mlp,avatarposer",
                       help="with --training-speedup or --position-term-cost: the methods, comma-separated")
    bench.set_defaults(func=_bench)


def merge_into(out: Path, update) -> None:
    """``update(bench)`` on ``out``'s JSON (an empty dict where there is none yet), written back:
    a partial bench run keeps every other key of the file."""
    bench = json.loads(out.read_text()) if out.exists() else {}
    update(bench)
    out.write_text(json.dumps(bench, indent=1, allow_nan=False) + "\n")


def merge_training_speedup(bench: dict, result: dict) -> dict:
    """``bench`` (bench.json's dict) with ``result``'s methods put in (the others kept, with
    the setup of the run that measured each: ``training_speedup_setup[method]``)."""
    for key in ("training_ways", "training_speedup"):
        bench.setdefault(key, {}).update(result[key])
    setups = bench.get("training_speedup_setup", {})
    if "baseline" in setups:  # one setup for all methods (before per-method setups)
        setups = {m: setups for m in bench["training_ways"]}
    setups.update({m: result["training_speedup_setup"] for m in result["training_ways"]})
    bench["training_speedup_setup"] = setups
    return bench


def _training_speedup(args: argparse.Namespace) -> int:
    """``bench --training-speedup`` (bench.json's training_* keys) or ``--position-term-cost``
    (its position_term_cost), with this run's machine."""
    from ..config import Method, load_config
    from .training.ways_of_running import training_speedup
    from .suite import machine

    try:
        methods = [Method(m) for m in args.methods.split(",")]
    except ValueError:
        print(f"error: --methods {args.methods}: each must be one of {', '.join(m.value for m in Method)}",
              file=sys.stderr)
        return 2
    out = Path(args.out or "bench.json")
    command = "python -m had_lightning bench" + "".join(f" {a}" for a in sys.argv[2:])
    cfg = load_config([], ["train.compile=false"])  # each way sets its own
    if args.position_term_cost:
        return _position_term_cost(cfg, methods, out, command, machine())
    result = training_speedup(cfg, methods)
    result["training_speedup_setup"].update(command=command, machine=machine())
    for method, ways in result["training_ways"].items():
        for name, way in ways.items():
            print(f"{method:12s} {name:15s} {way['samples_per_s']:7.1f} samples/s  x{way['speedup']:.2f}  "
                  f"loss {way['loss']:.5f} (rel. diff {way['loss_rel_diff']:.1e})")
    merge_into(out, lambda bench: merge_training_speedup(bench, result))
    print(f"wrote training_ways and training_speedup into {out}")
    return 0


def _position_term_cost(cfg, methods, out: Path, command: str, machine: dict) -> int:
    from ..config import Method
    from .training.ways_of_running import position_term_cost

    result = position_term_cost(cfg, [m for m in methods if m is not Method.avatarposer])  # its FK loss is its own
    result["position_term_cost_setup"].update(command=command, machine=machine)
    for method, cost in result["position_term_cost"].items():
        print(f"{method:12s} {cost['step_ms']:7.0f} ms a step, {cost['step_ms_hands']:7.0f} ms with the wrists' "
              f"term: x{cost['cost']:.2f}")
    merge_into(out, lambda bench: bench.update(result))
    print(f"wrote position_term_cost into {out}")
    return 0


def _joins(args: argparse.Namespace) -> int:
    """``bench --joins``: ``sampling.join_seams`` alone, printed (and merged into --out as ``joins``)."""
    from .sampling.join_seams import join_study, render_joins

    result = join_study()
    result["command"] = "python -m had_lightning bench" + "".join(f" {a}" for a in sys.argv[2:])
    print(render_joins(result))
    if args.out:
        out = Path(args.out)
        merge_into(out, lambda bench: bench.update(joins=result))
        print(f"wrote joins into {out}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from .report import render
    from .suite import BenchOptions, run_bench

    if args.threads is not None and args.threads < 1:
        print(f"error: --threads {args.threads}: need a positive number of threads", file=sys.stderr)
        return 2
    if args.training_speedup or args.position_term_cost:
        return _training_speedup(args)
    if args.joins:
        return _joins(args)
    out = Path(args.out) if args.out else (None if args.quick else Path("bench.json"))
    if out is not None and (out.is_dir() or not os.access(out.parent if str(out.parent) else Path("."), os.W_OK)):
        print(f"error: --out {out}: not a writable file path", file=sys.stderr)
        return 2
    options = BenchOptions.quick() if args.quick else BenchOptions()
    changes = {}
    if args.precision:
        changes["precision"] = args.precision
    if args.threads:
        changes["threads"] = args.threads
    if args.size:
        changes["sizes"] = tuple(args.size)
        if options.training_size not in args.size:
            changes["training_size"] = args.size[0]
    if args.checkpoint:
        changes["checkpoint"] = args.checkpoint
    if args.cache:
        changes["cache"] = args.cache
    if args.compile:
        changes["compile"] = True
    if args.no_training:
        changes["training_steps"] = 0
        changes["throughput_steps"] = 0
    if args.no_compile_training:
        changes["throughput_steps"] = 0
    options = replace(options, **changes)
    command = "python -m had_lightning bench" + ("".join(f" {a}" for a in sys.argv[2:]) if sys.argv[1:2] == ["bench"] else "")
    result = run_bench(options, command=command)
    print(render(result))
    if out is not None:
        from .sampling.roofline import write_roofline

        out.write_text(json.dumps(result, indent=1) + "\n")
        # the shipped bench's figure lives with the README's; an explicit --out keeps its own beside it
        figure = ROOFLINE if not args.out else out.with_name(out.stem + "_roofline.png")
        write_roofline(result, figure)
        print(f"\nwrote {out} and {figure}")
    return 0
