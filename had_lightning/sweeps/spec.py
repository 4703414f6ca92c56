"""A sweep file (``sweeps/NAME.yaml``) as a dataclass, and its search space.

A sweep file says what one trial runs and what the study searches over::

    name: table4_pmr_steps          # the study's name (and runs/sweeps/NAME.db, runs/sweeps/NAME/)
    kind: evaluate                  # train: fit + test per trial; evaluate: test a checkpoint
    table: table4                   # the paper table it fills (tables.py)
    metric: mpjpe                   # a metric key (paper.METRICS), of the trial's method, on the first split
    direction: minimize
    sampler: grid                   # grid (optuna GridSampler) or tpe
    checkpoint: runs/had/checkpoints/best.ckpt   # evaluate only
    splits: [val, test]             # evaluate: scored in turn; the objective is the first's
    takes: [cmu/bvh/daz/martial/04] # evaluate, optional: only these val/test takes (a subset)
    seeds: [1234, 1235, 1236]       # eval.seed (evaluate) or train.seed (train)
    overrides: [sampler.kind=ancestral]          # fixed key=value overrides of every trial
    space:
      row:                          # a named choice: each label is a set of overrides
        share25_r8: [sampler.pmr_share=0.25, sampler.steps=8]
      sampler.eta: [0.0]            # a plain axis: the key takes each value

With ``sampler: grid`` the grid is the product of the axes and the seeds (``seed`` is an
axis), so each (row, seed) is one trial. With ``sampler: tpe`` an axis is a distribution
(``{low, high, log, step}`` or ``{choices: [...]}``) and a trial runs every seed in turn,
its value the mean over them.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, replace
from enum import Enum
from pathlib import Path
from typing import Any

import yaml

from ..roots import RESOURCE_ROOT
from .paper import METRICS  # the tables' columns (= metrics.METRIC_INFO's, without importing torch)

SWEEP_DIR = RESOURCE_ROOT / "sweeps"
#: The grid axis (and trial param) that holds the seed.
SEED_PARAM = "seed"
#: The grid axis of named override sets that labels a trial's table row.
ROW_PARAM = "row"


class SweepKind(str, Enum):
    train = "train"  # fit(cfg) with the trial's overrides, then test the best checkpoint
    evaluate = "evaluate"  # test(checkpoint, overrides=...) on each split: no retraining
    synthetic = "synthetic"  # no model: a made-up value after a pause (storage and worker tests)


class SamplerKind(str, Enum):
    grid = "grid"
    tpe = "tpe"


class FitIn(str, Enum):
    """Where a train trial's fit runs."""

    process = "process"  # in the worker's own process: pruning callbacks can see it (tests too)
    command = "command"  # the ``fit`` command in a child process: its default way of training
    # (two DDP processes on a >= 2-core CPU, 1.2x one process's samples/s, bench.json), no pruning


class Direction(str, Enum):
    minimize = "minimize"
    maximize = "maximize"


class PrunerKind(str, Enum):
    none = "none"
    median = "median"


@dataclass
class PrunerSpec:
    kind: PrunerKind = PrunerKind.none
    n_startup_trials: int = 3  # trials that finish before any is pruned
    n_warmup_steps: int = 1  # validations of a trial before it may be pruned


@dataclass
class Distribution:
    """One TPE axis: a float/int range or a categorical."""

    low: float | None = None
    high: float | None = None
    log: bool = False
    step: float | None = None
    integer: bool = False
    choices: list | None = None


