"""The budget curve (issue 13 §3): test metrics against the training budget, per method.

A budget run folder (``fit train.keep_every_n_steps=N``, then ``test --out`` per kept step)
holds ``config.yaml`` (``method``, ``train.seed``), ``budgets.jsonl`` (``{"step", "train_s"}``)
and ``step_NNNNNN/metrics.json``; a step not scored yet is skipped. The scored tables may
live elsewhere (``RUN=SCORES``: ``SCORES/step_NNNNNN/``, e.g. a run outside the checkout
scored into ``results/``). :func:`collect` turns the folders into records (one per run and
step; with ``test``'s ``metrics_by_source.json`` also each source's MPJPE), :func:`summarize`
into the tables (mean ± sample std over seeds, HAD/AGRoL ratios against the paper's targets),
:func:`paired_at_steps` into HAD − each baseline per step, paired over the same takes and the
seeds (``per_take.json``), :func:`png` into the figure. The records' CSV (:func:`write`,
:func:`records_from_csv`) is what the notebook reads.

Units: MPJPE cm, jitter and excess jitter (jitter - GT's jitter) 10² m/s³, train_s seconds.
Imports no Lightning, except :func:`collect` (the run folders' budget log).
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

from . import paper
from ..evaluation.paired import PairedResult
from ..roots import REPO_ROOT
from .tables import Stat

#: Where ``budget --out results/budget`` writes the committed records the notebook shows.
RESULTS_CSV = REPO_ROOT / "results" / "budget" / "budget.csv"
HAD, AGROL, AVATARPOSER = "had", "agrol", "avatarposer"  # the config's Method values
#: Issue 13 §3's targets for HAD against AGRoL at equal steps, as ratios of seed means (HAD / AGRoL).
MPJPE_RATIO_TARGET = 0.80
EXCESS_JITTER_RATIO_TARGET = 0.20
ID_FIELDS = ("method", "seed", "run", "step", "train_s")
#: The record's string fields besides ``method`` and ``run``: the scored table's folder.
TABLE_FIELD = "table"
#: 1.0 for a record of a fit that ended in a cooldown (an annealed point), 0.0 for a constant-lr one.
COOLED = "cooled"
#: A record's MPJPE on one source: ``mpjpe@cmu``, ``mpjpe@bandai2`` (cm).
SOURCE_MPJPE = "mpjpe@"
#: The baselines HAD is paired against at each step (the config's Method values).
BASELINES = (AGROL, "agrol_mlp", AVATARPOSER)
#: The per-(method, step) quantities of the table: key -> (name, unit).
QUANTITIES = {"train_min": ("Train time", "min"), "mpjpe": paper.METRICS["mpjpe"],
              "excess_jitter": ("Excess jitter", "10² m/s³"), "jitter": paper.METRICS["jitter"]}


# ---- records ---------------------------------------------------------------------------
def run_and_scores(item: str | Path) -> tuple[Path, Path]:
    """``RUN`` or ``RUN=SCORES`` -> (the run folder, the folder holding its ``step_NNNNNN/`` tables)."""
    run, _, scores = str(item).partition("=")
    return Path(run), Path(scores or run)


def collect(run_dirs: Iterable[str | Path]) -> list[dict]:
    """One record per (run, scored step): ID_FIELDS, the method's metrics, ``gt_jitter``,
    ``excess_jitter``, ``mpjpe@SOURCE`` per source (when the table has several) and ``table``
    (the scored folder). ``run_dirs``: ``RUN`` or ``RUN=SCORES`` items (:func:`run_and_scores`)."""
    import yaml

    from ..training.budget import budget_checkpoint_name, read_budgets  # imports Lightning

    records = []
    for run, scores in map(run_and_scores, run_dirs):
        if not (run / "config.yaml").is_file():
            raise FileNotFoundError(f"{run}: no config.yaml (not a run folder)")
        cfg = yaml.safe_load((run / "config.yaml").read_text())
        method, seed = str(cfg["method"]), int(cfg["train"]["seed"])
        cooled = int(cfg["train"].get("optim", {}).get("cooldown_steps") or 0) > 0
        budgets = read_budgets(run)
        if cooled and not budgets:  # a cooldown made before fits logged their last step: no train time
            budgets = [{"step": int(cfg["train"]["max_steps"]), "train_s": None}]
        for budget in budgets:
            folder = scores / Path(budget_checkpoint_name(budget["step"])).stem
            if cooled and not folder.is_dir() and (scores / "metrics.json").is_file():
                folder = scores  # a cooldown's one table, scored straight into SCORES
            path = folder / "metrics.json"
            if not path.is_file():
                continue  # not scored yet (a run in progress)
            try:
                table = json.loads(path.read_text())
                row = table.get(method) or next(iter(table.values()))  # the method's own row is the first
                gt_jitter = float(table["GT"]["jitter"]) if "GT" in table else float(row["gt_jitter"])
                metrics = {k: float(v) for k, v in row.items()}
            except (ValueError, KeyError, TypeError, AttributeError, StopIteration) as err:
                raise ValueError(f"{path}: not the metrics.json of test --out ({err!r})") from None
            train_s = None if budget["train_s"] is None else float(budget["train_s"])
            records.append({"method": method, "seed": seed, "run": run.name, "step": int(budget["step"]),
                            "train_s": train_s, **metrics, **_source_mpjpe(folder, method), COOLED: float(cooled),
                            "gt_jitter": gt_jitter, "excess_jitter": metrics["jitter"] - gt_jitter,
                            TABLE_FIELD: str(folder)})
    return sorted(records, key=lambda r: (r["method"], r["step"], r["seed"]))


def _source_mpjpe(folder: Path, method: str) -> dict[str, float]:
    """{``mpjpe@SOURCE``: cm} from ``test``'s metrics_by_source.json (none for a one-source table)."""
    path = folder / "metrics_by_source.json"
    if not path.is_file():
        return {}
    by_source = json.loads(path.read_text())
    return {f"{SOURCE_MPJPE}{source}": float(rows[method]["mpjpe"])
            for source, rows in sorted(by_source.items()) if method in rows} if len(by_source) > 1 else {}


