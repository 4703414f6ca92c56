"""One trial: the sweep's overrides -> ``fit`` and/or ``test``, exactly as the commands run them.

A trial runs one config per seed. Each run gets a folder under the sweep's root
(``runs/sweeps/NAME/<row>-seed<S>-<hash>``) holding what ``fit``/``test`` write and a
``trial.json`` record (row, seed, overrides, the commands that redo it by hand, the
metrics per split). The same record goes into the trial's ``records`` user attribute, so
the tables can be built from the study or from the folders alike, and each metric is also
a user attribute of its own (``val/mpjpe``, ``test/jitter``, ...: optuna-dashboard's columns).

- ``train``: ``fit(load_config([], overrides + [run_dir=…]))`` (with ``fit_in: command``
  the ``fit`` command in a child process instead: its two DDP processes, no pruning), then
  ``test`` of its best checkpoint on ``test_split``. The objective is the val metric at the best
  checkpoint (``val_history.jsonl``), never the test one. A killed trial's retry has
  the same params, so the same folder (:func:`spec.run_slug`), and its ``fit`` resumes
  from that folder's ``last.ckpt`` as a re-run ``fit`` does.
- ``evaluate``: ``test(checkpoint, split, overrides=[sampler.*…])`` on each of
  ``splits``, no training. The method scored is the sampler plan (``had``,
  ``pmr_only``, ``amr_only``: Table 3's rows); the objective is the first split's.
- ``synthetic``: no model, a value made from the overrides after ``seconds`` of sleep
  (tests of storages and workers); it reports three made-up "validations" to the trial.
"""

from __future__ import annotations

import json
import math
import os
import shlex
import socket
import time
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import optuna

from .kept import keep
from .report import metric_attrs
from .spec import SEED_PARAM, Distribution, FitIn, SamplerKind, SweepKind, SweepSpec, run_slug

#: The sampler plans an evaluate trial can score, by ``sampler.phases`` value (PhasePlan).
PLAN_METHODS = ("had", "pmr_only", "amr_only")
RECORD_FILE = "trial.json"


def cli_command(*args: str) -> str:
    return shlex.join(["python", "-m", "had_lightning", *args])


def suggest(trial: optuna.Trial, spec: SweepSpec) -> dict[str, Any]:
    """The trial's params: every axis (and, on a grid, the seed)."""
    params: dict[str, Any] = {}
    for key, axis in spec.space.items():
        if spec.sampler is SamplerKind.grid:
            params[key] = trial.suggest_categorical(key, spec.grid()[key])
        elif isinstance(axis, Distribution) and axis.choices is not None:
            params[key] = trial.suggest_categorical(key, axis.choices)
        elif isinstance(axis, Distribution) and axis.integer:
            params[key] = trial.suggest_int(key, int(axis.low), int(axis.high), log=axis.log,
                                            step=int(axis.step or 1))
        else:
            params[key] = trial.suggest_float(key, axis.low, axis.high, log=axis.log, step=axis.step)
    if spec.sampler is SamplerKind.grid:
        params[SEED_PARAM] = trial.suggest_categorical(SEED_PARAM, spec.seeds)
    return params


