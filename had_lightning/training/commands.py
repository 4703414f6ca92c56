"""``ship``: the command that turns a run folder into a committed ``pretrained/`` run."""

from __future__ import annotations

import argparse
import sys


def _ship(args: argparse.Namespace) -> int:
    from ..config import ConfigError
    from .run import test
    from .ship import ship

    try:
        out = ship(args.run, args.out, args.overrides, force=args.force)
        if args.test:  # the shipped folder scores itself: its metrics.json is what `test --run OUT` gives
            test(out / "checkpoints" / "best.ckpt", cache_dir=args.cache, out_dir=out, progress=args.progress)
    except (ConfigError, FileNotFoundError, ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.test:
        print(f"shipped {args.run} -> {out}, scored on its test split ({out / 'metrics.json'})")
    else:
        print(f"shipped {args.run} -> {out} (then: python -m had_lightning test --run {out} --out {out})")
    return 0


def register(subparsers) -> None:
    ship = subparsers.add_parser("ship", help="a run folder -> a small portable folder to commit (pretrained/NAME)")
    ship.add_argument("--run", required=True, help="the trained run folder")
    ship.add_argument("--out", required=True, help="where the shipped run goes, e.g. pretrained/had_online")
    ship.add_argument("--force", action="store_true", help="replace what --out holds")
    ship.add_argument("--test", action="store_true",
                      help="then score the shipped run on its test split into --out (metrics.json/md), as "
                           "`test --run OUT --out OUT` would")
    ship.add_argument("--cache", help="with --test: the prepared dataset folder (default: the run's)")
    ship.add_argument("--progress", action="store_true", help="with --test: a per-take bar on stderr")
    ship.add_argument("overrides", nargs="*", help="sampler.*/eval.* settings to ship with, e.g. sampler.steps=4")
    ship.set_defaults(func=_ship)
