"""The paper's Tables 1-5 from our runs: the paper's rows, columns and units, ours beside its.

Sources: a study (any storage URL ``sweep`` takes) or a folder of trial folders (each
with the ``trial.json`` a trial writes), for Tables 2-5; run folders with ``metrics.json``
(``python -m had_lightning test``) for Table 1. Ours is the mean ± std (sample std, n-1)
over the seeds a row has; ``n`` says how many. A table written before (``table --out``:
``NAME.csv``, ``NAME_<split>.csv`` and their ``.md``) is read back from its folder or its
CSV (:func:`read_written`): that is how the notebooks show the committed ``results/``.

Imports neither torch nor Lightning, so notebooks and ``table`` start fast.
"""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from ..evaluation.per_source import load_per_take
from .kept import KEPT_ROOT, SWEEP_RUNS
from . import paper
from ..roots import REPO_ROOT, RESOURCE_ROOT

#: The sweeps that fill each table (their default studies and run folders are named after them).
TABLE_SWEEPS = {"table2": ["table2_components"], "table3": ["table3_phases"],
                "table4": ["table4_pmr_steps", "table4_r1000"], "table5": ["table5_folds"]}


def sweep_folders(name: str, roots: Iterable[Path] | None = None) -> list[Path]:
    """The run folders of table ``name``'s sweeps under each of ``roots`` (runs/sweeps; the
    kept trials of results/sweeps too, where a table is built), each sweep's parts run with
    ``sweep --only`` (``SWEEP.only-...``) included. The first root's come first."""
    return [f for root in (roots or (SWEEP_RUNS,)) for sweep in TABLE_SWEEPS[name]
            for f in [root / sweep, *sorted(root.glob(f"{sweep}.only-*"))] if f.is_dir()]


# ---- records ---------------------------------------------------------------------------
def _record_key(r: dict) -> tuple:
    """What makes a run record one run: its sweep, row, seed, method and take subset."""
    return r["sweep"], r["row"], r["seed"], r["method"], tuple(r.get("takes") or ())


def load_records(source: str | Path, study_name: str | None = None) -> list[dict]:
    """Every finished run record of a study (storage URL) or under a folder (``trial.json`` files)."""
    text = str(source)
    if "://" in text or text.startswith("journal:") or text.endswith((".db", ".log", ".journal")):
        return _study_records(text, study_name)
    folder = Path(source)
    if not folder.is_dir():
        raise FileNotFoundError(f"no study or run folder at {source}")
    # A row and seed run again under other overrides (a changed sweep file) has a folder of
    # its own: the newest record of each counts, so no seed is counted twice.
    latest: dict[tuple, tuple[float, dict]] = {}
    for path in folder.rglob("trial.json"):
        r = json.loads(path.read_text())
        r["folder"] = str(path.parent)  # where it lies now (a kept copy's per-take files are beside it)
        key = _record_key(r)
        if key not in latest or path.stat().st_mtime > latest[key][0]:
            latest[key] = (path.stat().st_mtime, r)
    return [r for _, r in sorted(latest.values(), key=lambda v: (v[1]["row"], v[1]["seed"]))]


def _study_records(url: str, study_name: str | None) -> list[dict]:
    import optuna
    from optuna.trial import TrialState

    from .launch import open_storage

    storage = open_storage(url)
    names = optuna.get_all_study_names(storage)
    if study_name is None:
        if len(names) != 1:
            raise ValueError(f"{url} holds studies {names}: name one (--study-name)")
        study_name = names[0]
    study = optuna.load_study(study_name=study_name, storage=storage)
    return [r for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
            for r in t.user_attrs.get("records", [])]


@dataclass
class Stat:
    """Mean ± sample std over n seeds (std None for n = 1)."""

    mean: float
    std: float | None
    n: int

    @classmethod
    def of(cls, values: Iterable[float]) -> Stat | None:
        values = [float(v) for v in values if v is not None and not math.isnan(float(v))]
        if not values:
            return None
        return cls(statistics.fmean(values), statistics.stdev(values) if len(values) > 1 else None, len(values))

    def format(self, digits: int = 2) -> str:
        return f"{self.mean:.{digits}f}" + (f" ± {self.std:.{digits}f}" if self.std is not None else "")