@dataclass
class RunRecord:
    """One (row, seed) run of a trial: what the tables read."""

    sweep: str
    table: str
    row: str
    seed: int
    params: dict[str, Any]
    overrides: list[str]  # seed included
    folder: str
    commands: list[str]
    method: str
    value: float  # the objective's metric on the first split (val)
    metrics: dict[str, dict[str, dict[str, float]]]  # split -> method -> metric -> value
    sampler: dict[str, Any]  # the effective sampler config (steps, pmr_share, phases)
    seconds: float
    takes: list[str]  # evaluate: the subset of val/test takes scored ([]: the whole splits)

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def grid_twin(trial: optuna.Trial) -> int | None:
    """The number of an earlier trial running or done on ``trial``'s grid point, if any.

    Workers decide to start a trial from the study's progress and GridSampler then picks a
    point no trial holds; two workers doing so at the same moment can get the same point.
    The later one (higher number) gives way; a retry (whose original failed) does not.
    """
    trials = trial.study.get_trials(deepcopy=False)
    mine = next(t for t in trials if t.number == trial.number)
    grid_id = mine.system_attrs.get("grid_id")
    if grid_id is None:
        return None
    live = (optuna.trial.TrialState.RUNNING, optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    twins = [t.number for t in trials if t.number < trial.number and t.system_attrs.get("grid_id") == grid_id
             and t.state in live and "duplicate_of" not in t.user_attrs]
    return twins[0] if twins else None


class Objective:
    """``objective(trial) -> float`` for ``study.optimize``."""

    def __init__(self, spec: SweepSpec, root: str | Path, extra_overrides: list[str] = (),
                 keep_root: str | Path | None = None) -> None:
        self.spec = spec
        self.root = Path(root)
        self.extra = list(extra_overrides)
        self.keep_root = Path(keep_root) if keep_root is not None else None  # sweep --keep (kept.py)

    def __call__(self, trial: optuna.Trial) -> float:
        spec = self.spec
        params = suggest(trial, spec)
        trial.set_user_attr("worker", {"host": socket.gethostname(), "pid": os.getpid()})
        twin = grid_twin(trial) if spec.sampler is SamplerKind.grid else None
        if twin is not None:  # two workers started the same grid point at once: it is run once
            trial.set_user_attr("duplicate_of", twin)
            raise optuna.TrialPruned(f"trial #{twin} runs this grid point")
        seeds = [params.pop(SEED_PARAM)] if spec.sampler is SamplerKind.grid else list(spec.seeds)
        row = spec.row_label(params)
        overrides = spec.overrides_for(params, self.extra)
        trial.set_user_attr("row", row)
        records = []
        for i, seed in enumerate(seeds):
            run_overrides = overrides + [f"{spec.seed_key}={seed}"]
            folder = self.root / run_slug(row, seed, run_overrides + self.identity())
            # Pruning watches the first seed's validations only (later seeds would restart the curve).
            record = self.run(trial if i == 0 else None, row, seed, params, run_overrides, folder)
            records.append(record)
            if self.keep_root is not None:  # committed beside the tables: survives the end of runs/
                keep([record.to_dict()], self.keep_root)
            trial.set_user_attr("records", [r.to_dict() for r in records])
            for key, value in metric_attrs([r.to_dict() for r in records]).items():
                trial.set_user_attr(key, value)
            print(f"[{trial.study.study_name} #{trial.number}] {row} seed {seed}: {spec.metric} = {record.value:.4g}"
                  f"  (redo: {' && '.join(record.commands)})", flush=True)
        return math.fsum(r.value for r in records) / len(records)

    def identity(self) -> list[str]:
        """What else makes a run folder's result: for an evaluation, the checkpoint's weights."""
        if self.spec.kind is SweepKind.evaluate:
            return [f"checkpoint={checkpoint_stamp(resolve(self.spec.checkpoint))}"]
        return []

    def run(self, trial: optuna.Trial | None, row: str, seed: int, params: dict, overrides: list[str],
            folder: Path) -> RunRecord:
        folder.mkdir(parents=True, exist_ok=True)
        start = time.time()
        kind = self.spec.kind
        if kind is SweepKind.train:
            method, value, metrics, sampler, commands = self._train(trial, overrides, folder)
        elif kind is SweepKind.evaluate:
            method, value, metrics, sampler, commands = self._evaluate(overrides, folder)
        else:
            method, value, metrics, sampler, commands = self._synthetic(trial, overrides, folder)
        record = RunRecord(sweep=self.spec.name, table=self.spec.table, row=row, seed=seed, params=params,
                           overrides=overrides, folder=str(folder), commands=commands, method=method, value=value,
                           metrics=metrics, sampler=sampler, seconds=round(time.time() - start, 2),
                           takes=list(self.spec.takes) if kind is SweepKind.evaluate else [])
        (folder / RECORD_FILE).write_text(json.dumps(record.to_dict(), indent=1, allow_nan=False))
        return record

    # ---- train: fit, then test the best checkpoint -----------------------------------
    def _train(self, trial, overrides: list[str], folder: Path):
        from ..config import load_config, to_container
        from ..training.run import fit, test
        from .pruning import OptunaPruning

        spec = self.spec
        overrides = overrides + [f"run_dir={folder}"]
        cfg = load_config([], overrides)
        method = cfg.method.value  # the run's primary method (HAD for the pair)
        callbacks = []
        if trial is not None and spec.pruner.kind.value != "none":
            callbacks.append(OptunaPruning(trial, f"val/{method}/{spec.metric}"))
        if spec.fit_in is FitIn.command:  # the fit command itself, in a child process (FitIn)
            fit_command(overrides)
        else:
            fit(cfg, callbacks=callbacks)
        val = best_validation(folder, method)
        ckpt = folder / "checkpoints" / "best.ckpt"
        out = folder / spec.test_split
        tested = test(ckpt, split=spec.test_split, out_dir=out, methods=[method])
        metrics = {"val": {method: val}, spec.test_split: _keep(tested, method)}
        commands = [cli_command("fit", *overrides),
                    cli_command("test", "--ckpt", str(ckpt), "--split", spec.test_split, "--out", str(out),
                                "--method", method)]
        return method, val[spec.metric], metrics, to_container(cfg)["sampler"], commands

    # ---- evaluate: test a checkpoint under sampler overrides -------------------------
    def _evaluate(self, overrides: list[str], folder: Path):
        from ..config import to_container
        from ..training.run import test, with_eval_overrides

        from ..training.run import _usable_cache
        from .subset import subset_cache

        spec = self.spec
        ckpt = resolve(spec.checkpoint)
        trained = checkpoint_config(ckpt)
        cfg = with_eval_overrides(trained, overrides)
        method = cfg.sampler.phases.value
        if method not in PLAN_METHODS:
            raise ValueError(f"an evaluate sweep scores HAD's sampler plans {PLAN_METHODS}, not {method!r}")
        cache = resolve(spec.cache_dir) if spec.cache_dir else None
        if spec.takes:
            cache = subset_cache(cache or _usable_cache(None, trained), self.root / "subset_cache", spec.takes)
        metrics, commands = {}, []
        for split in spec.splits:
            out = folder / split
            args = ["test", "--ckpt", str(ckpt), "--split", split, "--out", str(out), "--method", method]
            if cache is not None:
                args += ["--cache", str(cache)]
            tested = test(ckpt, cache_dir=str(cache) if cache is not None else None, split=split,
                          out_dir=out, methods=[method], overrides=overrides)
            metrics[split] = _keep(tested, method)
            commands.append(cli_command(*args, *overrides))
        value = metrics[spec.splits[0]][method][spec.metric]
        return method, value, metrics, to_container(cfg)["sampler"], commands

    # ---- synthetic: no model ---------------------------------------------------------
    def _synthetic(self, trial, overrides: list[str], folder: Path):
        from .paper import METRICS

        deadline = time.time() + self.spec.seconds
        while time.time() < deadline:  # short sleeps: a kill lands mid-trial, heartbeats keep going
            time.sleep(0.05)
        base = zlib.crc32(json.dumps(overrides).encode()) / 2**32
        values = {key: round(1.0 + base + i / 10, 6) for i, key in enumerate(METRICS)}
        # Named like the run it stands in for, so the tables can be built from it too.
        named = [o.split("=", 1)[1] for o in overrides if o.startswith(("sampler.phases=", "method="))]
        method = named[-1] if named else "synthetic"
        sampler = {k: v for k, v in (o.removeprefix("sampler.").split("=", 1) for o in overrides
                                     if o.startswith("sampler."))}
        metrics = {split: {method: values, "GT": {"jitter": values["jitter"]}} for split in self.spec.splits}
        if trial is not None:  # falling "validations", as a training trial reports them
            for step in range(3):
                trial.report(values[self.spec.metric] * (1 + 0.5 / (step + 1)), step=step)
        return method, values[self.spec.metric], metrics, sampler, [f"(synthetic) {' '.join(overrides)}"]


def fit_command(overrides: list[str]) -> None:
    """``python -m had_lightning fit OVERRIDES`` in a child process, its output this one's;
    RuntimeError when it fails (the trial fails and is retried, resuming its run folder)."""
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "had_lightning", "fit", *overrides], check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{cli_command('fit', *overrides)} exited with {done.returncode}")