def sources(records: list[dict]) -> list[str]:
    """The sources the records have an MPJPE of, in name order."""
    return sorted({k[len(SOURCE_MPJPE):] for r in records for k in r if k.startswith(SOURCE_MPJPE)})


def _fields(records: list[dict]) -> list[str]:
    metrics = [k for k in paper.METRICS if any(k in r for r in records)]
    extra = sorted({k for r in records for k in r} - {*ID_FIELDS, *metrics, "gt_jitter", "excess_jitter", TABLE_FIELD})
    return [*ID_FIELDS, *metrics, *extra, "gt_jitter", "excess_jitter", TABLE_FIELD]


def records_csv(records: list[dict]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, _fields(records), restval="", lineterminator="\n")
    writer.writeheader()
    writer.writerows({k: (f"{v:.6g}" if isinstance(v, float) else "" if v is None else v) for k, v in r.items()}
                     for r in records)
    return buf.getvalue()


def records_from_csv(path: str | Path) -> list[dict]:
    """The records :func:`records_csv` wrote (numbers as floats, seed and step as ints)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no budget records at {path} (python -m had_lightning budget --out {path.parent})")
    out = []
    strings = ("method", "run", TABLE_FIELD)
    for item in csv.DictReader(io.StringIO(path.read_text())):
        record = {k: float(v) for k, v in item.items() if v != "" and k not in strings}
        out.append(record | {k: item[k] for k in strings if item.get(k)} |
                   {"seed": int(record["seed"]), "step": int(record["step"])})
    return out


# ---- tables ----------------------------------------------------------------------------
@dataclass
class BudgetRow:
    """One method at one step budget: each QUANTITIES key's Stat over the seeds."""

    method: str
    step: int
    stats: dict[str, Stat | None]
    cooled: bool = False  # the seeds' fits ended in a cooldown (annealed), not at a constant lr

    @property
    def label(self) -> str:
        return f"{self.step} (cooled)" if self.cooled else str(self.step)

    @property
    def n(self) -> int:
        return max((s.n for s in self.stats.values() if s is not None), default=0)


def _ratio(a: Stat | None, b: Stat | None) -> float | None:
    return a.mean / b.mean if a is not None and b is not None and b.mean > 0 else None


