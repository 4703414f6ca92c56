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
    bench.set_defaults(func=_bench)


def _bench(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from .report import render
    from .suite import BenchOptions, run_bench

    if args.threads is not None and args.threads < 1:
        print(f"error: --threads {args.threads}: need a positive number of threads", file=sys.stderr)
        return 2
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
        from .roofline import write_roofline

        out.write_text(json.dumps(result, indent=1) + "\n")
        # the shipped bench's figure lives with the README's; an explicit --out keeps its own beside it
        figure = ROOFLINE if not args.out else out.with_name(out.stem + "_roofline.png")
        write_roofline(result, figure)
        print(f"\nwrote {out} and {figure}")
    return 0
