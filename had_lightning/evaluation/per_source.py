"""A table per source beside the pooled one, and the per-take record paired claims need.

The protocol's number is the plain mean over takes (``loop.EvalResult.mean``). When the
takes come from several sources (CMU, bandai2, your studio) that pooled mean is weighted
by how many takes each source has, so one source can carry a claim unseen: ``test`` and
``ship --test`` print the same table per source under the pooled one
(:func:`source_tables`), write ``metrics_by_source.json`` ({source: {method: {metric}}})
and ``per_take.json`` (:func:`per_take_record`), which ``compare`` reads (:func:`read_side`) to
give a paired interval for "A beats B" (``paired``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .loop import EvalResult, render_table
from .paired import by_source

#: per_take.json's format version (a reader refuses another).
PER_TAKE_VERSION = 1


def split_by_source(result: EvalResult, sources: Mapping[str, str] | None = None) -> dict[str, EvalResult]:
    """{source: ``result`` restricted to that source's takes} (each its own plain mean)."""
    groups = by_source(list(result.per_sequence), sources)
    return {src: EvalResult.from_per_sequence(result.method, {t: result.per_sequence[t] for t in takes})
            for src, takes in groups.items()}


def by_source_metrics(results: Sequence[EvalResult], sources: Mapping[str, str] | None = None
                      ) -> dict[str, dict[str, dict[str, float]]]:
    """{source: {method: {metric: mean over that source's takes}}}."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for result in results:
        for src, part in split_by_source(result, sources).items():
            out.setdefault(src, {})[result.method] = part.mean
    return out


def source_tables(results: Sequence[EvalResult], ground_truth: EvalResult,
                  sources: Mapping[str, str] | None = None, digits: int = 2) -> str:
    """Markdown: a ``### <source> (n takes)`` table per source, "" when all takes share one."""
    gt_parts = split_by_source(ground_truth, sources)
    if len(gt_parts) < 2:
        return ""
    parts = [split_by_source(r, sources) for r in results]
    blocks = []
    for src, gt in gt_parts.items():
        table = render_table([p[src] for p in parts], gt, digits)
        blocks.append(f"### {src} ({gt.num_sequences} takes)\n\n{table}")
    return "\n\n".join(blocks)


def per_take_record(results: Sequence[EvalResult], sources: Mapping[str, str] | None = None) -> dict:
    """What ``per_take.json`` holds: every method's metrics per take and each take's source."""
    takes = sorted({t for r in results for t in r.per_sequence})
    groups = by_source(takes, sources)
    return {
        "version": PER_TAKE_VERSION,
        "sources": {t: src for src, members in groups.items() for t in members},
        "methods": {r.method: {t: dict(v) for t, v in sorted(r.per_sequence.items())} for r in results},
    }


def read_per_take(record: Mapping) -> tuple[dict[str, dict[str, dict[str, float]]], dict[str, str]]:
    """per_take.json's content -> ({method: {take: {metric: value}}}, {take: source})."""
    if record.get("version") != PER_TAKE_VERSION:
        raise ValueError(f"per_take.json version {record.get('version')!r}, this code reads {PER_TAKE_VERSION}")
    return record["methods"], record["sources"]


def load_per_take(folder: str | Path, method: str) -> dict[str, dict[str, float]] | None:
    """``method``'s {take: {metric: value}} from a ``test --out`` folder's per_take.json (None:
    no such file, or no such method in it)."""
    path = Path(folder) / "per_take.json"
    if not path.is_file():
        return None
    return read_per_take(json.loads(path.read_text()))[0].get(method)


@dataclass
class Side:
    """One method's seeds: each a {take: {metric: value}}, and the takes' sources."""

    label: str
    seeds: list[dict[str, dict[str, float]]]
    sources: dict[str, str]


def read_side(specs: list[str]) -> Side:
    """``FOLDER[:METHOD]`` items (a method's seeds) -> their per-take values."""
    seeds, sources, labels = [], {}, []
    for spec in specs:
        folder, _, method = spec.partition(":") if not Path(spec).exists() else (spec, "", "")
        path = Path(folder) / "per_take.json"
        if not path.is_file():
            raise FileNotFoundError(f"{path}: no per_take.json (make one with `test --run RUN --out {folder}`)")
        methods, take_sources = read_per_take(json.loads(path.read_text()))
        method = method or next(iter(methods))
        if method not in methods:
            raise ValueError(f"{path} has no method {method!r} (it has: {', '.join(methods)})")
        seeds.append(methods[method])
        sources |= take_sources
        labels.append(f"{folder}:{method}")
    return Side(labels[0] if len(labels) == 1 else f"{labels[0]} (+{len(labels) - 1} seeds)", seeds, sources)


def write_source_records(out: Path, results: Sequence[EvalResult], sources: Mapping[str, str] | None = None) -> None:
    """``out/metrics_by_source.json`` and ``out/per_take.json`` of ``results`` (strict JSON)."""
    (out / "metrics_by_source.json").write_text(json.dumps(by_source_metrics(results, sources), indent=1,
                                                           allow_nan=False))
    (out / "per_take.json").write_text(json.dumps(per_take_record(results, sources), allow_nan=False))