@dataclass
class Row:
    key: str  # our row id (e.g. lsm_ife, had, 0.25/8, had/locomotion)
    label: str  # the paper's wording
    marks: dict[str, str] = field(default_factory=dict)  # extra columns (✓ marks, PMR %, R, dataset)
    ours: dict[str, Stat | None] = field(default_factory=dict)
    paper: dict[str, float | None] = field(default_factory=dict)
    # One {take: {metric: value}} per seed, where the runs wrote per_take.json (paired claims)
    per_take: list[dict[str, dict[str, float]]] = field(default_factory=list, repr=False)

    @property
    def n(self) -> int:
        return max((s.n for s in self.ours.values() if s is not None), default=0)


@dataclass
class PaperTable:
    name: str
    title: str
    metrics: tuple[str, ...]
    mark_columns: tuple[str, ...]
    rows: list[Row]
    notes: list[str] = field(default_factory=list)

    def row(self, key: str) -> Row | None:
        return next((r for r in self.rows if r.key == key), None)

    def header(self) -> list[str]:
        cols = ["Method", *self.mark_columns]
        for m in self.metrics:
            name, unit = paper.METRICS[m]
            cols += [f"{name} ({unit}) ours", f"{name} paper"]
        return cols + ["seeds"]

    def cells(self, row: Row, digits: int = 2) -> list[str]:
        out = [row.label, *[row.marks.get(c, "") for c in self.mark_columns]]
        for m in self.metrics:
            ours, theirs = row.ours.get(m), row.paper.get(m)
            out += [ours.format(digits) if ours else "–", f"{theirs:.2f}" if theirs is not None else "–"]
        return out + [str(row.n) if row.n else "–"]

    def to_markdown(self, digits: int = 2) -> str:
        head = self.header()
        lines = [f"**{self.title}**", "", "| " + " | ".join(head) + " |",
                 "|" + "---|" * (1 + len(self.mark_columns)) + "---:|" * (len(head) - 1 - len(self.mark_columns))]
        lines += ["| " + " | ".join(self.cells(r, digits)) + " |" for r in self.rows]
        return "\n".join(lines + ([""] + [f"- {n}" for n in self.notes] if self.notes else []))

    def to_csv(self) -> str:
        """Long form: one line per (row, metric): ours mean, std, n, and the paper's value."""
        buf = io.StringIO()
        writer = csv.writer(buf)
        writer.writerow(["table", "row", "label", *self.mark_columns, "metric", "unit", "ours_mean", "ours_std",
                         "n", "paper"])
        for r in self.rows:
            for m in self.metrics:
                s = r.ours.get(m)
                writer.writerow([self.name, r.key, r.label, *[r.marks.get(c, "") for c in self.mark_columns], m,
                                 paper.METRICS[m][1], "" if s is None else f"{s.mean:.6g}",
                                 "" if s is None or s.std is None else f"{s.std:.6g}", 0 if s is None else s.n,
                                 "" if r.paper.get(m) is None else r.paper[m]])
        return buf.getvalue()

    def to_frame(self):
        import pandas as pd

        return pd.read_csv(io.StringIO(self.to_csv()))

    def write(self, prefix: str | Path) -> tuple[Path, Path]:
        prefix = Path(prefix)
        prefix.parent.mkdir(parents=True, exist_ok=True)
        md, csv_path = prefix.with_suffix(".md"), prefix.with_suffix(".csv")
        md.write_text(self.to_markdown() + "\n")
        csv_path.write_text(self.to_csv())
        return md, csv_path


def _per_take(records: list[dict], split: str) -> list[dict[str, dict[str, float]]]:
    """Each record's per-take values (its trial folder's ``<split>/per_take.json``); [] unless all have them."""
    found = [load_per_take(Path(r.get("folder", "")) / split, r["method"]) for r in records]
    return found if found and all(f is not None for f in found) else []


MEAN_POSE = "mean pose"  # test's row of the training data's mean pose
MEAN_POSE_ROW = "mean_pose"  # its Table 5 row key: mean_pose/<fold>