@dataclass
class SweepSpec:
    name: str
    kind: SweepKind
    metric: str = "mpjpe"
    direction: Direction = Direction.minimize
    sampler: SamplerKind = SamplerKind.grid
    table: str = ""
    overrides: list[str] = field(default_factory=list)
    seeds: list[int] = field(default_factory=lambda: [0])
    # grid: {row: {label: [overrides]}} and/or {key: [values]}; tpe: {key: Distribution}
    space: dict[str, Any] = field(default_factory=dict)
    n_trials: int | None = None  # tpe: the budget; grid: default the whole grid
    pruner: PrunerSpec = field(default_factory=PrunerSpec)
    checkpoint: str = ""  # evaluate
    cache_dir: str = ""  # evaluate: default the checkpoint's own cache
    splits: list[str] = field(default_factory=lambda: ["val", "test"])  # evaluate
    # evaluate: score only these val/test take ids (a subset; see subset.py), e.g. when a
    # whole split is too slow. Its rows are marked as such in the tables.
    takes: list[str] = field(default_factory=list)
    test_split: str = "test"  # train: the split the best checkpoint is tested on
    fit_in: FitIn = FitIn.process  # train: where each trial's fit runs (FitIn)
    seconds: float = 0.0  # synthetic: how long a trial pretends to work
    description: str = ""
    source: str = ""  # the file it came from
    only: list[str] = field(default_factory=list)  # the --only items that narrowed it (see narrowed)

    # ---- the search space ----------------------------------------------------------
    @property
    def seed_key(self) -> str:
        return "train.seed" if self.kind is SweepKind.train else "eval.seed"

    def grid(self) -> dict[str, list]:
        """GridSampler's search space: {param: values}, seeds included (grid only)."""
        out: dict[str, list] = {}
        for key, axis in self.space.items():
            out[key] = list(axis) if isinstance(axis, dict) else [_grid_value(v) for v in axis]
        out[SEED_PARAM] = list(self.seeds)
        return out

    def grid_size(self) -> int:
        return math.prod(len(v) for v in self.grid().values())

    def total_trials(self) -> int:
        if self.n_trials is not None:
            return self.n_trials
        if self.sampler is SamplerKind.grid:
            return self.grid_size()
        raise SpecError(f"{self.name}: a tpe sweep needs n_trials")

    def overrides_for(self, params: dict[str, Any], extra: list[str] = ()) -> list[str]:
        """The trial's overrides (seed excluded): the file's fixed ones, then ``extra`` (the
        command line's), then each axis in file order, so what the study searches always wins."""
        out = list(self.overrides) + list(extra)
        for key, axis in self.space.items():
            if key not in params:
                continue
            value = params[key]
            if isinstance(axis, dict) and self.sampler is SamplerKind.grid:
                out += list(axis[value])
            else:
                out.append(f"{key}={_override_value(value)}")
        return out

    def row_label(self, params: dict[str, Any]) -> str:
        """What a table row is called: the named choices' labels, else key=value of the axes."""
        parts = []
        for key, axis in self.space.items():
            if key in params:
                named = isinstance(axis, dict) and self.sampler is SamplerKind.grid
                parts.append(str(params[key]) if named else f"{key}={params[key]}")
        return ",".join(parts) or "default"

    def narrowed(self, only: list[str]) -> SweepSpec:
        """A grid sweep cut down to some choices of its axes (``sweep --only``): each item is
        ``AXIS=CHOICE[,CHOICE...]``, ``seed`` included, e.g. ``["fold=locomotion", "seed=0,1"]``.
        Its study is another one (``NAME.only-...``): a grid study keeps the grid it began with."""
        if not only:
            return self
        if self.sampler is not SamplerKind.grid:
            raise SpecError(f"{self.name}: --only narrows a grid sweep; this one is {self.sampler.value}")
        space, seeds = dict(self.space), list(self.seeds)
        for item in only:
            axis, sep, choices = item.partition("=")
            picked = [c for c in choices.split(",") if c]
            known = [str(s) for s in seeds] if axis == SEED_PARAM else [str(c) for c in space.get(axis, [])]
            if not sep or not picked or (axis != SEED_PARAM and axis not in space):
                raise SpecError(f"{self.name}: --only {item!r}: want AXIS=CHOICE[,...] with AXIS one of "
                                f"{[*space, SEED_PARAM]}")
            unknown = [c for c in picked if c not in known]
            if unknown:
                raise SpecError(f"{self.name}: --only {axis}: no choice(s) {unknown} (known: {known})")
            if axis == SEED_PARAM:
                seeds = [s for s in seeds if str(s) in picked]
            elif isinstance(space[axis], dict):
                space[axis] = {label: opts for label, opts in space[axis].items() if label in picked}
            else:
                space[axis] = [v for v in space[axis] if str(v) in picked]
        suffix = "-".join(item.replace(",", "+") for item in only)
        return replace(self, name=f"{self.name}.only-{suffix}", space=space, seeds=seeds, only=self.only + list(only))

    def to_dict(self) -> dict:
        data = asdict(self)
        data["space"] = {k: (asdict(v) if isinstance(v, Distribution) else v) for k, v in self.space.items()}
        return json.loads(json.dumps(data, default=lambda e: e.value))