@dataclass
class StepComparison:
    """HAD against AGRoL and AvatarPoser at one step: ratios of seed means (None: a row is missing)."""

    step: int
    mpjpe_ratio: float | None  # HAD / AGRoL
    excess_jitter_ratio: float | None  # HAD / AGRoL (None also when AGRoL's excess is <= 0)
    mpjpe_vs_avatarposer: float | None  # HAD / AvatarPoser
    seeds: str  # "HAD/AGRoL/AvatarPoser" seed counts

    @property
    def mpjpe_target_met(self) -> bool | None:
        return None if self.mpjpe_ratio is None else self.mpjpe_ratio <= MPJPE_RATIO_TARGET

    @property
    def excess_jitter_target_met(self) -> bool | None:
        return None if self.excess_jitter_ratio is None else self.excess_jitter_ratio <= EXCESS_JITTER_RATIO_TARGET


@dataclass
class BudgetTable:
    rows: list[BudgetRow]
    comparisons: list[StepComparison]
    sources: list[str] = field(default_factory=list)  # the per-source MPJPE columns

    @property
    def columns(self) -> dict[str, tuple[str, str]]:
        """Each row's stats key -> (name, unit): QUANTITIES, then MPJPE per source."""
        name, unit = paper.METRICS["mpjpe"]
        return {**QUANTITIES, **{f"{SOURCE_MPJPE}{s}": (f"{name} {s}", unit) for s in self.sources}}

    def row(self, method: str, step: int) -> BudgetRow | None:
        return next((r for r in self.rows if (r.method, r.step) == (method, step)), None)

    def at_minutes(self, method: str, minutes: float, key: str = "mpjpe") -> float | None:
        """``method``'s seed-mean ``key`` after ``minutes`` of training, interpolated linearly
        between its budgets (None outside the minutes its budgets span)."""
        points = sorted((r.stats["train_min"].mean, r.stats[key].mean) for r in self.rows
                        if r.method == method and r.stats["train_min"] and r.stats[key])
        for (x0, y0), (x1, y1) in zip(points, points[1:]):
            if x0 <= minutes <= x1:
                return y0 + (y1 - y0) * (minutes - x0) / (x1 - x0) if x1 > x0 else y0
        return points[0][1] if len(points) == 1 and abs(points[0][0] - minutes) < 1e-9 else None

    def wall_clock_markdown(self, digits: int = 2) -> str:
        """Every method at the training minutes of every budget of every method (MPJPE, excess jitter)."""
        methods = list(dict.fromkeys(r.method for r in self.rows))
        names = [paper.DISPLAY.get(m, m) for m in methods]
        head = ["minutes", "budget", *(f"{n} MPJPE" for n in names), *(f"{n} excess jitter" for n in names)]
        lines = ["**Equal training wall-clock: every method at each budget's minutes (linear between its own "
                 "budgets; – outside them)**", "", "| " + " | ".join(head) + " |",
                 "|---:|---|" + "---:|" * (len(head) - 2)]
        number = lambda v: "–" if v is None else f"{v:.{digits}f}"  # noqa: E731
        points = sorted(((r.stats["train_min"].mean, r) for r in self.rows if r.stats["train_min"] and r.stats["mpjpe"]),
                        key=lambda p: p[0])
        for minutes, r in points:
            cells = [number(minutes), f"{paper.DISPLAY.get(r.method, r.method)} {r.step}"]
            for key in ("mpjpe", "excess_jitter"):
                cells += [number(self.at_minutes(m, minutes, key)) for m in methods]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def to_markdown(self, digits: int = 2) -> str:
        head = ["method", "steps", *(f"{name} ({unit})" for name, unit in self.columns.values()), "seeds"]
        lines = ["**Budget curve: test metrics at each optimiser-step budget (mean ± std over seeds)**", "",
                 "| " + " | ".join(head) + " |", "|---|" + "---:|" * (len(head) - 1)]
        for r in self.rows:
            cells = [paper.DISPLAY.get(r.method, r.method), r.label,
                     *(r.stats[k].format(digits) if r.stats.get(k) else "–" for k in self.columns), str(r.n)]
            lines.append("| " + " | ".join(cells) + " |")
        verdict = {True: "met", False: "not met", None: "–"}
        number = lambda v: "–" if v is None else f"{v:.3f}"  # noqa: E731
        lines += ["", "**HAD against AGRoL and AvatarPoser at equal steps (ratios of seed means)**", "",
                  f"| steps | MPJPE HAD/AGRoL | ≤ {MPJPE_RATIO_TARGET:.2f} | excess jitter HAD/AGRoL | "
                  f"≤ {EXCESS_JITTER_RATIO_TARGET:.2f} | MPJPE HAD/AvatarPoser | seeds HAD/AGRoL/AvatarPoser |",
                  "|---:|---:|---|---:|---|---:|---|"]
        for c in self.comparisons:
            cells = [str(c.step), number(c.mpjpe_ratio), verdict[c.mpjpe_target_met], number(c.excess_jitter_ratio),
                     verdict[c.excess_jitter_target_met], number(c.mpjpe_vs_avatarposer), c.seeds]
            lines.append("| " + " | ".join(cells) + " |")
        theirs = [1 + change / 100 for change in paper.TABLE1_TEXT_CHANGES.values()]  # Sec. 4.4's changes, %
        lines += ["", f"- targets (issue 13 §3): HAD's MPJPE ≤ {MPJPE_RATIO_TARGET:.2f} × AGRoL's and its jitter in "
                  f"excess of GT's ≤ {EXCESS_JITTER_RATIO_TARGET:.2f} × AGRoL's at the same steps (the paper's "
                  f"ratios, Sec. 4.4: {theirs[0]:.2f} and {theirs[1]:.2f})"]
        if len({r.method for r in self.rows}) > 1:
            lines += ["", self.wall_clock_markdown(digits)]
        return "\n".join(lines)


