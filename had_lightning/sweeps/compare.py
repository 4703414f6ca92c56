"""``compare``: does A beat B on the same takes? A paired 95 % interval per metric and source.

    python -m had_lightning compare runs/had/test runs/had_s1/test --against runs/agrol/test

Each folder is a ``test --out`` folder (its ``per_take.json``); several folders on one side
are that method's seeds. ``FOLDER:METHOD`` picks a row of a run that has several (``had``,
``han_sp``, ``mean pose``, ...); without it, the run's first row. The interval and the
verdict are ``evaluation.paired``'s: ``holds`` (A lower, interval below 0), ``reversed``,
``unresolved``. Rows: every source alone and all takes pooled.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .. import provenance
from ..evaluation.motion_type import by_motion
from ..evaluation.paired import DEFAULT_REPLICATES, PairedResult, by_source, common_takes, compare
from ..evaluation.per_source import Side, read_side
from ..metrics.arm_chain import ARM_CHAIN_INFO
from ..metrics.functional import METRIC_INFO

#: What --metric takes: the protocol's metrics and the arm-chain diagnostics.
KNOWN = METRIC_INFO | ARM_CHAIN_INFO

DEFAULT_METRICS = ("mpjpe", "hand_pe", "jitter")
POOLED = "all"


def comparisons(a: Side, b: Side, metrics: tuple[str, ...] = DEFAULT_METRICS,
                replicates: int = DEFAULT_REPLICATES, by: str = "source"
                ) -> list[tuple[str, str, float, float, PairedResult]]:
    """(metric, group, A mean, B mean, paired result) for each group alone and pooled; a group
    is a source (``by="source"``) or a motion type (``"motion"``, ``evaluation.motion_type``)."""
    takes = common_takes([*a.seeds, *b.seeds])
    if not takes:
        raise ValueError("the two sides share no scored take")
    groups = (by_motion if by == "motion" else by_source)(takes, a.sources | b.sources)
    groups = {**groups, POOLED: takes} if len(groups) > 1 else groups
    rows = []
    for metric in metrics:
        for source, members in groups.items():
            if len(members) < 2:
                continue
            result = compare(a.seeds, b.seeds, metric, members, replicates=replicates)
            mean = lambda side: sum(run[t][metric] for run in side.seeds for t in members) / (  # noqa: E731
                len(side.seeds) * len(members))
            rows.append((metric, source, mean(a), mean(b), result))
    return rows


def render(a: Side, b: Side, rows, by: str = "source") -> str:
    lines = [f"A = {a.label}\nB = {b.label}\n",
             f"| metric | {by} | takes | A | B | A - B [95 % CI] | A lower? |",
             "|---|---|---:|---:|---:|---|---|"]
    for metric, source, ma, mb, r in rows:
        info = KNOWN[metric]
        lines.append(f"| {info.name} ({info.unit}) | {source} | {r.takes} | {ma:.2f} | {mb:.2f} | "
                     f"{r.difference:+.2f} [{r.low:+.2f}, {r.high:+.2f}] | {r.verdict.value} |")
    return "\n".join(lines)


def _compare(args: argparse.Namespace) -> int:
    try:
        a, b = read_side(args.a), read_side(args.against)
        unknown = [m for m in args.metric if m not in KNOWN]
        if unknown:
            raise ValueError(f"--metric: no metric {unknown[0]!r} (known: {', '.join(KNOWN)})")
        rows = comparisons(a, b, tuple(args.metric), args.replicates, args.by)
    except (OSError, ValueError, KeyError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(render(a, b, rows, args.by))
    if args.out:
        record = [{"metric": m, "source": s, "a": ma, "b": mb, **r.as_dict()} for m, s, ma, mb, r in rows]
        made = provenance.record(a_folders=list(args.a), b_folders=list(args.against), replicates=args.replicates,
                                 by=args.by)
        Path(args.out).write_text(json.dumps({"a": a.label, "b": b.label, "rows": record, "record": made}, indent=1))
    return 0


def register(commands: argparse._SubParsersAction) -> None:
    cmp = commands.add_parser("compare", help="paired 95 %% interval of A - B per metric and source, "
                                              "from test --out folders (per_take.json)")
    cmp.add_argument("a", nargs="+", help="A's test folders (FOLDER[:METHOD]); several = A's seeds")
    cmp.add_argument("--against", nargs="+", required=True, help="B's test folders (FOLDER[:METHOD])")
    cmp.add_argument("--metric", nargs="+", default=list(DEFAULT_METRICS), help="metric keys (default: %(default)s)")
    cmp.add_argument("--replicates", type=int, default=DEFAULT_REPLICATES, help="bootstrap replicates")
    cmp.add_argument("--by", choices=("source", "motion"), default="source",
                     help="a row per source (default) or per motion type (a bandai2 clip's content, "
                          "another take's folder)")
    cmp.add_argument("--out", help="also write the rows as JSON here")
    cmp.set_defaults(func=_compare)
