"""``python -m had_lightning <command>``: the one entry point.

Heavy imports (Lightning, ~6 s) happen inside the commands that need them.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path


#: Modules that add commands: each has ``register(subparsers)`` and imports its heavy
#: dependencies inside the command's function, so ``--help`` stays fast.
COMMAND_MODULES = (
    "had_lightning.sweeps.commands",  # sweep, table
    "had_lightning.apps.commands",  # reconstruct, render, export
    "had_lightning.bench.commands",  # bench
)


def _data_prepare(args: argparse.Namespace) -> int:
    from .data.cache import ReaderOptions, format_summary, load_manifest, prepare
    from .data.datamodule import DataConfig
    from .data.splits import load_split

    defaults = DataConfig()
    sources = [Path(s) for s in (args.source or defaults.sources)]
    out = Path(args.out or defaults.cache_dir)
    report = prepare(
        sources, out, load_split(args.split or defaults.split),
        ReaderOptions(fps=args.fps, smplh_model=args.smplh, mappings=args.mapping or []),
        progress=not args.quiet,
    )
    print(f"converted {report.converted}, reused {report.reused}, failed {len(report.failed)} -> {out}")
    print(format_summary(load_manifest(out)))
    if report.failed:
        print("skipped files:", file=sys.stderr)
        for entry in report.failed:
            print(f"  {entry.error}", file=sys.stderr)
    if not report.usable:
        print("error: nothing converted", file=sys.stderr)
        return 1
    if args.strict and report.failed:
        return 1
    return 0


def _data_info(args: argparse.Namespace) -> int:
    from .data.cache import format_summary, load_manifest
    from .data.datamodule import DataConfig

    cache = Path(args.cache or DataConfig().cache_dir)
    try:
        manifest = load_manifest(cache)
    except FileNotFoundError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"{cache} (split {manifest.get('split', '?')})")
    print(format_summary(manifest))
    return 0


def _fit(args: argparse.Namespace) -> int:
    from .config import ConfigError, load_config

    try:
        cfg = load_config(args.config or [], args.overrides)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    from .training.run import fit

    try:
        fit(cfg)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


def _test(args: argparse.Namespace) -> int:
    from .config import ConfigError
    from .training.run import find_checkpoint, test

    try:
        ckpt = Path(args.ckpt) if args.ckpt else find_checkpoint(args.run)
        test(ckpt, cache_dir=args.cache, split=args.split, out_dir=args.out or args.run,
             methods=args.method or None, overrides=args.overrides)
    except (ConfigError, FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


def _params(args: argparse.Namespace) -> int:
    from .models import parameter_table

    print("| network (paper size) | parameters |\n|---|---:|")
    for row in parameter_table():
        print(f"| {row.name} | {row.params / 1e6:.2f} M |")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m had_lightning", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)

    data = commands.add_parser("data", help="prepare and inspect the motion cache")
    data_commands = data.add_subparsers(dest="data_command", required=True)
    prep = data_commands.add_parser("prepare", help="convert motion files into the cache")
    prep.add_argument("--source", action="append", help="folder of BVH/AMC/AMASS files (repeatable; default: bundled CMU data)")
    prep.add_argument("--out", help="cache folder (default: cache/bundled)")
    prep.add_argument("--split", help="split file (default: configs/data/splits/bundled.yaml)")
    prep.add_argument("--smplh", help="SMPL-H model .npz, needed for AMASS files")
    prep.add_argument("--fps", type=float, help="override every file's frame rate")
    prep.add_argument("--mapping", action="append", help="YAML skeleton mapping for another skeleton (repeatable)")
    prep.add_argument("--strict", action="store_true", help="exit non-zero if any file failed")
    prep.add_argument("--quiet", action="store_true", help="no progress bar")
    prep.set_defaults(func=_data_prepare)
    info = data_commands.add_parser("info", help="print the cache's summary")
    info.add_argument("--cache", help="cache folder (default: cache/bundled)")
    info.set_defaults(func=_data_info)

    fit = commands.add_parser("fit", help="train (default: the HAN-SP/HAN-AP pair on the bundled data)")
    fit.add_argument("-c", "--config", action="append", help="YAML config file (repeatable, later wins)")
    fit.add_argument("overrides", nargs="*", help="key=value overrides, e.g. train.max_epochs=5 experiment=paper")
    fit.set_defaults(func=_fit)

    test = commands.add_parser("test", help="protocol evaluation of a trained run on the test split")
    where = test.add_mutually_exclusive_group(required=True)
    where.add_argument("--run", help="run folder (uses checkpoints/best.ckpt)")
    where.add_argument("--ckpt", help="checkpoint file")
    test.add_argument("--cache", help="prepared dataset folder (default: the run's)")
    test.add_argument("--split", default="test", help="split to evaluate (default: test)")
    test.add_argument("--out", help="where metrics.json/metrics.md go (default: the run folder)")
    test.add_argument("--method", action="append", help="only these methods (default: all the run has)")
    test.add_argument("overrides", nargs="*", help="sampler.*/eval.* key=value overrides, e.g. sampler.steps=5")
    test.set_defaults(func=_test)

    params = commands.add_parser("params", help="parameter counts of every network at paper size")
    params.set_defaults(func=_params)

    for module_name in COMMAND_MODULES:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as err:
            if err.name is None or not (module_name == err.name or module_name.startswith(err.name + ".")):
                raise
            continue  # that feature is not installed in this checkout
        module.register(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    return int(args.func(args) or 0)
