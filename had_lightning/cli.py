"""``python -m had_lightning <command>``: the one entry point.

Heavy imports (Lightning, ~6 s) happen inside the commands that need them.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from pathlib import Path

from . import provenance
from .version import __version__


#: Modules that add commands: each has ``register(subparsers)`` and imports its heavy
#: dependencies inside the command's function, so ``--help`` stays fast.
COMMAND_MODULES = (
    "had_lightning.sweeps.commands",  # sweep, table, budget
    "had_lightning.sweeps.compare",  # compare (paired intervals from test folders)
    "had_lightning.evaluation.commands",  # drift (the inputs' z-scores against the training takes')
    "had_lightning.apps.blender",  # blender (open or save a BVH in Blender)
    "had_lightning.apps.commands",  # reconstruct, render, export
    "had_lightning.bench.commands",  # bench
    "had_lightning.training.commands",  # ship
)


def _data_prepare(args: argparse.Namespace) -> int:
    """``data prepare``: exit 0, 1 when nothing (or, with --strict, not everything) converted,
    2 with one ``error:`` line for an input that stops it before any conversion."""
    import math

    from .data.cache import ReaderOptions, SourceError, format_summary, load_manifest, prepare
    from .data.config import DataConfig
    from .data.motion import MocapError
    from .data.splits import SIDES, SplitSpec, load_split
    from .data.units import check_unit

    defaults = DataConfig()
    raw_sources = args.source if args.source is not None else defaults.sources
    sources = [Path(s) for s in raw_sources]
    out = Path(args.out or defaults.cache_dir)
    try:
        if any(not str(s).strip() for s in raw_sources):
            raise ValueError("--source: an empty path was given; pass --source FOLDER_OR_ZIP")
        check_unit(args.unit)
        if args.fps is not None and not (math.isfinite(args.fps) and args.fps > 0):
            raise ValueError(f"--fps: must be a positive number of frames per second, not {args.fps:g}")
        if args.workers < 1:
            raise ValueError(f"--workers: must be >= 1, not {args.workers}")
        if args.all_split and args.split:
            raise ValueError("--all-split and --split: give one of them")
        if args.all_split:
            if args.all_split not in SIDES:
                raise ValueError(f"--all-split: must be one of {', '.join(SIDES)}, not {args.all_split!r}")
            split = SplitSpec(default=args.all_split, name=f"all-{args.all_split}")
        else:
            split = load_split(args.split or defaults.split)
        options = ReaderOptions(fps=args.fps, smplh_model=args.smplh, mappings=args.mapping or [], unit=args.unit)
        report = prepare(sources, out, split, options, progress=not args.quiet, workers=args.workers)
    except (SourceError, MocapError, ValueError, OSError) as err:
        message = str(err) if not isinstance(err, OSError) or not err.filename else f"{err.filename}: {err.strerror}"
        print(f"error: {message}", file=sys.stderr)
        return 2
    print(f"converted {report.converted}, reused {report.reused}, failed {len(report.failed)} -> {out}")
    print(format_summary(load_manifest(out)))
    for note in report.notes:
        print(f"warning: {note}", file=sys.stderr)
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
    from .data.config import DataConfig

    cache = Path(args.cache or DataConfig().cache_dir)
    try:
        manifest = load_manifest(cache)
        summary = format_summary(manifest)
    except FileNotFoundError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    except (ValueError, KeyError, TypeError) as err:
        print(f"error: {cache / 'manifest.json'}: not a readable manifest ({err})" if not isinstance(err, ValueError)
              else f"error: {err}", file=sys.stderr)
        return 2
    print(f"{cache} (split {manifest.get('split', '?')})")
    print(summary)
    return 0


def _data_mapping(args: argparse.Namespace) -> int:
    """``data mapping FILE``: the skeleton mapping a file is read with, as YAML ``--mapping`` takes."""
    import yaml

    from .data.convert import ReaderOptions, read_source
    from .data.infer_mapping import INFERRED_NAME
    from .data.motion import MocapError
    from .data.mapping import BUNDLED_MAPPINGS, mapping_dict

    try:
        _, mapping = read_source(Path(args.file), ReaderOptions(mappings=args.mapping or []))
    except (MocapError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if mapping.name == INFERRED_NAME:
        origin = ("inferred from its joint names and tree (had_lightning/data/infer_mapping.py): check it; "
                  "to change it, edit a copy and pass it to data prepare --mapping")
    else:
        origin = "the bundled mapping" if mapping.name in BUNDLED_MAPPINGS else "your mapping"
    text = f"# {args.file}: {origin}\n" + yaml.safe_dump(mapping_dict(mapping), sort_keys=False)
    if args.out:
        Path(args.out).write_text(text)
    print(text, end="")
    return 0


def _threads(args: argparse.Namespace) -> str | None:
    """Apply ``--threads N``; an error line if N is not a positive count."""
    if args.threads is None:
        return None
    if args.threads < 1:
        return f"--threads {args.threads}: need a positive number of threads"
    import torch

    torch.set_num_threads(args.threads)
    return None


def _fit(args: argparse.Namespace) -> int:
    from .config import ConfigError, load_config

    try:
        cfg = load_config(args.config or [], args.overrides)
    except ConfigError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if (bad := _threads(args)) is not None:
        print(f"error: {bad}", file=sys.stderr)
        return 2
    from .training.commands import exit_code, launched_as_the_command
    from .training.run import fit

    # launch: trainer.devices=auto may train in several processes (copies of this command)
    return exit_code(lambda: fit(cfg, launch=launched_as_the_command()))


def _test(args: argparse.Namespace) -> int:
    if (bad := _threads(args)) is not None:
        print(f"error: {bad}", file=sys.stderr)
        return 2
    from .inference.checkpoints import find_checkpoint, resolve_run
    from .training.commands import exit_code
    from .training.run import test

    def run() -> None:
        ckpt = Path(args.ckpt) if args.ckpt else find_checkpoint(resolve_run(args.run))
        test(ckpt, cache_dir=args.cache, split=args.split, out_dir=args.out, methods=args.method or None,
             overrides=args.overrides, progress=not args.quiet, force=args.force)

    if (code := exit_code(run)) != 0:
        return code
    if not args.out:
        print("(not written: pass --out FOLDER to save metrics.json and metrics.md)", file=sys.stderr)
    return 0


def _spread(args: argparse.Namespace) -> int:
    """``spread``: K samples of every window of a split, their spread against their error per
    joint (``evaluation.spread``); Lightning-free. Exit 2 with one ``error:`` line for a fault."""
    if (bad := _threads(args)) is not None:
        print(f"error: {bad}", file=sys.stderr)
        return 2
    from .apps.model import load_trained
    from .config import ConfigError, with_eval_overrides
    from .evaluation.spread import sample_spread, write_spread
    from .inference import check_method, plan_record, run_cache, sample_predictor
    from .paths import portable

    try:
        model = load_trained(args.run, args.ckpt)
        model.cfg = with_eval_overrides(model.cfg, [*args.overrides, f"sampler.samples={args.samples}"])
        method = check_method(model, args.method)
        cache = run_cache(model, args.cache or model.cfg.data.cache_dir)
        sequences = cache.split_features(args.split)
        if not sequences:
            raise ValueError(f"{cache.root} has no {args.split!r} takes")
        result = sample_spread(sample_predictor(model, method), sequences, cache.offsets, args.samples,
                               window=model.cfg.data.window, batch_size=model.cfg.eval.batch_windows)
    except (ConfigError, FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    sampler = model.cfg.sampler
    header = (f"{method}: {len(sequences)} {args.split} takes of {portable(str(cache.root))}, K = {args.samples} "
              f"samples per window (R = {sampler.steps}, sampler.noise_scale={sampler.noise_scale:g}, "
              f"eval.seed={model.cfg.eval.seed})")
    print(f"{header}\n\n{result.to_markdown()}")
    if args.out:
        write_spread(Path(args.out), result, header,
                     provenance.record(checkpoint=model.loaded_from, plans={method: plan_record(model, method)}))
    return 0


def _params(args: argparse.Namespace) -> int:
    from .models import parameter_table

    print("| network (paper size) | parameters |\n|---|---:|")
    for row in parameter_table():
        print(f"| {row.name} | {row.params / 1e6:.2f} M |")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m had_lightning", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"had_lightning {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)

    data = commands.add_parser("data", help="prepare and inspect the motion cache")
    data_commands = data.add_subparsers(dest="data_command", required=True)
    prep = data_commands.add_parser("prepare", help="convert motion files into the cache")
    prep.add_argument("--source", action="append",
                      help="folder or .zip of BVH/AMC/AMASS files (repeatable; default: the mocap root, CMU + bandai2)")
    prep.add_argument("--out", help="cache folder (default: cache/cmu_bandai2)")
    prep.add_argument("--split", help="split file (default: configs/data/splits/cmu_bandai2.yaml)")
    prep.add_argument("--all-split", metavar="SIDE", help="put every take on one side (train, val or test) instead of a split file")
    prep.add_argument("--smplh", help="SMPL-H model .npz, needed for AMASS files")
    prep.add_argument("--fps", type=float, help="override every file's frame rate")
    prep.add_argument("--unit", default="auto", metavar="UNIT",
                      help="BVH length unit: auto (default: a mapping's unit, else judged from the posed body), m, cm, mm, in, cmu")
    prep.add_argument("--mapping", action="append", help="YAML skeleton mapping for another skeleton (repeatable)")
    prep.add_argument("--workers", type=int, default=1, help="conversion processes (at most 2; default 1)")
    prep.add_argument("--strict", action="store_true", help="exit non-zero if any file failed")
    prep.add_argument("--quiet", action="store_true", help="no progress bar")
    prep.set_defaults(func=_data_prepare)
    info = data_commands.add_parser("info", help="print the cache's summary")
    info.add_argument("--cache", help="cache folder (default: cache/cmu_bandai2)")
    info.set_defaults(func=_data_info)
    mapping = data_commands.add_parser(
        "mapping", help="print the skeleton mapping a motion file is read with (bundled, yours, or inferred)")
    mapping.add_argument("file", help="a BVH or ASF/AMC motion file")
    mapping.add_argument("--mapping", action="append", help="YAML skeleton mapping to try first (repeatable)")
    mapping.add_argument("--out", help="also write the mapping's YAML here")
    mapping.set_defaults(func=_data_mapping)

    fit = commands.add_parser("fit", help="train (default: the HAN-SP/HAN-AP pair on the bundled data)")
    fit.add_argument("-c", "--config", action="append", help="YAML config file (repeatable, later wins)")
    fit.add_argument("overrides", nargs="*", help="key=value overrides, e.g. train.max_epochs=5 experiment=paper")
    fit.add_argument("--threads", type=int, help="torch intra-op threads (default: torch's choice)")
    fit.set_defaults(func=_fit)

    test = commands.add_parser("test", help="protocol evaluation of a trained run on the test split")
    where = test.add_mutually_exclusive_group(required=True)
    where.add_argument("--run", help="run folder (uses checkpoints/best.ckpt)")
    where.add_argument("--ckpt", help="checkpoint file")
    test.add_argument("--cache", help="prepared dataset folder, any (default: the run's); the run's own skeleton "
                      "and normalisation are used")
    test.add_argument("--split", default="test", help="split to evaluate (default: test)")
    test.add_argument("--out", help="write metrics.json/metrics.md into this folder (default: print only; "
                      "a shipped run's tables are only replaced on purpose)")
    test.add_argument("--force", action="store_true", help="replace a table in --out that was scored on something "
                      "else (another checkpoint, cache, split, takes, methods or sampler setting)")
    test.add_argument("--quiet", action="store_true", help="no per-take progress bar")
    test.add_argument("--threads", type=int, help="torch intra-op threads (default: torch's choice)")
    test.add_argument("--method", action="append", help="only these methods (default: all the run has)")
    test.add_argument("overrides", nargs="*", help="sampler.*/eval.* key=value overrides, e.g. sampler.steps=5")
    test.set_defaults(func=_test)

    spread = commands.add_parser("spread", help="K samples per window: each joint's spread over them against "
                                 "the error of their mean and of one sample (issue 22's diagnosis)")
    where = spread.add_mutually_exclusive_group(required=True)
    where.add_argument("--run", help="run folder (uses checkpoints/best.ckpt)")
    where.add_argument("--ckpt", help="checkpoint file")
    spread.add_argument("--cache", help="prepared dataset folder (default: the run's)")
    spread.add_argument("--split", default="test", help="split to measure (default: test)")
    spread.add_argument("--samples", type=int, default=8, help="K samples per window (default 8; at least 2)")
    spread.add_argument("--method", help="diffusion method (default: the run's first, e.g. had)")
    spread.add_argument("--out", help="write spread.json and spread.md into this folder (default: print only)")
    spread.add_argument("--threads", type=int, help="torch intra-op threads (default: torch's choice)")
    spread.add_argument("overrides", nargs="*", help="sampler.*/eval.* key=value overrides, e.g. sampler.noise_scale=0.5")
    spread.set_defaults(func=_spread)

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


#: The extra (pyproject.toml [project.optional-dependencies]) that installs each optional
#: package: a command that needs one it lacks says which to install.
EXTRA_OF = {"lightning": "train", "torchmetrics": "train", "matplotlib": "render", "imageio_ffmpeg": "render",
            "optuna": "sweeps", "pandas": "sweeps", "sqlalchemy": "sweeps", "onnx": "export",
            "onnxruntime": "export", "onnxscript": "export", "wandb": "wandb", "tensorboard": "tensorboard"}


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else list(argv)
    provenance.set_command(argv)  # what results files record as their command
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ModuleNotFoundError as err:
        extra = EXTRA_OF.get((err.name or "").split(".")[0])
        if extra is None:
            raise
        print(f"error: `{argv[0] if argv else ''}` needs the {extra!r} extra: pip install 'had_lightning[{extra}]' "
              f"(no module named {err.name!r})", file=sys.stderr)
        return 2
