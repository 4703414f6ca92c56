"""Paired statistics (``evaluation.paired``): intervals that pair takes, cover, and widen with seeds."""

from __future__ import annotations

import json

import numpy as np
import pytest

from had_lightning.cli import main as cli_main
from had_lightning.evaluation.paired import Verdict, by_source, compare, paired_bootstrap, source_of


def test_a_constant_difference_has_a_zero_width_interval():
    b = np.linspace(3.0, 9.0, 40)
    result = paired_bootstrap(b + 0.5, b, replicates=2000)
    assert result.difference == pytest.approx(0.5)
    assert result.low == pytest.approx(0.5) and result.high == pytest.approx(0.5)
    assert result.verdict is Verdict.reversed  # A is higher: the claim "A lower" is reversed
    assert paired_bootstrap(b - 0.5, b, replicates=2000).verdict is Verdict.holds


def test_pairing_removes_the_spread_between_takes():
    """Takes differ by metres, the methods by a consistent 0.1: paired, that is resolved;
    an unpaired bootstrap (each method's takes resampled on their own) could not see it."""
    rng = np.random.default_rng(1)
    take_level = rng.uniform(2.0, 20.0, size=60)  # hard and easy takes
    a = take_level - 0.1 + rng.normal(0, 0.05, 60)
    b = take_level + rng.normal(0, 0.05, 60)
    paired = paired_bootstrap(a, b, replicates=4000)
    assert paired.verdict is Verdict.holds
    assert paired.high - paired.low < 0.06
    ia, ib = rng.integers(0, 60, (4000, 60)), rng.integers(0, 60, (4000, 60))
    unpaired = a[ia].mean(1) - b[ib].mean(1)
    lo, hi = np.quantile(unpaired, [0.025, 0.975])
    assert lo < 0 < hi and (hi - lo) > 20 * (paired.high - paired.low)


def test_no_difference_is_unresolved_about_95_percent_of_the_time():
    rng = np.random.default_rng(7)
    unresolved = 0
    trials = 300
    for i in range(trials):
        base = rng.uniform(2, 10, 50)
        a, b = base + rng.normal(0, 1, 50), base + rng.normal(0, 1, 50)
        unresolved += paired_bootstrap(a, b, replicates=1000, seed=i).verdict is Verdict.unresolved
    assert 0.90 <= unresolved / trials <= 0.99, unresolved / trials


def test_seeds_that_disagree_widen_the_interval():
    rng = np.random.default_rng(3)
    base = rng.uniform(2, 10, 80)
    b = base + rng.normal(0, 0.2, 80)
    a_one = base - 0.3 + rng.normal(0, 0.2, 80)
    steady = np.stack([a_one, a_one + rng.normal(0, 0.01, 80)])
    shaky = np.stack([a_one - 0.4, a_one + 0.4])  # two trainings 0.8 apart, same mean
    r_steady, r_shaky = paired_bootstrap(steady, b[None], replicates=4000), paired_bootstrap(shaky, b[None], replicates=4000)
    assert r_steady.seeds == (2, 1)
    assert r_steady.difference == pytest.approx(r_shaky.difference, abs=0.01)
    assert (r_shaky.high - r_shaky.low) > 3 * (r_steady.high - r_steady.low)
    assert r_steady.verdict is Verdict.holds and r_shaky.verdict is Verdict.unresolved


def test_compare_pairs_by_take_name_and_uses_only_shared_takes():
    a = [{"cmu/x": {"mpjpe": 1.0}, "cmu/y": {"mpjpe": 2.0}, "bandai2/z": {"mpjpe": 3.0}}]
    b = [{"bandai2/z": {"mpjpe": 4.0}, "cmu/y": {"mpjpe": 3.0}, "cmu/extra": {"mpjpe": 0.0}}]  # other order
    result = compare(a, b, "mpjpe", replicates=500)
    assert result.takes == 2 and result.difference == pytest.approx(-1.0)
    assert result.verdict is Verdict.holds
    with pytest.raises(ValueError, match="share no scored take"):
        compare(a, [{"other": {"mpjpe": 1.0}}], "mpjpe")


def test_mismatched_or_tiny_inputs_are_refused():
    with pytest.raises(ValueError, match="same takes"):
        paired_bootstrap(np.zeros(5), np.zeros(6))
    with pytest.raises(ValueError, match="at least 2 takes"):
        paired_bootstrap(np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="finite"):
        paired_bootstrap(np.array([1.0, np.nan]), np.zeros(2))


def test_sources_from_the_manifest_or_the_take_name():
    takes = ["cmu/bvh/mb/02_01", "bandai2/data/dataset-2_walk_001", "cmu/asfamc/86_01", "mine/take"]
    assert source_of("cmu/bvh/mb/02_01") == "cmu"
    assert source_of("mine/take", {"mine/take": "studio_b"}) == "studio_b"
    assert by_source(takes) == {"cmu": ["cmu/bvh/mb/02_01", "cmu/asfamc/86_01"],
                                "bandai2": ["bandai2/data/dataset-2_walk_001"], "mine": ["mine/take"]}


