"""``drift``: the z-scores of a split's trackers and poses against the training takes'.

    python -m had_lightning drift --cache cache/bandai2_to_cmu --out results/diagnosis/drift/bandai2_to_cmu \
        --scores runs/.../had-seed0/test:had,runs/.../had-seed1/test:had --scores runs/.../agrol-seed0/test:agrol

The reference is ``--reference``'s training split (default: ``--cache``'s), the measured takes
``--cache``'s ``--split`` (repeatable: ``--split val --split test`` gives a row per split and
source) and, as the yardstick row, the reference's training takes
themselves. Each ``--scores`` (one method: its ``test --out`` folders, ``FOLDER[:METHOD]``,
comma-separated seeds averaged per take) sets each take's drift beside that method's error
(``evaluation.drift``).
Lightning-free; exit 2 with one ``error:`` line for a fault.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .. import provenance

#: The per-take drifts set beside the error: all the input, each input group, all the target.
CORRELATED = ("input", "horizontal_position", "height", "velocity", "orientation", "target",
              "lower_rotations", "upper_rotations")

#: How many joints the markdown names per source (drift.json has all 22).
TOP_JOINTS = 5


def _markdown(result, header: str, correlations: dict) -> str:
    from .drift import INPUT_GROUPS, OUTSIDE_Z, TARGET_GROUPS

    lines = [header, ""]
    for title, table, groups in (("Input (54-d sparse row)", result.input, INPUT_GROUPS),
                                 ("Target (132-d 6D rotations)", result.target, TARGET_GROUPS)):
        lines += [f"### {title}: mean |z| / share |z| > {OUTSIDE_Z:g} (%) / offset of the mean", "",
                  "| source (frames) | " + " | ".join(groups) + " |", "|---|" + "---:|" * len(groups)]
        for src, row in table.items():
            cells = [f"{row[g].mean_abs_z:.2f} / {100 * row[g].outside:.1f} / {row[g].offset:.2f}" for g in groups]
            lines.append(f"| {src} ({result.frames[src]}) | " + " | ".join(cells) + " |")
        lines.append("")
    lines += [f"### The joints whose rotations moved most (offset of the mean, share |z| > {OUTSIDE_Z:g})", ""]
    for src, joints in result.joints.items():
        top = sorted(joints.items(), key=lambda item: -item[1].offset)[:TOP_JOINTS]
        lines.append(f"- {src}: " + ", ".join(f"{name} {d.offset:.2f} ({100 * d.outside:.0f} %)" for name, d in top))
    lines.append("")
    lines += ["### The hands on the forearm: mean bend / the bend every frame shares (degrees, left | right)", "",
              "| source | left hand | right hand |", "|---|---:|---:|"]
    for src, hands in result.wrists.items():
        cells = [f"{h['mean_deg']:.1f} / {h['shared_deg']:.1f}" for h in hands.values()]
        lines.append(f"| {src} | " + " | ".join(cells) + " |")
    lines.append("")
    for label, by_source in correlations.items():
        lines += [f"### Per-take mean |z| against {label}: Pearson r [95 % CI over takes]", "",
                  "| drift | " + " | ".join(f"{s} ({c.takes})" for s, c in by_source[CORRELATED[0]].items()) + " |",
                  "|---|" + "---:|" * len(by_source[CORRELATED[0]])]
        for group, row in by_source.items():
            lines.append(f"| {group} | " + " | ".join(f"{c.r:+.2f} [{c.low:+.2f}, {c.high:+.2f}]"
                                                       for c in row.values()) + " |")
        lines.append("")
    return "\n".join(lines)


def _mean_per_take(specs: list[str], metric: str) -> tuple[str, dict[str, float]]:
    """``FOLDER[:METHOD]`` folders (seeds) -> (label, {take: the metric's mean over them})."""
    from .per_source import read_side

    side = read_side(specs)
    takes = set.intersection(*(set(seed) for seed in side.seeds))
    if not takes:
        raise ValueError(f"{side.label}: its folders share no take")
    return side.label, {t: sum(seed[t][metric] for seed in side.seeds) / len(side.seeds) for t in takes}


def _drift(args: argparse.Namespace) -> int:
    from ..data.dataset import MotionCache
    from ..data.features import shifted
    from ..paths import portable
    from .drift import Reference, error_correlation, measure_drift
    from .paired import by_source

    try:
        reference_cache = MotionCache(args.reference or args.cache)
        training = reference_cache.split_features("train")
        reference = Reference.of(training)
        cache = MotionCache(args.cache, offsets=reference_cache.offsets, normalizer=reference_cache.normalizer)
        sequences, sources = [], {}
        for split in args.split or ["test"]:
            takes = cache.split_features(split)
            if not takes:
                raise ValueError(f"{cache.root} has no {split!r} takes")
            sequences += takes
            sources |= {s.name: f"{split}: {src}" for s, src in zip(takes, cache.split_sources(split))}
        if args.shift_m:
            sequences = [shifted(s, args.shift_m) for s in sequences]
        measured = set(sources)
        yardstick = {s.name: f"train: {src}" for s, src in zip(training, reference_cache.split_sources("train"))
                     if s.name not in measured}
        training_rows = [s for s in training if s.name in yardstick]
        result = measure_drift(reference, [*training_rows, *sequences], reference_cache.offsets, sources | yardstick)
        correlations = {}
        for spec in args.scores or []:
            label, errors = _mean_per_take(spec.split(","), args.metric)
            groups = by_source(sorted(set(errors) & set(sources)), sources)
            correlations[f"{args.metric} of {label}"] = {
                group: {src: error_correlation({t: result.per_take[t][group] for t in takes}, errors)
                        for src, takes in groups.items() if len(takes) >= 3}
                for group in CORRELATED}
    except (FileNotFoundError, ValueError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    shift = f", moved {args.shift_m:g} m along both horizontal axes" if args.shift_m else ""
    header = (f"{len(sequences)} {' + '.join(args.split or ['test'])} takes of {portable(str(cache.root))}{shift}, against the "
              f"{len(training)} training takes of {portable(str(reference_cache.root))}")
    text = _markdown(result, header, correlations)
    print(text)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "drift.md").write_text(text + "\n")
        record = result.as_dict() | {"provenance": provenance.record(), "shift_m": args.shift_m,
                                     # the measured takes' rows (the yardstick's thousands stay out)
                                     "per_take": {t: row for t, row in result.per_take.items() if t in sources},
                                     "sources": sources,
                                     "correlations": {label: {g: {s: vars(c) for s, c in row.items()}
                                                              for g, row in by_group.items()}
                                                      for label, by_group in correlations.items()}}
        (out / "drift.json").write_text(json.dumps(record, indent=1, allow_nan=False))
    return 0


def register(commands: argparse._SubParsersAction) -> None:
    drift = commands.add_parser("drift", help="z-scores of a split's trackers and poses against the training "
                                              "takes', per source (issue 22's input drift)")
    drift.add_argument("--cache", required=True, help="prepared dataset folder whose --split is measured")
    drift.add_argument("--reference", help="prepared folder whose training takes are the reference (default: --cache)")
    drift.add_argument("--split", action="append", help="split to measure (repeat for several; default: test)")
    drift.add_argument("--shift-m", type=float, default=0.0,
                       help="move every measured take this far along both horizontal axes (as eval.shift_m)")
    drift.add_argument("--scores", action="append", metavar="FOLDER[:METHOD][,FOLDER[:METHOD]...]",
                       help="one method's test --out folders (comma-separated seeds) whose per-take errors are "
                            "set beside the drift (repeat for several methods)")
    drift.add_argument("--metric", default="mpjpe", help="the error of --scores (default: mpjpe)")
    drift.add_argument("--out", help="write drift.md and drift.json into this folder")
    drift.set_defaults(func=_drift)
