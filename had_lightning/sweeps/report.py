"""What a sweep shows while and after it runs: a progress line, per-metric trial attributes,
and Optuna's own figures.

- :class:`Progress` / :func:`progress`: where a study stands against its spec (``launch``
  works until nothing is left; it imports them from here, this module imports no ``launch``);
- :func:`progress_line` after every trial: ``trials done / needed``, how many run
  elsewhere or wait for a retry, and the best trial so far (its value and row);
- :func:`metric_attrs`: each metric of a trial as a user attribute of its own
  (``val/mpjpe``, ``test/jitter``, ...: the trial method's, mean over its seeds), so
  optuna-dashboard shows them as columns beside the objective;
- :func:`write_figures`: optimisation history, parameter importances, parallel coordinates
  and intermediate values (``optuna.visualization.matplotlib``) as PNGs in ``ROOT/plots/``,
  written by ``sweep`` at its end (a grid or a TPE search). A figure Optuna cannot draw yet (importances
  before two finished trials, intermediate values without pruning reports) is skipped.
"""

from __future__ import annotations

import math
import warnings
from pathlib import Path
from dataclasses import dataclass

import optuna
from optuna.trial import TrialState

from .spec import SamplerKind, SweepSpec

#: File name -> the optuna.visualization.matplotlib function that draws it.
FIGURES = {"optimization_history.png": "plot_optimization_history",
           "param_importances.png": "plot_param_importances",
           "parallel_coordinate.png": "plot_parallel_coordinate",
           "intermediate_values.png": "plot_intermediate_values"}


def best_so_far(study: optuna.Study) -> optuna.trial.FrozenTrial | None:
    """The best COMPLETE trial (None before the first), by the study's direction."""
    done = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
            if t.value is not None and not math.isnan(t.value)]
    if not done:
        return None
    sign = 1.0 if study.direction is optuna.study.StudyDirection.MINIMIZE else -1.0
    return min(done, key=lambda t: sign * t.value)


@dataclass
class Progress:
    """Where a study stands against what its spec needs (``launch`` works until ``left`` is 0)."""

    needed: int  # trials (grid points) the study must finish
    done: int  # finished for good: COMPLETE, PRUNED, or FAIL with no retry queued
    running: int
    waiting: int  # queued retries

    @property
    def left(self) -> int:
        return max(self.needed - self.done, 0) + self.waiting

    @property
    def startable(self) -> int:
        return max(self.needed - self.done - self.running, 0) + self.waiting


def progress(study: optuna.Study, spec: SweepSpec, n_trials: int | None = None) -> Progress:
    trials = study.get_trials(deepcopy=False)
    retried = {n for t in trials for n in t.system_attrs.get("retry_history", [])}
    finished = [t for t in trials if t.state in (TrialState.COMPLETE, TrialState.PRUNED)
                or (t.state is TrialState.FAIL and t.number not in retried)]
    running = [t for t in trials if t.state is TrialState.RUNNING]
    waiting = sum(t.state is TrialState.WAITING for t in trials)
    needed = n_trials if n_trials is not None else spec.total_trials()
    if spec.sampler is SamplerKind.grid:
        needed = min(needed, spec.grid_size())
        done = len({t.system_attrs.get("grid_id", ("trial", t.number)) for t in finished})
        live = {t.system_attrs.get("grid_id") for t in running} - {t.system_attrs.get("grid_id") for t in finished}
        return Progress(needed, done, len(live), waiting)
    return Progress(needed, len(finished), len(running), waiting)


def progress_line(study: optuna.Study, spec: SweepSpec, state: Progress) -> str:
    """``[NAME] 3/6 trials done, 1 running, best mpjpe 12.34 (#2 had)``."""
    parts = [f"[{study.study_name}] {min(state.done, state.needed)}/{state.needed} trials done"]
    if state.running:
        parts.append(f"{state.running} running")
    if state.waiting:
        parts.append(f"{state.waiting} queued for a retry")
    best = best_so_far(study)
    if best is None:
        return ", ".join(parts) + ", no trial finished yet"
    row = best.user_attrs.get("row")
    return ", ".join(parts) + f", best {spec.metric} {best.value:.4g} (trial #{best.number}" + \
        (f", {row})" if row else ")")


def metric_attrs(records: list[dict]) -> dict[str, float]:
    """``{"<split>/<metric>": mean over the records}`` of each record's own method."""
    sums: dict[str, list[float]] = {}
    for record in records:
        for split, methods in record["metrics"].items():
            for metric, value in methods.get(record["method"], {}).items():
                sums.setdefault(f"{split}/{metric}", []).append(float(value))
    return {key: math.fsum(values) / len(values) for key, values in sums.items()}


def write_figures(study: optuna.Study, folder: str | Path) -> list[Path]:
    """Optuna's figures of ``study`` as PNGs in ``folder`` (module doc); returns those written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from optuna.visualization import matplotlib as ovm

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    finished = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED))
    written = []
    for name, function in FIGURES.items():
        if name == "param_importances.png" and sum(t.state is TrialState.COMPLETE for t in finished) < 2:
            continue  # importances need two finished trials
        if name == "intermediate_values.png" and not any(t.intermediate_values for t in finished):
            continue  # no trial reported a validation (no pruner)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "experimental" notes of optuna.visualization.matplotlib
            try:
                ax = getattr(ovm, function)(study)
            except (ValueError, RuntimeError):  # e.g. every trial has the same params: no importance
                continue
        fig = ax.figure if hasattr(ax, "figure") else ax.flat[0].figure
        fig.set_size_inches(7, 4.5)
        fig.tight_layout()
        fig.savefig(folder / name, dpi=110)
        plt.close(fig)
        written.append(folder / name)
    return written
