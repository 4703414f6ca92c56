"""Figures for the table notebooks: ours beside the paper's, from a ``PaperTable``."""

from __future__ import annotations

from . import paper
from .tables import PaperTable


def _axes(ncols: int, width: float = 4.5):
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(width * ncols, 3.6), squeeze=False)
    return fig, axes[0]


def _label(table: PaperTable, metric: str) -> str:
    name, unit = paper.METRICS[metric]
    return f"{name} ({unit})"


def jitter_vs_mpjpe(table: PaperTable):
    """Table 2: each ablation row as a point (MPJPE, jitter), ours and the paper's side by side."""
    fig, (ours_ax, paper_ax) = _axes(2)
    for ax, source in ((ours_ax, "ours"), (paper_ax, "paper")):
        for i, row in enumerate(table.rows):  # one colour per row in both panels
            if source == "ours":
                x, y = row.ours.get("mpjpe"), row.ours.get("jitter")
                if x is None or y is None:
                    continue
                ax.errorbar(x.mean, y.mean, xerr=x.std or 0, yerr=y.std or 0, fmt="o", capsize=2, color=f"C{i}")
                ax.annotate(row.label, (x.mean, y.mean), fontsize=7, xytext=(3, 3), textcoords="offset points")
            else:
                ax.plot(row.paper["mpjpe"], row.paper["jitter"], "s", color=f"C{i}")
                ax.annotate(row.label, (row.paper["mpjpe"], row.paper["jitter"]), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
        ax.set(xlabel=_label(table, "mpjpe"), ylabel=_label(table, "jitter"), title=source)
    fig.tight_layout()
    return fig


def metrics_vs_steps(table: PaperTable, share: str = "25%"):
    """Table 4: each metric against R (log axis) at one PMR share, ours with ± seeds, the paper's
    dashed. Rows measured on a subset of takes (``0.25/1000/4-take subset``) are a series of
    their own: their numbers are not comparable with the whole splits'."""
    at_share = [r for r in table.rows if r.marks.get("PMR") == share]
    subset_of = lambda r: "/".join(r.key.split("/")[2:])  # noqa: E731  ("" for the whole splits)
    series = {}
    for r in at_share:
        series.setdefault(subset_of(r), {})[int(r.marks["R"])] = r
    whole = sorted(series.get("", {}).items())
    fig, axes = _axes(len(table.metrics), width=3.4)
    for ax, metric in zip(axes, table.metrics):
        steps = sorted({s for rows in series.values() for s in rows})
        for subset, rows in sorted(series.items()):
            ours = [(s, r.ours.get(metric)) for s, r in sorted(rows.items()) if r.ours.get(metric) is not None]
            if ours:
                ax.errorbar([s for s, _ in ours], [v.mean for _, v in ours], yerr=[v.std or 0 for _, v in ours],
                            marker="o" if not subset else "^", capsize=2, label="ours" + (f" ({subset})" if subset else ""))
        paper = [(s, r.paper.get(metric)) for s, r in whole if r.paper.get(metric) is not None]
        if paper:
            ax.plot([s for s, _ in paper], [v for _, v in paper], "s--", label="paper")
        ax.set(xscale="log", xlabel="sampling steps R", ylabel=_label(table, metric), xticks=steps)
        ax.set_xticklabels([str(s) for s in steps])
        ax.legend(fontsize=7)
    fig.suptitle(f"HAD at {share} PMR")
    fig.tight_layout()
    return fig


def grouped_bars(table: PaperTable, metrics: tuple[str, ...] | None = None):
    """Tables 1, 3 and 5: one bar group per row, ours and the paper's, per metric."""
    import numpy as np

    metrics = metrics or table.metrics
    fig, axes = _axes(len(metrics), width=3.6)
    labels = [r.label + (f" ({r.marks.get('test on')})" if r.marks.get("test on") else "") for r in table.rows]
    x = np.arange(len(table.rows))
    for ax, metric in zip(axes, metrics):
        ours = [r.ours.get(metric) for r in table.rows]
        ax.bar(x - 0.2, [s.mean if s else np.nan for s in ours], 0.4, yerr=[(s.std or 0) if s else 0 for s in ours],
               capsize=2, label="ours")
        ax.bar(x + 0.2, [r.paper.get(metric) if r.paper.get(metric) is not None else np.nan for r in table.rows], 0.4,
               label="paper")
        ax.set_xticks(x)
        ax.set_xticklabels(labels, rotation=60, ha="right", fontsize=7)
        ax.set_ylabel(_label(table, metric))
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
