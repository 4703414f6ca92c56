"""``ship`` (a run folder -> a committed ``pretrained/`` run) and ``cooldown`` (a step checkpoint
-> an annealed fit), and how the training commands exit."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _ship(args: argparse.Namespace) -> int:
    from ..config import ConfigError
    from .run import test
    from .ship import ship

    try:
        out = ship(args.run, args.out, args.overrides, force=args.force)
        if args.test:  # the shipped folder scores itself: its metrics.json is what `test --run OUT` gives
            test(out / "checkpoints" / "best.ckpt", cache_dir=args.cache, out_dir=out, progress=args.progress,
                 force=args.force)  # --force: the folder's old table goes too
    except (ConfigError, FileNotFoundError, ValueError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.test:
        print(f"shipped {args.run} -> {out}, scored on its test split ({out / 'metrics.json'})")
    else:
        print(f"shipped {args.run} -> {out} (then: python -m had_lightning test --run {out} --out {out})")
    return 0


def launched_as_the_command() -> bool:
    """True when this process is ``python -m had_lightning`` / ``had-lightning`` itself.

    Only then may ``fit`` train in several processes: Lightning's DDP launcher starts the
    other ranks by re-running ``sys.argv``, which under pytest or a notebook calling
    :func:`main` would re-run that program instead."""
    argv0 = Path(sys.argv[0])
    return argv0.name == "had-lightning" or (argv0.name == "__main__.py" and argv0.parent.name == "had_lightning")


def exit_code(action) -> int:
    """Run ``action()`` as a training command does: 0; 1 with one ``error:`` line when the
    run itself failed (it diverged); 2 with one line for a fault of the command line or data."""
    from ..config import ConfigError
    from .finite import NonFiniteError

    try:
        action()
    except NonFiniteError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except (ConfigError, FileNotFoundError, ValueError) as err:  # ValueError: the data's one-line faults
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


def _cooldown(args: argparse.Namespace) -> int:
    return exit_code(lambda: _run_cooldown(args))


def _run_cooldown(args: argparse.Namespace) -> None:
    """``cooldown``: the fit a step checkpoint of a constant-lr fit becomes when annealed."""
    from ..config import apply_overrides, from_container
    from ..inference.checkpoints import read_checkpoint
    from .run import fit
    from .schedule import cooldown_for

    ckpt = read_checkpoint(args.source)
    step = int(ckpt["global_step"])
    steps = args.steps or cooldown_for(step, args.share)
    run = Path(args.source).parents[1]  # .../RUN/checkpoints/step_NNNNNN.ckpt
    out = args.out or str(run.with_name(f"{run.name}_cool_{step:06d}"))
    cfg = apply_overrides(from_container(ckpt["hyper_parameters"]["config"]), [
        f"run_dir={out}", f"train.branch_from={Path(args.source).resolve()}", f"train.max_steps={step + steps}",
        "train.max_epochs=-1", f"train.optim.cooldown_steps={steps}", "train.keep_every_n_steps=0", *args.overrides])
    print(f"cooldown of {args.source}: steps {step} -> {step + steps} into {out}", file=sys.stderr)
    fit(cfg, launch=launched_as_the_command())


def register(subparsers) -> None:
    cool = subparsers.add_parser("cooldown", help="anneal a step checkpoint of a constant-lr fit: a linear lr "
                                 "cooldown from it (train.branch_from), into a run folder of its own")
    cool.add_argument("--from", dest="source", required=True, help="checkpoints/step_NNNNNN.ckpt of a fit with "
                      "train.keep_every_n_steps")
    cool.add_argument("--share", type=float, default=0.15, help="cooldown steps as a share of the checkpoint's "
                      "steps (default 0.15)")
    cool.add_argument("--steps", type=int, help="cooldown steps (instead of --share)")
    cool.add_argument("--out", help="the branch's run folder (default: <run>_cool_<step> beside the run)")
    cool.add_argument("overrides", nargs="*", help="key=value overrides of eval/trainer/logger settings")
    cool.set_defaults(func=_cooldown)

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