def test_motion_types_from_a_bandai_clips_content_or_a_takes_folder(tmp_path, capsys):
    from had_lightning.evaluation.motion_type import by_motion, motion_type
    from had_lightning.sweeps.compare import comparisons, read_side

    assert motion_type("bandai2/data/dataset-2_raise-up-both-hands_active_093") == "bandai2: raise-up-both-hands"
    assert motion_type("bandai2/data/dataset-2_walk-turn-left_normal_001") == "bandai2: walk-turn-left"
    assert motion_type("cmu/bvh/daz/salsa/05") == "cmu: salsa"
    assert motion_type("cmu/asfamc/01/01_14") == "cmu: 01"  # a CMU subject's folder
    assert motion_type("mine/take", {"mine/take": "studio_b"}) == "studio_b"
    takes = ["cmu/bvh/daz/salsa/05", "cmu/bvh/daz/indian/13", "cmu/bvh/daz/salsa/10"]
    assert by_motion(takes) == {"cmu: indian": ["cmu/bvh/daz/indian/13"],
                                "cmu: salsa": ["cmu/bvh/daz/salsa/05", "cmu/bvh/daz/salsa/10"]}
    # compare --by motion: a row per motion type of 2+ takes (here the t00-t03 / t04-t07 halves) and the pool
    a = _run(tmp_path / "a", {"had": {"mpjpe": [1.0, 1.1, 1.2, 1.3, 5.0, 5.1, 5.2, 5.3]}})
    b = _run(tmp_path / "b", {"agrol": {"mpjpe": [2.0, 2.1, 2.2, 2.3, 4.0, 4.1, 4.2, 4.3]}})
    for side in (a, b):
        record = json.loads((side / "per_take.json").read_text())
        for method in record["methods"].values():
            renamed = {f"cmu/{'walk' if int(t[-2:]) < 4 else 'run'}/{t[-3:]}": v for t, v in method.items()}
            method.clear()
            method.update(renamed)
        (side / "per_take.json").write_text(json.dumps(record))
    rows = comparisons(read_side([str(a)]), read_side([str(b)]), ("mpjpe",), replicates=500, by="motion")
    found = {group: (round(diff, 6), r.verdict.value) for _, group, _, _, r in rows for diff in [r.difference]}
    assert found == {"cmu: run": (1.0, "reversed"), "cmu: walk": (-1.0, "holds"), "all": (0.0, "unresolved")}
    assert cli_main(["compare", str(a), "--against", str(b), "--metric", "mpjpe", "--by", "motion"]) == 0
    assert "| MPJPE (cm) | cmu: walk | 4 |" in capsys.readouterr().out


def _run(folder, rows: dict[str, dict[str, list[float]]]):
    """A test --out folder: metrics.json (means) and per_take.json for {method: {metric: [per take]}}."""
    from had_lightning.evaluation.per_source import PER_TAKE_VERSION

    folder.mkdir(parents=True)
    takes = [f"cmu/t{i:02d}" for i in range(len(next(iter(next(iter(rows.values())).values()))))]
    metrics = {m: {k: float(np.mean(v)) for k, v in cols.items()} for m, cols in rows.items()}
    methods = {m: {t: {k: v[i] for k, v in cols.items()} for i, t in enumerate(takes)} for m, cols in rows.items()}
    (folder / "metrics.json").write_text(json.dumps(metrics))
    (folder / "per_take.json").write_text(json.dumps({"version": PER_TAKE_VERSION, "sources": {},
                                                      "methods": methods}))
    return folder


def test_claims_give_three_way_verdicts_from_paired_takes_or_from_seeds(tmp_path):
    """One claim that holds, one reversed and one within noise, judged (a) on per-take values
    (paired intervals) and (b) without them, on means and stds over two seeds."""
    from had_lightning.sweeps import claims, tables

    rng = np.random.default_rng(0)
    level = rng.uniform(3, 15, 40)  # per-take difficulty, shared by every method
    noise = lambda: rng.normal(0, 0.3, 40)  # noqa: E731
    runs = []
    for seed, shift in enumerate((0.0, 0.05)):
        runs.append(_run(tmp_path / f"had{seed}", {"had": {"mpjpe": list(level - 1 + shift + noise()),
                                                           "jitter": list(level + 2 + noise())}}))
        runs.append(_run(tmp_path / f"agrol{seed}", {"agrol": {"mpjpe": list(level + noise()),
                                                               "jitter": list(level + noise())}}))
        runs.append(_run(tmp_path / f"ap{seed}", {"avatarposer": {"mpjpe": list(level - 1 + 0.02 * seed + noise()),
                                                                  "jitter": list(level + noise())}}))
    table = tables.table1(runs)
    found = {(c.lower, c.higher, c.metric): c for c in claims.table1_claims(table)}
    assert found[("had", "agrol", "mpjpe")].outcome() is Verdict.holds
    assert found[("had", "agrol", "jitter")].outcome() is Verdict.reversed
    assert found[("had", "avatarposer", "mpjpe")].outcome() is Verdict.unresolved
    assert "paired 95 %" in found[("had", "agrol", "mpjpe")].verdict()
    assert found[("had", "agrol", "mpjpe")].paired.seeds == (2, 2)
    assert found[("had", "agrol_mlp", "mpjpe")].verdict() == "not measured"
    # (b) the same tables without per-take files: the gap-against-stds rule, three ways too
    for run in runs:
        (run / "per_take.json").unlink()
    found = {(c.lower, c.higher, c.metric): c for c in claims.table1_claims(tables.table1(runs))}
    assert found[("had", "agrol", "mpjpe")].outcome() is Verdict.holds
    assert found[("had", "agrol", "jitter")].outcome() is Verdict.reversed
    assert found[("had", "agrol", "mpjpe")].verdict() == "holds (gap against stds)"
    one_seed = {(c.lower, c.higher, c.metric): c for c in claims.table1_claims(tables.table1(runs[:3]))}
    assert one_seed[("had", "agrol", "mpjpe")].verdict() == "unresolved (1 seed)"