class SpecError(ValueError):
    """A sweep file that does not parse; ``str()`` is one line."""


def _grid_value(value: Any) -> Any:
    # GridSampler keeps str/int/float/bool/None; a list (e.g. TFP scales) travels as its override text.
    return value if value is None or isinstance(value, (str, int, float, bool)) else _override_value(value)


def _override_value(value: Any) -> str:
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_override_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def run_slug(label: str, seed: int, overrides: list[str]) -> str:
    """A trial's folder name: readable label and seed, plus a hash of every override, so a
    changed sweep file never resumes another config's run folder."""
    digest = hashlib.sha1(json.dumps([overrides, seed]).encode()).hexdigest()[:8]
    safe = "".join(c if c.isalnum() or c in "-_.=" else "_" for c in label.replace(",", "-"))[:80]
    return f"{safe}-seed{seed}-{digest}"


_KNOWN = {"name", "kind", "metric", "direction", "sampler", "table", "overrides", "seeds", "space", "n_trials",
          "pruner", "checkpoint", "cache_dir", "splits", "takes", "test_split", "seconds", "description", "fit_in"}


def _enum(cls, value, where: str):
    try:
        return cls(value)
    except ValueError:
        raise SpecError(f"{where}: {value!r} is not one of {[m.value for m in cls]}") from None


def parse_spec(data: dict, source: str = "") -> SweepSpec:
    """A sweep file's mapping -> SweepSpec, or SpecError naming the bad key."""
    where = source or "sweep"
    unknown = set(data) - _KNOWN
    if unknown:
        raise SpecError(f"{where}: unknown key(s) {sorted(unknown)} (known: {sorted(_KNOWN)})")
    if "name" not in data or "kind" not in data:
        raise SpecError(f"{where}: needs 'name' and 'kind'")
    spec = SweepSpec(name=str(data["name"]), kind=_enum(SweepKind, data["kind"], f"{where}: kind"), source=source)
    spec.metric = str(data.get("metric", spec.metric))
    if spec.metric not in METRICS:
        raise SpecError(f"{where}: metric {spec.metric!r} is not one of {list(METRICS)}")
    spec.direction = _enum(Direction, data.get("direction", "minimize"), f"{where}: direction")
    spec.sampler = _enum(SamplerKind, data.get("sampler", "grid"), f"{where}: sampler")
    for key in ("table", "checkpoint", "cache_dir", "test_split", "description"):
        if data.get(key) is not None:
            setattr(spec, key, str(data[key]))
    spec.overrides = _listed(data, "overrides", str, where, [])
    spec.seeds = _listed(data, "seeds", int, where, [0])
    spec.splits = _listed(data, "splits", str, where, spec.splits)
    spec.takes = _listed(data, "takes", str, where, [])
    spec.seconds = _number(data.get("seconds", 0.0), float, f"{where}: seconds")
    spec.n_trials = _number(data["n_trials"], int, f"{where}: n_trials") if data.get("n_trials") is not None else None
    pruner = data.get("pruner") or {}
    if isinstance(pruner, str):
        pruner = {"kind": pruner}
    if not isinstance(pruner, dict):
        raise SpecError(f"{where}: pruner: want a kind (none, median) or {{kind, n_startup_trials, n_warmup_steps}}")
    spec.pruner = PrunerSpec(kind=_enum(PrunerKind, pruner.get("kind", "none"), f"{where}: pruner.kind"),
                             n_startup_trials=_number(pruner.get("n_startup_trials", 3), int,
                                                      f"{where}: pruner.n_startup_trials"),
                             n_warmup_steps=_number(pruner.get("n_warmup_steps", 1), int, f"{where}: pruner.n_warmup_steps"))
    space = data.get("space") or {}
    if not isinstance(space, dict):
        raise SpecError(f"{where}: space: want a mapping of axes, not a {type(space).__name__}")
    spec.space = _parse_space(space, spec.sampler, where)
    for item in spec.overrides + [o for axis in spec.space.values() if isinstance(axis, dict)
                                  for opts in axis.values() if isinstance(opts, list) for o in opts]:
        if "=" not in item:
            raise SpecError(f"{where}: override {item!r} is not key=value")
    spec.fit_in = _enum(FitIn, data.get("fit_in", "process"), f"{where}: fit_in")
    if spec.fit_in is FitIn.command and (spec.kind is not SweepKind.train or spec.pruner.kind is not PrunerKind.none):
        raise SpecError(f"{where}: fit_in: command runs a train sweep's fits as the fit command, which no pruner "
                        "can stop: use it with kind: train and no pruner")
    if spec.kind is SweepKind.evaluate and not spec.checkpoint:
        raise SpecError(f"{where}: an evaluate sweep needs 'checkpoint'")
    if spec.sampler is SamplerKind.tpe and spec.n_trials is None:
        raise SpecError(f"{where}: a tpe sweep needs n_trials")
    if SEED_PARAM in spec.space:
        raise SpecError(f"{where}: {SEED_PARAM!r} is not an axis; list the seeds under 'seeds'")
    return spec


