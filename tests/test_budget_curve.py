"""The budget curve's records, tables, figure and CLI on run folders made here with known numbers.

The folders are what a budget run writes: the real ``config.yaml`` (``to_yaml`` of a loaded
config), ``budgets.jsonl`` and ``step_NNNNNN/metrics.json`` in ``test``'s schema. Every run has
one more step in its budget log than it has scored (a run in progress): those are skipped.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from had_lightning.cli import main
from had_lightning.config import load_config, to_yaml
from had_lightning.metrics import METRIC_KEYS
from had_lightning.sweeps import budget

GT_JITTER = 4.0
#: (method, seed) -> {step: (train_s, mpjpe cm, jitter 10² m/s³)}; each run also logs one step unscored.
RUNS = {
    ("had", 0): {512: (60.0, 3.0, 5.0), 1024: (150.0, 3.0, 6.0)},
    ("had", 1): {512: (120.0, 4.0, 5.4), 1024: (210.0, 3.0, 6.0)},
    ("agrol", 0): {512: (30.0, 4.0, 10.0), 1024: (60.0, 3.5, 9.0)},
    ("agrol", 1): {512: (30.0, 6.0, 12.0), 1024: (60.0, 3.5, 9.0)},
    ("avatarposer", 0): {512: (12.0, 7.0, 20.0)},
}
UNSCORED_STEP = 4096


def make_run(root: Path, method: str, seed: int, steps: dict[int, tuple[float, float, float]]) -> Path:
    run = root / f"{method}_s{seed}"
    run.mkdir(parents=True)
    (run / "config.yaml").write_text(to_yaml(load_config([], [f"method={method}", f"train.seed={seed}",
                                                               f"run_dir={run}"])))
    log = [{"step": step, "train_s": train_s} for step, (train_s, _, _) in steps.items()]
    log.append({"step": UNSCORED_STEP, "train_s": 999.0})
    (run / "budgets.jsonl").write_text("".join(json.dumps(r) + "\n" for r in log))
    for step, (_, mpjpe, jitter) in steps.items():
        row = {k: 1.0 for k in METRIC_KEYS} | {"mpjpe": mpjpe, "jitter": jitter, "gt_jitter": GT_JITTER}
        gt = {k: 0.0 for k in METRIC_KEYS} | {"jitter": GT_JITTER, "gt_jitter": GT_JITTER}
        folder = run / f"step_{step:06d}"
        folder.mkdir()
        (folder / "metrics.json").write_text(json.dumps({method: row, "mean pose": row, "GT": gt}))
    return run


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> list[Path]:
    root = tmp_path_factory.mktemp("budget")
    return [make_run(root, m, s, steps) for (m, s), steps in RUNS.items()]


def test_collect_reads_every_scored_step_and_skips_the_rest(runs):
    records = budget.collect(runs)
    assert len(records) == sum(len(steps) for steps in RUNS.values())
    assert UNSCORED_STEP not in {r["step"] for r in records}
    had = next(r for r in records if (r["run"], r["step"]) == ("had_s1", 512))
    assert (had["method"], had["seed"], had["train_s"], had["mpjpe"]) == ("had", 1, 120.0, 4.0)
    assert had["gt_jitter"] == GT_JITTER and had["excess_jitter"] == pytest.approx(5.4 - GT_JITTER)
    assert set(METRIC_KEYS) <= set(had)


def test_table_means_stds_and_ratios(runs):
    table = budget.summarize(budget.collect(runs))
    had = table.row("had", 512).stats
    assert (had["mpjpe"].mean, had["mpjpe"].std, had["mpjpe"].n) == pytest.approx((3.5, math.sqrt(0.5), 2))
    assert (had["excess_jitter"].mean, had["excess_jitter"].std) == pytest.approx((1.2, math.sqrt(0.08)))
    assert had["jitter"].mean == pytest.approx(5.2)
    assert (had["train_min"].mean, had["train_min"].std) == pytest.approx((1.5, math.sqrt(0.5)))  # 1 and 2 min
    agrol = table.row("agrol", 512).stats
    assert (agrol["mpjpe"].mean, agrol["mpjpe"].std) == pytest.approx((5.0, math.sqrt(2)))
    assert agrol["excess_jitter"].mean == pytest.approx(7.0)
    ap = table.row("avatarposer", 512).stats["mpjpe"]
    assert (ap.mean, ap.std, ap.n) == (7.0, None, 1)
    assert table.row("avatarposer", 1024) is None

    at_512, at_1024 = table.comparisons
    assert (at_512.step, at_512.mpjpe_ratio, at_512.excess_jitter_ratio, at_512.mpjpe_vs_avatarposer) == \
        pytest.approx((512, 3.5 / 5.0, 1.2 / 7.0, 3.5 / 7.0))
    assert at_512.mpjpe_target_met and at_512.excess_jitter_target_met
    assert (at_1024.mpjpe_ratio, at_1024.excess_jitter_ratio, at_1024.mpjpe_vs_avatarposer) == \
        pytest.approx((3.0 / 3.5, 2.0 / 5.0, None))
    assert at_1024.mpjpe_target_met is False and at_1024.excess_jitter_target_met is False

    text = table.to_markdown()
    assert "| HAD | 512 | 1.50 ± 0.71 | 3.50 ± 0.71 | 1.20 ± 0.28 | 5.20 ± 0.28 | 2 |" in text
    assert "| AvatarPoser | 512 | 0.20 | 7.00 | 16.00 | 20.00 | 1 |" in text
    assert "| 512 | 0.700 | met | 0.171 | met | 0.500 | 2/2/1 |" in text
    assert "| 1024 | 0.857 | not met | 0.400 | not met | – | 2/2/0 |" in text


def test_target_edges():
    at_target = budget.StepComparison(1, budget.MPJPE_RATIO_TARGET, budget.EXCESS_JITTER_RATIO_TARGET, None, "")
    assert at_target.mpjpe_target_met and at_target.excess_jitter_target_met  # "<=": the target itself is met
    missing = budget.StepComparison(1, None, None, None, "")
    assert missing.mpjpe_target_met is None and missing.excess_jitter_target_met is None


def test_cli_writes_csv_markdown_and_figure(runs, tmp_path, capsys):
    figure = tmp_path / "docs" / "budget_curve.png"
    assert main(["budget", "--runs", *map(str, runs), "--out", str(tmp_path / "out"), "--figure", str(figure)]) == 0
    printed = capsys.readouterr().out
    records = budget.collect(runs)
    markdown = budget.summarize(records).to_markdown()
    assert markdown in printed
    assert (tmp_path / "out" / "budget.md").read_text() == markdown + "\n"
    assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the CSV holds every record, read back as it was written (what the notebook shows)
    csv_path = tmp_path / "out" / "budget.csv"
    back = budget.records_from_csv(csv_path)
    assert len(back) == len(records) and budget.records_csv(back) == csv_path.read_text()
    for b, r in zip(back, records):
        assert b.keys() == r.keys() and all(b[k] == pytest.approx(r[k]) for k in r)
    assert budget.summarize(back).to_markdown() == markdown


def test_cli_error_when_nothing_is_scored(tmp_path, capsys):
    run = make_run(tmp_path, "had", 0, {})
    assert main(["budget", "--runs", str(run), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: no scored step in 1 run folder(s)") and err.count("\n") == 1
    assert not (tmp_path / "out").exists()
    assert main(["budget", "--runs", str(tmp_path / "nowhere"), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "no config.yaml" in err and err.count("\n") == 1
    broken = make_run(tmp_path / "broken", "had", 0, {512: (1.0, 3.0, 5.0)})
    (broken / "step_000512" / "metrics.json").write_text('{"had": {"mpjpe": 3.0')  # cut short by a kill
    assert main(["budget", "--runs", str(broken), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "step_000512/metrics.json" in err and err.count("\n") == 1


def test_equal_wall_clock_interpolates_each_method_between_its_own_budgets():
    from had_lightning.sweeps.budget import summarize

    def rec(method, step, minutes, mpjpe):
        return {"method": method, "seed": 0, "run": method, "step": step, "train_s": 60.0 * minutes,
                "mpjpe": mpjpe, "jitter": mpjpe + 5, "gt_jitter": 4.0, "excess_jitter": mpjpe + 1}

    table = summarize([rec("had", 512, 6.0, 6.0), rec("had", 1024, 12.0, 5.0),
                       rec("agrol", 512, 2.0, 7.0), rec("agrol", 1024, 4.0, 6.0), rec("agrol", 2048, 8.0, 4.0)])
    assert table.at_minutes("agrol", 6.0) == pytest.approx(5.0)  # halfway between 6.0 at 4 min and 4.0 at 8
    assert table.at_minutes("had", 9.0, "excess_jitter") == pytest.approx(6.5)
    assert table.at_minutes("agrol", 12.0) is None and table.at_minutes("had", 4.0) is None  # no extrapolation
    md = table.wall_clock_markdown()
    assert "| 6.00 | HAD 512 | 6.00 | 5.00 | 7.00 | 6.00 |" in md
    assert "| 12.00 | HAD 1024 | 5.00 | – | 6.00 | – |" in md


def scored_step(folder: Path, method: str, per_take: dict[str, float], sources: dict[str, str]) -> None:
    """A ``test --out`` folder in test's schema: metrics.json, metrics_by_source.json, per_take.json."""
    folder.mkdir(parents=True)
    row = lambda values: {k: 1.0 for k in METRIC_KEYS} | {"mpjpe": sum(values) / len(values), "jitter": 5.0}  # noqa: E731
    gt = {k: 0.0 for k in METRIC_KEYS} | {"jitter": GT_JITTER}
    (folder / "metrics.json").write_text(json.dumps({method: row(list(per_take.values())), "GT": gt}))
    groups = {s: [v for t, v in per_take.items() if sources[t] == s] for s in sorted(set(sources.values()))}
    (folder / "metrics_by_source.json").write_text(json.dumps({s: {method: row(v), "GT": gt} for s, v in groups.items()}))
    (folder / "per_take.json").write_text(json.dumps({
        "version": 1, "sources": sources,
        "methods": {method: {t: {"mpjpe": v, "jitter": 5.0 + v} for t, v in per_take.items()}}}))