def summarize(records: list[dict]) -> BudgetTable:
    """Rows per (method, step), HAD's first; a comparison at each step HAD has and AGRoL or AvatarPoser has."""
    groups: dict[tuple[str, int], list[dict]] = {}
    for r in records:
        groups.setdefault((r["method"], r["step"]), []).append(r)
    per_source = [f"{SOURCE_MPJPE}{s}" for s in sources(records)]
    minutes = lambda r: None if r.get("train_s") is None else r["train_s"] / 60  # noqa: E731
    rows = [BudgetRow(m, s, {"train_min": Stat.of(minutes(r) for r in rs),
                             **{k: Stat.of(r.get(k) for r in rs) for k in [*list(QUANTITIES)[1:], *per_source]}},
                      cooled=any(r.get(COOLED) for r in rs))
            for (m, s), rs in sorted(groups.items(), key=lambda kv: (kv[0][0] != HAD, kv[0]))]
    table = BudgetTable(rows, [], sources(records))
    for step in sorted({s for m, s in groups if m == HAD}):
        had, agrol, ap = (table.row(m, step) for m in (HAD, AGROL, AVATARPOSER))
        if agrol is None and ap is None:
            continue
        stat = lambda row, key: row.stats[key] if row else None  # noqa: E731
        table.comparisons.append(StepComparison(
            step, _ratio(stat(had, "mpjpe"), stat(agrol, "mpjpe")),
            _ratio(stat(had, "excess_jitter"), stat(agrol, "excess_jitter")),
            _ratio(stat(had, "mpjpe"), stat(ap, "mpjpe")), "/".join(str(r.n if r else 0) for r in (had, agrol, ap))))
    return table


# ---- paired: HAD against each baseline at each step -----------------------------------
#: The metrics :func:`paired_at_steps` pairs by default.
PAIRED_METRICS = ("mpjpe", "jitter")


@dataclass
class PairedStep:
    """HAD − ``baseline`` at ``step`` on ``source`` ("all": every take), per metric."""

    step: int
    baseline: str
    source: str
    results: dict[str, PairedResult]


def paired_at_steps(records: list[dict], metrics: tuple[str, ...] = PAIRED_METRICS) -> list[PairedStep]:
    """At each step where HAD and a baseline both have scored tables with ``per_take.json``:
    mean(HAD − baseline) over the takes both scored and the seeds each has, with its paired
    bootstrap 95 % interval (``evaluation.paired``), on every take and on each source."""
    from ..evaluation.paired import by_source, common_takes, compare
    from ..evaluation.per_source import read_per_take

    take_sources: dict[str, str] = {}  # take -> source, as test's per_take.json files say

    def seeds(method: str, step: int) -> list[dict]:
        out = []
        for r in records:
            path = Path(r.get(TABLE_FIELD, "")) / "per_take.json"
            if (r["method"], r["step"]) == (method, step) and r.get(TABLE_FIELD) and path.is_file():
                values, found = read_per_take(json.loads(path.read_text()))
                take_sources.update(found)
                if values.get(method):
                    out.append(values[method])
        return out

    out = []
    for step in sorted({r["step"] for r in records if r["method"] == HAD}):
        had = seeds(HAD, step)
        for baseline in BASELINES:
            other = seeds(baseline, step)
            takes = common_takes([*had, *other]) if had and other else []
            if len(takes) < 2:
                continue
            groups = by_source(takes, take_sources)
            for source, group in [("all", takes), *(groups.items() if len(groups) > 1 else [])]:
                if len(group) >= 2:
                    out.append(PairedStep(step, baseline, source, {m: compare(had, other, m, group) for m in metrics}))
    return out