def _number(value, kind: type, where: str):
    """``int``/``float`` of a scalar, or SpecError naming the key (``True``, ``[1]``, ``abc`` refused)."""
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise SpecError(f"{where}: {value!r} is not a number")
    try:
        number = kind(value)
    except ValueError:
        raise SpecError(f"{where}: {value!r} is not {'an integer' if kind is int else 'a number'}") from None
    if kind is int and isinstance(value, float) and value != number:
        raise SpecError(f"{where}: {value!r} is not an integer")
    return number


def _listed(data: dict, key: str, kind: type, where: str, default: list) -> list:
    """A list-valued key (``seeds: [0, 1]``) converted item by item, or SpecError naming it."""
    value = data.get(key)
    if value is None or value == []:
        return list(default)
    if not isinstance(value, list):
        raise SpecError(f"{where}: {key}: want a list ([a, b]), not {value!r}")
    if kind is int:
        return [_number(v, int, f"{where}: {key}") for v in value]
    if any(isinstance(v, (dict, list)) for v in value):
        raise SpecError(f"{where}: {key}: want plain values, not {value!r}")
    return [str(v) for v in value]


def _parse_space(space: dict, sampler: SamplerKind, where: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, axis in space.items():
        if sampler is SamplerKind.grid:
            if isinstance(axis, dict):  # named override sets
                out[key] = {str(label): [str(o) for o in (opts or [])] for label, opts in axis.items()}
            elif isinstance(axis, list) and axis:
                out[key] = list(axis)
            else:
                raise SpecError(f"{where}: grid axis {key!r} needs a list of values or {{label: [overrides]}}")
        else:
            if not isinstance(axis, dict):
                raise SpecError(f"{where}: tpe axis {key!r} needs {{low, high[, log, step, int]}} or {{choices}}")
            extra = set(axis) - {"low", "high", "log", "step", "int", "choices"}
            if extra:
                raise SpecError(f"{where}: tpe axis {key!r}: unknown key(s) {sorted(extra)}")
            if "choices" in axis:
                dist = Distribution(choices=[_grid_value(c) for c in axis["choices"]])
            elif "low" in axis and "high" in axis:
                dist = Distribution(low=float(axis["low"]), high=float(axis["high"]), log=bool(axis.get("log", False)),
                                    step=float(axis["step"]) if axis.get("step") is not None else None,
                                    integer=bool(axis.get("int", False)))
            else:
                raise SpecError(f"{where}: tpe axis {key!r} needs low and high, or choices")
            out[key] = dist
    return out


def load_spec(path: str | Path) -> SweepSpec:
    """``sweeps/NAME.yaml`` (or a bare NAME) -> SweepSpec."""
    path = Path(path)
    if not path.exists() and not path.suffix:
        path = SWEEP_DIR / f"{path}.yaml"
    if not path.exists():
        known = ", ".join(sorted(p.stem for p in SWEEP_DIR.glob("*.yaml")))
        raise SpecError(f"no sweep file {path} (known: {known})")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, UnicodeDecodeError) as err:
        raise SpecError(f"{path}: cannot read it as text: {getattr(err, 'strerror', None) or err}") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise SpecError(f"{path}: not valid YAML{where}: {getattr(err, 'problem', None) or err}") from None
    if not isinstance(data, dict):
        raise SpecError(f"{path}: a sweep file is a mapping (key: value lines), not a {type(data).__name__}")
    try:
        return parse_spec(data, source=str(path.resolve()))
    except SpecError:
        raise
    except (TypeError, ValueError, AttributeError) as err:  # a value of the wrong kind (seeds: abc, space: [1])
        raise SpecError(f"{path}: a value of the wrong type: {err}") from None