def _mean_pose(record: dict, split: str) -> dict[str, float] | None:
    """The "mean pose" row of a trial's ``<split>/metrics.json`` (the training data's mean
    pose through the same protocol), or None where the trial folder lacks it."""
    path = Path(record.get("folder", "")) / split / "metrics.json"
    if not path.is_file():
        return None
    return json.loads(path.read_text()).get(MEAN_POSE)


def _stats(records: list[dict], split: str, metrics: Iterable[str]) -> dict[str, Stat | None]:
    values = [r["metrics"][split][r["method"]] for r in records if split in r["metrics"]]
    return {m: Stat.of(v[m] for v in values) for m in metrics}


def _group(records: list[dict], key) -> dict[Any, list[dict]]:
    out: dict[Any, list[dict]] = {}
    for r in records:
        out.setdefault(key(r), []).append(r)
    return out


def _check(records: list[dict], table: str) -> list[dict]:
    others = sorted({r.get("table") for r in records} - {table, ""})
    if others:
        raise ValueError(f"records of {others} are no {table} records")
    return records


# ---- Table 1 ---------------------------------------------------------------------------
def _scored_on(metrics_json: Path) -> str:
    """The first line ``test --out`` wrote beside it ("294 test takes of cache/cmu_bandai2"), or ""."""
    md = metrics_json.with_name("metrics.md")
    return md.read_text().splitlines()[0].strip() if md.is_file() else ""


def table1(run_dirs: Iterable[str | Path], split_note: str = "") -> PaperTable:
    """Table 1 from run folders' ``metrics.json`` (several folders of one method: seeds).

    ``split_note`` (what "ours" was scored on): by default the takes the runs' ``metrics.md``
    name, when they all name the same."""
    by_method: dict[str, list[dict]] = {}
    per_take: dict[str, list[dict | None]] = {}
    scored_on = set()
    for d in run_dirs:
        path = Path(d) / "metrics.json" if Path(d).is_dir() else Path(d)
        scored_on.add(_scored_on(path))
        for method, values in json.loads(path.read_text()).items():
            by_method.setdefault(method, []).append(values)
            per_take.setdefault(method, []).append(load_per_take(path.parent, method))
    if not split_note and len(scored_on) == 1:
        split_note = scored_on.pop()
    rows = []
    # (the GT row: zero errors and the ground truth's own jitters, what every method's is read
    # against; the mean-pose row, ours only: what a model must beat to have learnt anything)
    for key, theirs in [*paper.TABLE1.items(), ("mean pose", {})]:
        ours = {m: Stat.of(v.get(m) for v in by_method.get(key, [])) for m in paper.TABLE1_COLUMNS}
        takes = per_take.get(key, [])
        rows.append(Row(key, paper.DISPLAY.get(key, key), ours=ours, paper=dict(theirs),
                        per_take=takes if takes and all(t is not None for t in takes) else []))
    notes = ["paper: AMASS protocol 1; ours: " + (split_note or "the bundled CMU data's test split")]
    return PaperTable("table1", "Table 1: comparison with the state of the art", paper.TABLE1_COLUMNS, (), rows, notes)


def shipped_on_default_data() -> list[Path]:
    """The ``pretrained/`` runs trained and scored on the default data's split (Table 1's
    runs: one per method, at the budget curve's largest budget), not the CMU-only ones nor the
    online ones (another window: the protocol's windows are the default's)."""
    import yaml

    from ..config import load_config
    from ..paths import portable

    default = load_config().data
    runs = []
    for metrics in sorted((RESOURCE_ROOT / "pretrained").glob("*/metrics.json")):
        data = yaml.safe_load((metrics.parent / "config.yaml").read_text())["data"]
        if data["split"] == portable(default.split) and data["window"] == default.window:
            runs.append(metrics.parent)
    return runs