def _keep(tested: dict[str, dict[str, float]], method: str) -> dict[str, dict[str, float]]:
    """The method's metrics and the GT row (its jitter is the reference the tables show)."""
    return {name: tested[name] for name in (method, "GT") if name in tested}


def best_validation(run_dir: Path, method: str) -> dict[str, float]:
    """The val metrics of ``method`` at the validation with its lowest MPJPE (what
    ``best.ckpt`` holds: ModelCheckpoint monitors ``val/<method>/mpjpe``)."""
    lines = (Path(run_dir) / "val_history.jsonl").read_text().splitlines()
    records = [json.loads(line)[method] for line in lines if line.strip()]
    if not records:
        raise ValueError(f"{run_dir}: no validation was logged")
    return min(records, key=lambda r: (math.isnan(r["mpjpe"]), r["mpjpe"]))


def resolve(path: str | Path) -> Path:
    """A sweep file's relative path is relative to the repository (as the defaults are)."""
    from ..roots import REPO_ROOT

    path = Path(path)
    return path if path.is_absolute() or path.exists() else REPO_ROOT / path


def checkpoint_stamp(ckpt: Path) -> str:
    """A short hash of a checkpoint's weights: which trained network a study scored (the
    same weights saved with or without optimiser state give the same stamp)."""
    import torch

    from ..training.scored import weights_stamp

    if not ckpt.exists():
        raise FileNotFoundError(f"no checkpoint at {ckpt}")
    return weights_stamp(torch.load(ckpt, map_location="cpu", weights_only=True)["state_dict"])


def checkpoint_config(ckpt: Path):
    """The ExperimentConfig a checkpoint was trained with (without building its networks)."""
    import torch

    from ..config import from_container

    if not ckpt.exists():
        raise FileNotFoundError(f"no checkpoint at {ckpt}")
    data = torch.load(ckpt, map_location="cpu", weights_only=True)
    return from_container(data["hyper_parameters"]["config"])