def test_scores_kept_elsewhere_give_per_source_columns_and_paired_intervals(tmp_path, capsys):
    """A run scored into another folder (RUN=SCORES), MPJPE per source from metrics_by_source.json,
    and HAD − each baseline at each step over the same takes: here HAD is 1 cm better on every
    take of one source and 1 cm worse on the other, so pooled it is level."""
    sources = {f"a/{i}": "a" for i in range(6)} | {f"b/{i}": "b" for i in range(6)}
    base = {t: 3.0 + 0.1 * i for i, t in enumerate(sources)}
    items = []
    for method, shift in (("had", {"a": -1.0, "b": +1.0}), ("agrol", {"a": 0.0, "b": 0.0})):
        run = make_run(tmp_path / "runs", method, 0, {})
        (run / "budgets.jsonl").write_text(json.dumps({"step": 512, "train_s": 60.0}) + "\n")
        scores = tmp_path / "results" / method
        scored_step(scores / "step_000512", method, {t: v + shift[sources[t]] for t, v in base.items()}, sources)
        items.append(f"{run}={scores}")
    records = budget.collect(items)
    had = next(r for r in records if r["method"] == "had")
    assert had["mpjpe@a"] == pytest.approx(sum(base[f"a/{i}"] for i in range(6)) / 6 - 1.0)
    assert had["table"] == str(tmp_path / "results" / "had" / "step_000512")
    assert budget.sources(records) == ["a", "b"]
    paired = {p.source: p.results["mpjpe"] for p in budget.paired_at_steps(records)}
    assert set(paired) == {"all", "a", "b"}
    assert (paired["a"].difference, paired["a"].verdict.value) == (pytest.approx(-1.0), "holds")
    assert (paired["b"].difference, paired["b"].verdict.value) == (pytest.approx(1.0), "reversed")
    assert paired["all"].difference == pytest.approx(0.0, abs=1e-9) and paired["all"].verdict.value == "unresolved"
    assert paired["a"].takes == 6 and paired["all"].takes == 12
    assert main(["budget", "--runs", *items, "--out", str(tmp_path / "out")]) == 0
    text = (tmp_path / "out" / "budget.md").read_text()
    assert "MPJPE a (cm)" in text.splitlines()[2] and "| 512 | AGRoL | a (6) | -1.00 [" in text
    back = budget.records_from_csv(tmp_path / "out" / "budget.csv")  # the notebook's records pair alike
    assert [p.results["mpjpe"].difference for p in budget.paired_at_steps(back)] == \
        pytest.approx([p.results["mpjpe"].difference for p in budget.paired_at_steps(records)])