# ---- Table 2 ---------------------------------------------------------------------------
def table2(records: list[dict], split: str = "test") -> PaperTable:
    groups = _group(_check(records, "table2"), lambda r: r["row"])
    rows = []
    for key, p in paper.TABLE2.items():
        marks = {c: ("✓" if c in p["marks"].split() else "") for c in paper.TABLE2_COMPONENTS}
        rows.append(Row(key, p["label"], marks, _stats(groups.get(key, []), split, paper.TABLE2_COLUMNS),
                        {m: p[m] for m in paper.TABLE2_COLUMNS}, _per_take(groups.get(key, []), split)))
    return PaperTable("table2", "Table 2: HAN's components and intermediate supervision (IS)",
                      paper.TABLE2_COLUMNS, paper.TABLE2_COMPONENTS, rows, [f"ours: {split} split"])


# ---- Table 3 ---------------------------------------------------------------------------
def table3(records: list[dict], split: str = "test") -> PaperTable:
    groups = _group(_check(records, "table3"), lambda r: r["method"])
    rows = []
    for key, p in paper.TABLE3.items():
        marks = {c: ("✓" if c in p["marks"].split() else "") for c in ("PMR", "AMR")}
        rows.append(Row(key, p["label"], marks, _stats(groups.get(key, []), split, paper.TABLE34_COLUMNS),
                        {m: p[m] for m in paper.TABLE34_COLUMNS}, _per_take(groups.get(key, []), split)))
    return PaperTable("table3", "Table 3: HAD's two sampling phases", paper.TABLE34_COLUMNS, ("PMR", "AMR"), rows,
                      [f"ours: {split} split; ± is over the sampler's noise seeds on one trained pair"])


# ---- Table 4 ---------------------------------------------------------------------------
def subset_of(record: dict) -> str:
    """"" for a record of whole splits, else a name for its subset of takes."""
    takes = record.get("takes") or []
    return f"{len(takes)}-take subset" if takes else ""


def table4(records: list[dict], split: str = "test") -> PaperTable:
    """Rows: the paper's (share, R) settings on whole splits, then any other setting, then
    settings measured on a subset of takes (their own rows: not comparable with the others)."""
    groups = _group(_check(records, "table4"), lambda r: (round(float(r["sampler"]["pmr_share"]), 4),
                                                          int(r["sampler"]["steps"]), subset_of(r)))
    theirs = {(s, r): v for s, r, v in paper.TABLE4}
    settings = [(s, r, "") for s, r, _ in paper.TABLE4]
    settings += sorted(set(groups) - set(settings), key=lambda k: (k[2], k[0], k[1]))
    rows = []
    for share, steps, subset in settings:
        key = f"{share:g}/{steps}" + (f"/{subset}" if subset else "")
        rows.append(Row(key, "HAD" + (f" ({subset})" if subset else ""), {"PMR": f"{share:.0%}", "R": str(steps)},
                        _stats(groups.get((share, steps, subset), []), split, paper.TABLE34_COLUMNS),
                        dict(theirs.get((share, steps), {})), _per_take(groups.get((share, steps, subset), []), split)))
    notes = [f"ours: {split} split; ± is over the sampler's noise seeds on one trained pair"]
    for subset in sorted({k[2] for k in groups if k[2]}):
        takes = next(r["takes"] for r in records if subset_of(r) == subset)
        notes.append(f"{subset}: only {', '.join(takes)}; compare these rows with each other only")
    return PaperTable("table4", "Table 4: share of PMR steps and number of sampling steps R",
                      paper.TABLE34_COLUMNS, ("PMR", "R"), rows, notes)


# ---- Table 5 ---------------------------------------------------------------------------
def fold_of(record: dict) -> str:
    return str(record["params"].get("fold", "default"))


def recipe_of(record: dict) -> str:
    """The training recipe axis of sweeps/table5_folds.yaml ("plain", "augmented"), or ""."""
    return str(record["params"].get("recipe", ""))


#: Table 5's methods, in the order of its rows (HAD and AGRoL are the paper's two).
TABLE5_METHODS = ("had", "agrol", "agrol_mlp", "avatarposer")