def paired_markdown(steps: list[PairedStep], digits: int = 2) -> str:
    """The paired table: one line per step, baseline and source."""
    if not steps:
        return ""
    metrics = list(steps[0].results)
    head = ["steps", "HAD − baseline", "takes", *(f"{paper.METRICS[m][0]} [95 %]" for m in metrics), "seeds HAD/baseline"]
    lines = ["**HAD − each baseline at equal steps, paired over the same takes (and the seeds each has)**", "",
             "| " + " | ".join(head) + " |", "|---:|---|---|" + "---|" * len(metrics) + "---|"]
    for p in steps:
        first = next(iter(p.results.values()))
        cells = [str(p.step), paper.DISPLAY.get(p.baseline, p.baseline), f"{p.source} ({first.takes})",
                 *(f"{r.difference:+.{digits}f} [{r.low:+.{digits}f}, {r.high:+.{digits}f}] {r.verdict.value}"
                   for r in p.results.values()), f"{first.seeds[0]}/{first.seeds[1]}"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ---- figure ----------------------------------------------------------------------------
def png(records: list[dict]) -> bytes:
    """2×2 panels, MPJPE and excess jitter against optimiser steps (log) and training minutes;
    one line per method, error bars the std over seeds."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    table = summarize(records)
    fig = Figure(figsize=(10, 7), layout="constrained")  # the Agg canvas, not pyplot: no global state
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2)
    for i, method in enumerate(dict.fromkeys(r.method for r in table.rows)):
        name = paper.DISPLAY.get(method, method)
        for cooled, style in ((False, {"marker": "o"}), (True, {"marker": "*", "markersize": 10, "ls": "none"})):
            rows = [r for r in table.rows if r.method == method and r.cooled == cooled and r.stats["mpjpe"] is not None]
            if not rows:
                continue
            timed = [r for r in rows if r.stats["train_min"] is not None]
            label = f"{name} cooled" if cooled else name
            for row_axes, key in zip(axes, ("mpjpe", "excess_jitter")):
                for ax, pts, xs, xerr in ((row_axes[0], rows, [r.step for r in rows], None),
                                          (row_axes[1], timed, [r.stats["train_min"].mean for r in timed],
                                           [r.stats["train_min"].std or 0 for r in timed])):
                    if pts:
                        ax.errorbar(xs, [r.stats[key].mean for r in pts], yerr=[r.stats[key].std or 0 for r in pts],
                                    xerr=xerr, capsize=2, color=f"C{i}", label=label, **style)
    steps = sorted({r.step for r in table.rows})
    for (steps_ax, minutes_ax), key in zip(axes, ("mpjpe", "excess_jitter")):
        name, unit = QUANTITIES[key]
        steps_ax.set(xscale="log", xlabel="optimiser steps", ylabel=f"{name} ({unit})", xticks=steps)
        steps_ax.set_xticklabels([str(s) for s in steps])
        steps_ax.minorticks_off()
        minutes_ax.set(xlabel="training wall-clock (min)", ylabel=f"{name} ({unit})")
    for ax in axes[1]:
        ax.axhline(0.0, color="grey", lw=0.8, ls=":")  # GT's own jitter
    axes[0][0].legend(fontsize=8)
    fig.suptitle("test split, mean ± std over seeds")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    return buf.getvalue()


def plot(records: list[dict], path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(png(records))
    return path


def markdown(records: list[dict]) -> str:
    """budget.md: the curve's tables, then the paired table where the scored folders have per-take files."""
    paired = paired_markdown(paired_at_steps(records))
    return summarize(records).to_markdown() + (f"\n\n{paired}" if paired else "")


def write(records: list[dict], out: str | Path, figure: str | Path | None = None) -> list[Path]:
    """``OUT/budget.csv`` (the records: every number), ``OUT/budget.md`` (the tables), the figure
    (default ``OUT/budget_curve.png``)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md = out / "budget.csv", out / "budget.md"
    csv_path.write_text(records_csv(records))
    md.write_text(markdown(records) + "\n")
    return [csv_path, md, plot(records, figure or out / "budget_curve.png")]