def test_cooled_fits_are_points_of_their_own(runs, tmp_path):
    """A cooldown branch (train.optim.cooldown_steps > 0) is an annealed budget point: its last
    step from its budget log, or, for one made before fits logged it, from train.max_steps
    without a train time; its table may be SCORES itself."""
    old = tmp_path / "had_s0_cool_000512"
    old.mkdir()
    (old / "config.yaml").write_text(to_yaml(load_config([], ["train.seed=0", "train.max_steps=589",
                                                              "train.optim.cooldown_steps=77", f"run_dir={old}"])))
    scores = tmp_path / "scores" / "cool_000512"
    scores.mkdir(parents=True)
    row = {k: 1.0 for k in METRIC_KEYS} | {"mpjpe": 2.5, "jitter": 4.5}
    (scores / "metrics.json").write_text(json.dumps({"had": row, "GT": {"jitter": GT_JITTER}}))
    records = budget.collect([*runs, f"{old}={scores}"])
    cooled = next(r for r in records if r["run"] == old.name)
    assert (cooled["step"], cooled["train_s"], cooled["cooled"], cooled["mpjpe"]) == (589, None, 1.0, 2.5)
    assert all(r["cooled"] == 0.0 for r in records if r is not cooled)
    table = budget.summarize(records)
    assert table.row("had", 589).cooled and not table.row("had", 512).cooled
    assert "| HAD | 589 (cooled) | – | 2.50 | 0.50 | 4.50 | 1 |" in table.to_markdown()
    back = budget.records_from_csv(budget.write(records, tmp_path / "out")[0])  # and the figure draws it
    assert budget.summarize(back).to_markdown() == table.to_markdown()
