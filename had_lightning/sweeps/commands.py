"""``sweep``, ``table`` and ``budget``: the CLI commands of the sweeps (heavy imports inside each)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _sweep(args: argparse.Namespace) -> int:
    from .spec import SpecError, load_spec

    try:
        spec = load_spec(args.file).narrowed(args.only)
    except SpecError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    from .launch import (DEFAULT_HEARTBEAT, SWEEP_RUNS, has_heartbeat, launch, open_storage, open_study, quiet_optuna,
                         work)
    from .report import write_figures

    quiet_optuna()
    heartbeat = args.heartbeat or DEFAULT_HEARTBEAT
    try:
        if args.worker:  # one of --workers K's processes: launch() made the study and passes every option
            storage = open_storage(args.storage, heartbeat)
            study = open_study(spec, storage, args.study_name, create=False)
            work(spec, study, Path(args.root), args.overrides, args.n_trials, heartbeat=has_heartbeat(storage),
                 keep_root=args.keep)
            return 0
        study, state = launch(spec, args.storage, args.workers, args.n_trials, args.overrides, args.study_name,
                              heartbeat, args.root, fail_running_first=args.fail_running,
                              retry_failed_first=args.retry_failed, keep_root=args.keep)
    except (FileNotFoundError, ValueError) as err:  # ConfigError, SpecError and StorageError are ValueErrors
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(summary(study))
    # Optuna's own figures of the study (a grid's too: its history, importances, parallel coordinates)
    figures = write_figures(study, Path(args.root or SWEEP_RUNS / study.study_name) / "plots")
    if figures:
        print("figures: " + ", ".join(str(p) for p in figures))
    failed = [t.number for t in study.trials if t.state.name == "FAIL"
              and t.number not in {n for u in study.trials for n in u.system_attrs.get("retry_history", [])}]
    if state.left:
        print(f"{state.left} trial(s) not finished ({state.running} running elsewhere)", file=sys.stderr)
        return 1
    if failed:
        print(f"trial(s) {failed} failed (their error is in the log above)", file=sys.stderr)
        return 1
    return 0


def summary(study) -> str:
    lines = [f"study {study.study_name}: {len(study.trials)} trials", "| # | state | row | value | retry of |",
             "|---:|---|---|---:|---:|"]
    for t in study.trials:
        value = f"{t.value:.4g}" if t.value is not None else "–"
        retry = t.system_attrs.get("failed_trial", "")
        lines.append(f"| {t.number} | {t.state.name} | {t.user_attrs.get('row', '')} | {value} | {retry} |")
    return "\n".join(lines)


def _table(args: argparse.Namespace) -> int:
    from .claims import claims_markdown
    from .kept import KEPT_ROOT, keep
    from .tables import BUILDERS, build, table_records

    if args.keep and args.name == "table1":
        print("error: --keep keeps sweep trials (tables 2-5); Table 1's runs are test --out folders",
              file=sys.stderr)
        return 2
    source = args.runs or args.study
    try:
        if args.keep:  # --keep: the records the table is built from are the ones kept, read once
            records = table_records(args.name, source, args.study_name)
            table = BUILDERS[args.name](records, args.split)
        else:
            table = build(args.name, source, split=args.split, study_name=args.study_name)
    except (FileNotFoundError, ValueError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(table.to_markdown())
    claims = claims_markdown(table)
    if claims:
        print("\n" + claims)
    if args.out:
        md, csv = table.write(args.out)
        print(f"-> {md}, {csv}")
    if args.keep:
        try:
            kept = keep(records)
        except FileNotFoundError as err:
            print(f"error: {err}", file=sys.stderr)
            return 2
        print(f"kept {len(kept)} trial(s) under {KEPT_ROOT}")
    return 0


def _budget(args: argparse.Namespace) -> int:
    from . import budget

    try:
        records = budget.collect(args.runs)
    except (FileNotFoundError, ValueError, KeyError, TypeError) as err:  # KeyError: config.yaml without method
        print(f"error: {err}", file=sys.stderr)
        return 2
    if not records:
        print(f"error: no scored step in {len(args.runs)} run folder(s): each needs budgets.jsonl and "
              "step_NNNNNN/metrics.json (test --ckpt .../step_NNNNNN.ckpt --out RUN/step_NNNNNN)", file=sys.stderr)
        return 2
    written = budget.write(records, args.out, args.figure)  # [csv, md, figure]
    print(written[1].read_text(), end="")
    print("-> " + ", ".join(str(p) for p in written))
    return 0


def _overrides_anywhere(parser: argparse.ArgumentParser) -> None:
    """Let key=value overrides also follow the options (``sweep FILE --storage URL a=b``):
    argparse alone takes positionals in one run, so items after an option would be unknown."""

    def parse_known_args(args=None, namespace=None):
        namespace, rest = argparse.ArgumentParser.parse_known_args(parser, args, namespace)
        extra = [a for a in rest if "=" in a and not a.startswith("-")]
        namespace.overrides = list(namespace.overrides or []) + extra
        return namespace, [a for a in rest if a not in extra]

    parser.parse_known_args = parse_known_args


def register(commands) -> None:
    from .kept import KEPT_ROOT  # light: paths only

    sweep = commands.add_parser("sweep", help="run an Optuna sweep (sweeps/NAME.yaml) over fit/test")
    sweep.add_argument("file", help="sweep file, or the NAME of sweeps/NAME.yaml")
    sweep.add_argument("--storage", help="sqlite:///F.db, journal:F.log or postgresql+psycopg2://USER@HOST:PORT/DB "
                                         "(default: sqlite:///runs/sweeps/NAME.db)")
    sweep.add_argument("--n-trials", type=int, help="trials the study needs in all (default: the grid, or n_trials)")
    sweep.add_argument("--workers", type=int, default=1, help="processes on this machine working on the study")
    sweep.add_argument("--study-name", help="default: the sweep's name")
    sweep.add_argument("--root", help="folder of the trials' run folders (default: runs/sweeps/STUDY)")
    sweep.add_argument("--heartbeat", type=int, help="seconds between a trial's heartbeats; stale after two "
                                                     "(RDB storages; default 30)")
    sweep.add_argument("--fail-running", action="store_true",
                       help="first fail and retry every RUNNING trial (journal storage, all workers dead)")
    sweep.add_argument("--retry-failed", action="store_true",
                       help="first queue again every FAIL trial (one whose run raised) that has no retry yet")
    sweep.add_argument("--only", action="append", default=[], metavar="AXIS=CHOICE[,...]",
                       help="run part of a grid sweep (repeatable), e.g. --only fold=locomotion --only seed=0; "
                            "its study is NAME.only-...")
    sweep.add_argument("--keep", nargs="?", const=str(KEPT_ROOT), metavar="DIR",
                       help="copy each finished trial's light files (record, metrics, per-take values; no "
                            "checkpoint) to DIR (default results/sweeps/, committed), where `table` finds them "
                            "when runs/ is gone")
    sweep.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    sweep.add_argument("overrides", nargs="*", help="extra key=value overrides for every trial")
    sweep.set_defaults(func=_sweep)
    _overrides_anywhere(sweep)

    table = commands.add_parser("table", help="a paper table (table1..table5) from a study or run folders")
    table.add_argument("name", choices=["table1", "table2", "table3", "table4", "table5"])
    where = table.add_mutually_exclusive_group()
    where.add_argument("--study", help="storage URL of the study (default: the trial folders of runs/sweeps/<sweep>*, "
                       "then the kept ones of results/sweeps/<sweep>*)")
    where.add_argument("--runs", nargs="+", help="run folders: metrics.json (table1) or trial folders (table2-5)")
    table.add_argument("--study-name", help="the study, when the storage holds several")
    table.add_argument("--split", default="test", help="which split's numbers (default: test)")
    table.add_argument("--out", help="write OUT.md and OUT.csv")
    table.add_argument("--keep", action="store_true",
                       help="copy the light files of the table's trials (records, metrics, per-take values) to "
                            "results/sweeps/, where a later checkout's `table` finds them (runs/ is not committed)")
    table.set_defaults(func=_table)

    curve = commands.add_parser("budget", help="the budget curve: test metrics against training steps and minutes")
    curve.add_argument("--runs", nargs="+", required=True,
                       help="budget run folders (runs/budget/*/), each RUN or RUN=SCORES (its step_NNNNNN/ tables elsewhere)")
    curve.add_argument("--out", required=True,
                       help="write OUT/budget.csv (every record) and OUT/budget.md (the tables)")
    curve.add_argument("--figure", help="the figure's PNG (default: OUT/budget_curve.png)")
    curve.set_defaults(func=_budget)