def table5(records: list[dict], split: str = "test") -> PaperTable:
    """Rows: each method on each of our folds (and training recipe, where the sweep has that
    axis); the paper's AMASS rows beside ours where the fold is theirs. A row's key is
    ``method/fold`` or ``method/fold/recipe``."""
    groups = _group(_check(records, "table5"), lambda r: (r["method"], fold_of(r), recipe_of(r)))
    folds = sorted({f for _, f, _ in groups}, key=lambda f: (f not in paper.AMASS_FOLDS, f))
    recipes = sorted({r for _, _, r in groups}, key=lambda r: (r != "plain", r))
    methods = [m for m in TABLE5_METHODS if m in {"had", "agrol"} or any(k[0] == m for k in groups)]
    marks = ("test on", "recipe") if any(recipes) else ("test on",)
    rows = []
    for method in methods:
        for fold in folds or []:
            theirs = paper.TABLE5.get((method, paper.AMASS_FOLDS.get(fold, "")), {})
            for recipe in recipes or [""]:
                runs = groups.get((method, fold, recipe), [])
                if recipe and not runs and recipe != "plain":
                    continue  # a recipe this method was not trained with on this fold
                key = "/".join(part for part in (method, fold, recipe) if part)
                rows.append(Row(key, paper.DISPLAY[method],
                                {"test on": paper.AMASS_FOLDS.get(fold, fold), **({"recipe": recipe} if recipe else {})},
                                _stats(runs, split, paper.TABLE5_COLUMNS), dict(theirs), _per_take(runs, split)))
        for (m, dataset), theirs in paper.TABLE5.items():
            if m == method and dataset not in {paper.AMASS_FOLDS.get(f) for f in folds}:
                rows.append(Row(f"{method}/{dataset}", paper.DISPLAY[method], {"test on": dataset + " (AMASS)"},
                                {k: None for k in paper.TABLE5_COLUMNS}, dict(theirs)))
    for fold in folds or []:  # what the fold's training data's mean pose scores: the floor to beat
        record, reference = next(((r, m) for (_, f, _), rs in groups.items() if f == fold for r in rs
                                  if (m := _mean_pose(r, split)) is not None), (None, None))
        if record is not None:
            per_take = load_per_take(Path(record["folder"]) / split, MEAN_POSE)
            rows.append(Row(f"{MEAN_POSE_ROW}/{fold}", MEAN_POSE, {"test on": paper.AMASS_FOLDS.get(fold, fold),
                                                                    **({"recipe": ""} if any(recipes) else {})},
                            {m: Stat.of([reference.get(m)]) for m in paper.TABLE5_COLUMNS}, {},
                            [per_take] if per_take else []))
    return PaperTable("table5", "Table 5: cross-dataset evaluation", paper.TABLE5_COLUMNS, marks, rows,
                      ["each fold trains on the other motion (another dataset, other performers) and tests on the "
                       "held-out one; every method of a fold has the same training samples",
                       "the paper's rows are AMASS folds; ours are the bundled data's (sweeps/table5_folds.yaml): "
                       "compare the methods within a fold, not the values across"])


BUILDERS = {"table2": table2, "table3": table3, "table4": table4, "table5": table5}
#: Where the committed tables are (``table NAME --out results/NAME``).
RESULTS_DIR = REPO_ROOT / "results"


# ---- written tables -----------------------------------------------------------------------
def written_csv(name: str, source: str | Path, split: str = "test") -> Path | None:
    """The CSV of table ``name`` at ``split`` if ``source`` is one (or a folder of written
    tables, with no trial or run records in it), else None."""
    path = Path(source)
    if path.suffix == ".csv":
        stem = path.stem.removesuffix(f"_{split}") if split != "test" else path.stem
        return path if split == "test" or path.stem.endswith(f"_{split}") else path.with_name(f"{stem}_{split}.csv")
    if not path.is_dir() or not (path / f"{name}.csv").exists():
        return None
    kept = KEPT_ROOT.resolve()  # results/ holds the written tables and, under sweeps/, kept trials
    if (path / "metrics.json").exists() or \
            any(kept not in p.resolve().parents for p in path.rglob("trial.json")):
        return None  # records to build from
    return path / (f"{name}.csv" if split == "test" else f"{name}_{split}.csv")