def test_table5_rows_by_fold_and_recipe_with_paired_claims_against_every_baseline(tmp_path):
    """sweeps/table5_folds.yaml's records (method x fold x recipe x seed, per-take files in
    each trial's test/ folder): a row per method, fold and recipe, HAD's claims against all
    three baselines on each fold, and each recipe against plain."""
    from had_lightning.sweeps import claims, paper, tables

    rng = np.random.default_rng(1)
    level = rng.uniform(5, 15, 30)
    offset = {"had": -1.0, "agrol": 0.0, "agrol_mlp": 1.0, "avatarposer": -1.0}  # HAD ties AvatarPoser
    records = []
    for method in tables.TABLE5_METHODS:
        for recipe, shift in (("plain", 0.0), ("augmented", 0.8)):
            if recipe == "augmented" and method != "had":
                continue  # a partial sweep: only HAD has the second recipe
            for seed in (0, 1):
                values = level + offset[method] + shift + rng.normal(0, 0.3, 30)
                folder = tmp_path / f"{method}-{recipe}-{seed}"
                rows = {method: {"mpjpe": list(values), "jitter": list(values / 2)}}
                if (method, recipe, seed) == ("agrol", "plain", 1):  # test's mean-pose row, in one trial
                    rows["mean pose"] = {"mpjpe": list(level - 1.0)}
                _run(folder / "test", rows)
                means = {m: float(values.mean()) for m in paper.TABLE5_COLUMNS} | {"jitter": float(values.mean() / 2)}
                records.append({"sweep": "table5_folds", "table": "table5", "row": f"{method}-cmu_subjects-{recipe}",
                                "seed": seed, "params": {"method": method, "fold": "cmu_subjects", "recipe": recipe},
                                "folder": str(folder), "method": method, "metrics": {"test": {method: means}}})
    table = tables.table5(records)
    assert table.mark_columns == ("test on", "recipe")
    keys = [r.key for r in table.rows if r.n]
    assert keys == ["had/cmu_subjects/plain", "had/cmu_subjects/augmented", "agrol/cmu_subjects/plain",
                    "agrol_mlp/cmu_subjects/plain", "avatarposer/cmu_subjects/plain", "mean_pose/cmu_subjects"]
    floor = table.row("mean_pose/cmu_subjects")
    assert floor.label == "mean pose" and floor.ours["jitter"] is None
    assert floor.ours["mpjpe"].mean == pytest.approx(level.mean() - 1.0)
    assert table.row("agrol/cmu_subjects/augmented") is None  # not trained: no empty row
    assert table.row("had/CMU").paper["mpjpe"] == 3.65  # the paper's AMASS rows stay beside ours
    found = {(c.lower, c.higher, c.metric): c for c in claims.table5_claims(table)}
    plain = "cmu_subjects/plain"
    assert found[(f"had/{plain}", f"agrol/{plain}", "mpjpe")].outcome() is Verdict.holds
    assert found[(f"had/{plain}", f"agrol_mlp/{plain}", "mpjpe")].outcome() is Verdict.holds
    assert found[(f"had/{plain}", f"avatarposer/{plain}", "mpjpe")].outcome() is Verdict.unresolved
    assert found[(f"had/{plain}", f"agrol/{plain}", "mpjpe")].paired.seeds == (2, 2)
    floor = found[(f"had/{plain}", "mean_pose/cmu_subjects", "mpjpe")]  # HAD, level - 1, ties the mean pose
    assert floor.text == "HAD beats the mean pose on cmu_subjects/plain" and floor.paired.seeds == (2, 1)
    assert floor.outcome() is Verdict.unresolved
    aug = found[("had/cmu_subjects/augmented", f"had/{plain}", "mpjpe")]
    assert aug.outcome() is Verdict.reversed and aug.text == "augmented beats plain (HAD, cmu_subjects)"
    assert ("had/cmu_subjects/augmented", "agrol/cmu_subjects/augmented", "mpjpe") not in found