def read_written(csv_path: str | Path) -> PaperTable:
    """A table from the long-form CSV :meth:`PaperTable.to_csv` wrote (title and notes from
    the ``.md`` beside it, when there is one)."""
    csv_path = Path(csv_path)
    if not csv_path.exists():
        raise FileNotFoundError(f"no written table at {csv_path}")
    reader = csv.reader(io.StringIO(csv_path.read_text()))
    header = next(reader)
    marks_cols = tuple(header[3:header.index("metric")])
    rows: list[Row] = []
    metrics: list[str] = []
    name = ""
    for line in reader:
        item = dict(zip(header, line))
        name, metric = item["table"], item["metric"]
        if not rows or rows[-1].key != item["row"] or metric in rows[-1].ours:  # a row may come twice (Table 4)
            rows.append(Row(item["row"], item["label"], {c: item[c] for c in marks_cols}))
        row = rows[-1]
        if metric not in metrics:
            metrics.append(metric)
        n = int(item["n"] or 0)
        row.ours[metric] = Stat(float(item["ours_mean"]), float(item["ours_std"]) if item["ours_std"] else None, n) \
            if item["ours_mean"] else None
        paper_value = item["paper"]
        row.paper[metric] = (int(paper_value) if paper_value.lstrip("-").isdigit() else float(paper_value)) \
            if paper_value else None
    title, notes = name, []
    md = csv_path.with_suffix(".md")
    if md.exists():
        lines = md.read_text().splitlines()
        title = lines[0].strip("*") if lines and lines[0].startswith("**") else title
        notes = [line[2:] for line in lines if line.startswith("- ")]
    return PaperTable(name, title, tuple(metrics), marks_cols, rows, notes)


def default_source(name: str) -> str | None:
    """What a notebook shows when told nothing: this checkout's own runs when it has any
    (``runs/``, as ``build`` reads them), else the committed tables in ``results/``."""
    if name == "table1":
        return None if any((REPO_ROOT / "runs").glob("*/metrics.json")) else str(RESULTS_DIR)
    own = [f for f in sweep_folders(name) if next(f.rglob("trial.json"), None) is not None]
    return str(own[0]) if len(own) == 1 else (None if own else str(RESULTS_DIR))


def table_records(name: str, source: str | Path | Iterable[str | Path] | None = None,
                  study_name: str | None = None) -> list[dict]:
    """The trial records Table ``name`` (2-5) is built from: a study's, a folder's, or several
    sources' (default: ``runs/sweeps/<sweep>*`` then the kept ``results/sweeps/<sweep>*``).
    A trial in several (its study and its folder; its run folder and its kept copy) counts
    once, as the first source has it."""
    if name not in BUILDERS:
        raise ValueError(f"no table {name!r} (tables: table1, {', '.join(BUILDERS)})")
    if source is None:
        source = sweep_folders(name, (SWEEP_RUNS, KEPT_ROOT)) or [SWEEP_RUNS / TABLE_SWEEPS[name][0]]
    if isinstance(source, (str, Path)):
        return load_records(source, study_name)
    unique = {_record_key(r): r for s in reversed(list(source)) for r in load_records(s, study_name)}
    return sorted(unique.values(), key=lambda r: (r["row"], r["seed"]))


def build(name: str, source: str | Path | Iterable[str | Path] | None = None, split: str = "test",
          study_name: str | None = None) -> PaperTable:
    """``table1`` from run folders (default: ``runs/*/`` with a metrics.json, else
    ``pretrained/*/``); ``table2``..``table5`` from their records (:func:`table_records`);
    any of them from a written table (:func:`written_csv`)."""
    if isinstance(source, (str, Path)) and not str(source).startswith(("sqlite:", "postgresql", "journal:")):
        written = written_csv(name, source, split)
        if written is not None:
            return read_written(written)
    if name == "table1":
        if source is None:  # this checkout's own runs, else the shipped ones (never both: same weights twice)
            source = [p.parent for p in sorted((REPO_ROOT / "runs").glob("*/metrics.json"))] or \
                     shipped_on_default_data()
        runs = [source] if isinstance(source, (str, Path)) else list(source)
        return table1(runs)
    return BUILDERS[name](table_records(name, source, study_name), split)
