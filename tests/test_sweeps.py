"""Sweep files, trials that train and trials that only evaluate, pruning, the table builders.

Training trials use the real sweep files shrunk for the CPU (seconds a trial) on the
real bundled data.
"""

from __future__ import annotations

import json
import math
import shlex
from dataclasses import replace
from pathlib import Path

import optuna
import pytest
import torch
import yaml
from optuna.trial import TrialState

from had_lightning.cli import main as cli_main
from had_lightning.config import ConfigError, load_config
from had_lightning.data.splits import load_split
from had_lightning.models.han import table2_variants
from had_lightning.sweeps import claims, paper, tables
from had_lightning.sweeps.launch import launch, make_pruner, quiet_optuna
from had_lightning.sweeps.objective import Objective
from had_lightning.sweeps.spec import SWEEP_DIR, SpecError, load_spec, parse_spec, run_slug
from had_lightning.sweeps.subset import shortest_takes, subset_cache
from had_lightning.training.run import with_eval_overrides

REPO = Path(__file__).resolve().parents[1]
SPLITS = REPO / "configs" / "data" / "splits"


@pytest.fixture(autouse=True, scope="module")
def one_thread():
    """One intra-op thread: these models are tiny, and on a 2-core machine busy with another
    job two threads spin against it (a tiny fit measured 156 s with two, 8 s with one)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)


@pytest.fixture(scope="module")
def small_cache(prepared_cache, tmp_path_factory) -> Path:
    """The prepared cache with only its 2 shortest val and 2 shortest test takes (the rest
    of val/test left out), so that evaluating a trial takes a second, not ten."""
    return subset_cache(prepared_cache, tmp_path_factory.mktemp("small_cache"), shortest_takes(prepared_cache, 2))


def tiny(cache: Path, *extra: str) -> list[str]:
    """Extra overrides that shrink any sweep's trainings to seconds on 2 cores."""
    return [
        f"data.cache_dir={cache}", "data.auto_prepare=false", "data.window=48", "data.batch_size=16",
        "data.samples_per_epoch=32", "han.latent_dim=32", "han.ife_blocks=1", "han.hmr_dim=16",
        "han.tfp_scales=[2,4]", "agrol.latent_dim=32", "agrol.num_blocks=2", "train.max_epochs=1",
        "eval.every_n_epochs=1", "eval.max_sequences=2", "eval.batch_windows=64", "trainer.enable_progress_bar=false",
        "trainer.log_every_n_steps=1", "logger.kinds=[csv]", "train.compile=false", *extra,
    ]


def only(spec, axis: str, *labels: str):
    """``spec`` with one grid axis cut down to ``labels``."""
    values = spec.space[axis]
    kept = {k: values[k] for k in labels} if isinstance(values, dict) else [v for v in values if v in labels]
    return replace(spec, space={**spec.space, axis: kept})


# ---- sweep files -------------------------------------------------------------------------
def test_every_sweep_file_parses_and_its_overrides_load():
    files = sorted(SWEEP_DIR.glob("*.yaml"))
    assert {f.stem for f in files} >= {"table2_components", "table3_phases", "table4_pmr_steps",
                                       "table5_cross_dataset", "hparams"}
    for path in files:
        spec = load_spec(path)
        assert spec.name == path.stem and spec.total_trials() > 0
        if spec.sampler.value == "grid":
            grid = spec.grid()
            first = {k: v[0] for k, v in grid.items() if k != "seed"}
            overrides = spec.overrides_for(first)
            if spec.kind.value == "train":
                load_config([], overrides)  # every key exists and has the right type
            if spec.kind.value == "evaluate":
                with_eval_overrides(load_config(), overrides)  # sampler.*/eval.* only


def test_sweeps_cover_the_issue():
    assert load_spec("table2_components").grid_size() == 9 * 3
    assert load_spec("table3_phases").grid()["sampler.phases"] == ["had", "pmr_only", "amr_only"]
    t3_4h, t4_4h = load_spec("table3_phases_4h"), load_spec("table4_pmr_steps_4h")  # the default data's pair
    assert t3_4h.grid() == load_spec("table3_phases").grid() and "had_default" in t3_4h.checkpoint
    assert t4_4h.grid() == load_spec("table4_pmr_steps").grid() and "had_default" in t4_4h.checkpoint
    t4, r1000 = load_spec("table4_pmr_steps"), load_spec("table4_r1000")
    settings = {(o[0], o[1]) for o in t4.space["row"].values()}
    settings |= {("sampler.pmr_share=0.25", f"sampler.steps={r}") for r in r1000.grid()["sampler.steps"]}
    assert "sampler.pmr_share=0.25" in r1000.overrides
    assert settings == {(f"sampler.pmr_share={s}", f"sampler.steps={r}") for s, r in
                        [(0.25, 8), (0.5, 8), (0.75, 8), (0.25, 2), (0.25, 5), (0.25, 10), (0.25, 100), (0.25, 1000)]}
    t5 = load_spec("table5_cross_dataset")
    assert set(t5.space["method"]) == {"had", "agrol"} and len(t5.space["fold"]) == 3
    hp = load_spec("hparams")
    assert hp.sampler.value == "tpe" and set(hp.space) == {"train.optim.lr", "han.latent_dim", "han.ife_blocks",
                                                           "han.tfp_scales"}
    assert isinstance(make_pruner(hp), optuna.pruners.MedianPruner)
    for spec in (load_spec("table2_components"), load_spec("table3_phases"), t3_4h, t4, t4_4h, r1000, t5):
        assert len(spec.seeds) >= 3  # each of these tables claims directions: at least 3 seeds


def test_table2_rows_are_han_table2_variants():
    spec = load_spec("table2_components")
    variants = table2_variants()
    for row, overrides in spec.space["row"].items():
        cfg = load_config([], overrides)
        base = row.removesuffix("_wo_is").removesuffix("_w_is")
        expected = variants[base]
        for key in ("ife", "tfp", "hmr"):
            assert getattr(cfg.han, key) == expected[key], (row, key)
        assert cfg.method.value == f"han_{expected['head'].value}"
        assert cfg.train.intermediate_supervision == (not row.endswith("_wo_is"))


def test_bundled_motion_folds_are_disjoint_and_cover_the_types():
    sweeps = load_spec("table5_cross_dataset").space["fold"]
    tests = {}
    for fold, overrides in sweeps.items():
        split_file = next(o.split("=", 1)[1] for o in overrides if o.startswith("data.split="))
        spec = load_split(REPO / split_file)
        raw = yaml.safe_load((REPO / split_file).read_text())
        assert spec.default == "none" and raw["val"] and raw["test"]
        sides = [set(raw[s]) for s in ("train", "val", "test")]
        assert not (sides[0] & sides[1] or sides[0] & sides[2] or sides[1] & sides[2]), fold
        tests[fold] = sides[2]
        # every take of a test type is on the test side; none of them trains
        assert all(spec.side(t) == "test" for t in sides[2])
    union = set().union(*tests.values())
    assert sum(len(t) for t in tests.values()) == len(union)  # the three test sets partition the takes
    assert any("daz/salsa/01" in t for t in tests["dance"]) and any("02_01" in t for t in tests["locomotion"])


def test_paper_columns_are_the_metrics_names_and_units():
    from had_lightning.metrics import METRIC_INFO
    from had_lightning.sweeps import paper

    assert paper.METRICS == {k: (METRIC_INFO[k].name, METRIC_INFO[k].unit) for k in paper.METRICS}
    assert set(paper.TABLE1_COLUMNS) == set(paper.METRICS)


def test_spec_errors_are_one_line():
    with pytest.raises(SpecError, match="unknown key"):
        parse_spec({"name": "x", "kind": "train", "sapce": {}})
    with pytest.raises(SpecError, match="metric 'mpjpee'"):
        parse_spec({"name": "x", "kind": "train", "metric": "mpjpee"})
    with pytest.raises(SpecError, match="needs 'checkpoint'"):
        parse_spec({"name": "x", "kind": "evaluate"})
    with pytest.raises(SpecError, match="n_trials"):
        parse_spec({"name": "x", "kind": "train", "sampler": "tpe", "space": {"train.optim.lr": {"low": 1, "high": 2}}})
    with pytest.raises(ConfigError, match="only change"):
        with_eval_overrides(load_config(), ["han.latent_dim=8"])
    assert run_slug("a,b", 1, ["x=1"]) == run_slug("a,b", 1, ["x=1"]) != run_slug("a,b", 1, ["x=2"])


# ---- trials that train ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def table2_study(small_cache, tmp_path_factory):
    """Two Table 2 rows trained for real at tiny size, in a SQLite study."""
    root = tmp_path_factory.mktemp("table2")
    spec = only(load_spec("table2_components"), "row", "lsm", "han_sp_w_is")
    spec = replace(spec, seeds=[0])
    quiet_optuna()
    url = f"sqlite:///{root / 'study.db'}"
    study, state = launch(spec, url, extra=tiny(small_cache), root=root / "runs")
    assert state.left == 0
    return study, url, root


def test_train_trials_record_val_objective_and_test_metrics(table2_study):
    study, _, _ = table2_study
    assert [t.state for t in study.trials] == [TrialState.COMPLETE] * 2
    for t in study.trials:
        (record,) = t.user_attrs["records"]
        folder = Path(record["folder"])
        assert record["method"] == "han_sp" and record["row"] in ("lsm", "han_sp_w_is")
        history = [json.loads(line)["han_sp"] for line in (folder / "val_history.jsonl").read_text().splitlines()]
        assert t.value == pytest.approx(min(h["mpjpe"] for h in history))  # val at the best checkpoint
        test_metrics = record["metrics"]["test"]["han_sp"]
        assert math.isfinite(test_metrics["mpjpe"]) and test_metrics["mpjpe"] != t.value
        saved = yaml.safe_load((folder / "config.yaml").read_text())
        assert saved["han"]["hmr"] == (record["row"] == "han_sp_w_is") and saved["method"] == "han_sp"


def test_a_train_trial_reruns_by_hand_with_its_logged_commands(table2_study, tmp_path):
    study, _, _ = table2_study
    (record,) = study.trials[0].user_attrs["records"]
    fit_cmd, test_cmd = record["commands"]
    assert fit_cmd.startswith("python -m had_lightning fit ") and f"run_dir={record['folder']}" in fit_cmd
    args = test_cmd.split()[3:]
    out = tmp_path / "again"
    args[args.index("--out") + 1] = str(out)
    assert cli_main(args) == 0
    again = json.loads((out / "metrics.json").read_text())["han_sp"]
    assert again == pytest.approx(record["metrics"]["test"]["han_sp"], rel=1e-9)


def test_table2_from_study_and_from_folders(table2_study, tmp_path):
    _, url, root = table2_study
    from_study = tables.build("table2", url)
    from_folder = tables.build("table2", root / "runs")
    assert from_study.to_csv() == from_folder.to_csv()
    # the same trials given twice (a glob of runs/sweeps/NAME* is the folder and NAME.db): counted once
    assert tables.build("table2", [root / "runs", url]).to_csv() == from_folder.to_csv()
    lsm = from_study.row("lsm")
    assert lsm.n == 1 and lsm.paper == {"mpjpe": 3.75, "jitter": 8.62} and lsm.marks["IFE"] == ""
    assert from_study.row("han_ap_w_is").n == 0  # not run: shown as "–"
    md = from_study.to_markdown()
    assert "| LSM + IFE + TFP (SP) |" in md and "MPJPE (cm) ours" in md and "Jitter (10² m/s³) ours" in md
    found = {c.text: c for c in claims.table2_claims(from_study)}
    assert found["IFE improves MPJPE over LSM"].verdict() == "not measured"
    assert cli_main(["table", "table2", "--study", url, "--out", str(tmp_path / "t2")]) == 0
    assert (tmp_path / "t2.md").exists() and "han_sp_w_is" in (tmp_path / "t2.csv").read_text()


def test_pruning_callback_stops_a_trial_after_a_validation(small_cache, tmp_path):
    spec = load_spec("hparams")
    assert spec.pruner.kind.value == "median"
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=0),
                                pruner=optuna.pruners.ThresholdPruner(upper=1e-9))  # any value prunes
    objective = Objective(spec, tmp_path, tiny(small_cache, "train.max_epochs=3", "data.samples_per_epoch=16"))
    study.optimize(objective, n_trials=1)
    (trial,) = study.trials
    assert trial.state is TrialState.PRUNED
    assert list(trial.intermediate_values) == [0]  # the first validation (epoch 0) was reported, then it stopped
    (folder,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert len((folder / "val_history.jsonl").read_text().splitlines()) == 1
    assert not (folder / "trial.json").exists()


# ---- trials that only evaluate --------------------------------------------------------------
@pytest.fixture(scope="module")
def had_checkpoint(small_cache, tmp_path_factory) -> Path:
    from had_lightning.training.run import fit

    run = tmp_path_factory.mktemp("had_run")
    fit(load_config([], tiny(small_cache, f"run_dir={run}")))
    return run / "checkpoints" / "best.ckpt"


def test_evaluate_sweep_table3_scores_each_plan_without_training(had_checkpoint, tmp_path):
    spec = replace(load_spec("table3_phases"), checkpoint=str(had_checkpoint), seeds=[1234, 1235])
    before = had_checkpoint.stat().st_mtime
    quiet_optuna()
    url = f"sqlite:///{tmp_path / 't3.db'}"
    study, state = launch(spec, url, root=tmp_path / "runs")
    assert state.left == 0 and had_checkpoint.stat().st_mtime == before
    records = [r for t in study.trials for r in t.user_attrs["records"]]
    assert sorted(r["method"] for r in records) == sorted(["had", "pmr_only", "amr_only"] * 2)
    for r in records:
        assert set(r["metrics"]) == {"val", "test"} and r["sampler"]["steps"] == 8
        assert r["value"] == r["metrics"]["val"][r["method"]]["mpjpe"]
        assert not (Path(r["folder"]) / "checkpoints").exists()  # evaluation only
    # the logged command redoes the trial by hand, numbers and all
    r = records[0]
    args = r["commands"][1].split()[3:]
    args[args.index("--out") + 1] = str(tmp_path / "again")
    assert cli_main(args) == 0
    again = json.loads((tmp_path / "again" / "metrics.json").read_text())[r["method"]]
    assert again == pytest.approx(r["metrics"]["test"][r["method"]], rel=1e-9)
    table = tables.build("table3", url)
    for key in ("had", "pmr_only", "amr_only"):
        row = table.row(key)
        assert row.n == 2 and row.ours["mpjpe"].std is not None
    assert len(claims.table3_claims(table)) == 12
    val = tables.build("table3", url, split="val")
    assert val.row("had").ours["mpjpe"].mean == pytest.approx(
        sum(r["value"] for r in records if r["method"] == "had") / 2)


def test_evaluate_sweep_table4_settings_change_the_numbers(had_checkpoint, tmp_path, monkeypatch):
    """Rows that change the PMR share alone (25 % vs 75 % at R = 8) and R alone (R = 2 vs 8 at
    25 %): each gives other numbers, and each sampling calls the denoisers 2 Rp + Ra times."""
    import had_lightning.inference.predictors as module_file
    from had_lightning.diffusion import composite_sample

    calls: list[tuple[int, int]] = []  # (R, denoiser calls) of each composite_sample

    def counting(denoisers, *args, **kwargs):
        count = [0]

        def counted(net):
            def call(*a, **k):
                count[0] += 1
                return net(*a, **k)
            return call

        out = composite_sample({k: counted(v) for k, v in denoisers.items()}, *args, **kwargs)
        config = args[2] if len(args) > 2 else kwargs["config"]
        calls.append((config.steps, count[0]))
        return out

    monkeypatch.setattr(module_file, "composite_sample", counting)
    spec = only(load_spec("table4_pmr_steps"), "row", "share25_r2", "share25_r8", "share75_r8")
    spec = replace(spec, checkpoint=str(had_checkpoint), seeds=[1234], splits=["test"])
    quiet_optuna()
    study, state = launch(spec, f"journal:{tmp_path / 't4.log'}", root=tmp_path / "runs")
    assert state.left == 0
    table = tables.build("table4", tmp_path / "runs")
    r2, r8, s75 = table.row("0.25/2"), table.row("0.25/8"), table.row("0.75/8")
    assert r2.n == r8.n == s75.n == 1 and table.row("0.25/1000").n == 0
    assert r8.ours["mpjpe"].mean != s75.ours["mpjpe"].mean  # the share alone changes the numbers
    assert r2.ours["mpjpe"].mean != r8.ours["mpjpe"].mean  # R alone does
    assert r2.marks == {"PMR": "25%", "R": "2"} and r2.paper["mpjpe"] == 3.68
    # Rp = floor(share R + 0.5): 25 % of 2 -> 1, of 8 -> 2, 75 % of 8 -> 6; calls = 2 Rp + (R - Rp)
    # every sampling of a row (each batch of windows) calls the denoisers 2 Rp + Ra times
    assert {(steps, n) for steps, n in calls} == {(2, 2 * 1 + 1), (8, 2 * 2 + 6), (8, 2 * 6 + 2)}, calls


def test_evaluate_sweep_on_a_subset_of_takes_has_rows_of_its_own(had_checkpoint, tmp_path):
    cache = yaml.safe_load((had_checkpoint.parents[1] / "config.yaml").read_text())["data"]["cache_dir"]
    _, take = shortest_takes(cache, 1)  # the shortest val take, the shortest test take
    spec = replace(load_spec("table4_r1000"), checkpoint=str(had_checkpoint), seeds=[1234], takes=[take],
                   space={"sampler.steps": [8, 20]})
    quiet_optuna()
    launch(spec, f"sqlite:///{tmp_path / 's.db'}", root=tmp_path / "runs")
    (subset,) = {r["takes"][0] for r in tables.load_records(tmp_path / "runs")}
    assert subset == take
    metrics = json.loads(next((tmp_path / "runs").glob("*/test/metrics.md")).parent.joinpath("metrics.json").read_text())
    assert metrics["had"]["mpjpe"] > 0
    table = tables.build("table4", tmp_path / "runs")
    row8, row20 = table.row("0.25/8/1-take subset"), table.row("0.25/20/1-take subset")
    assert row8.n == row20.n == 1 and table.row("0.25/8").n == 0 and row8.label == "HAD (1-take subset)"
    assert any(take in note for note in table.notes)
    found = [c for c in claims.table4_claims(table) if "subset" in c.text]
    assert len(found) == 2 and all(c.holds is not None for c in found)
    md = (next((tmp_path / "runs").glob("*/test")) / "metrics.md").read_text()
    assert md.startswith("1 test takes")


def test_table1_from_run_folders(had_checkpoint):
    run = had_checkpoint.parents[1]
    assert cli_main(["test", "--run", str(run), "--out", str(run)]) == 0  # test writes only where told
    table = tables.build("table1", [run])
    assert table.row("had").n == 1 and table.row("agrol").n == 0 and table.row("GT").ours["jitter"] is not None
    assert table.row("LoBSTr").paper["mpjpe"] == 9.02


def test_table1_is_rebuilt_from_the_shipped_runs_alone():
    """``table table1`` with no runs of one's own: the pretrained/ runs of the default data (one
    per method, the budget curve's largest budget), never the CMU-only or online ones; the
    committed results/table1 is exactly that table."""
    shipped = tables.shipped_on_default_data()
    assert sorted(p.name for p in shipped) == ["agrol", "agrol_mlp", "avatarposer", "had_default"]
    table = tables.table1(shipped)
    for method in ("had", "han_sp", "han_ap", "agrol", "agrol_mlp", "avatarposer"):
        assert table.row(method).n == 1, method  # one run per method
    assert table.row("GT").n == len(shipped)  # every run scores the truth on the same takes
    assert "294 test takes of cache/cmu_bandai2" in table.notes[0]
    committed = Path(__file__).resolve().parents[1] / "results" / "table1.csv"
    assert table.to_csv().splitlines() == committed.read_text().splitlines()


def test_table1_relative_claims_are_the_papers_arithmetic(tmp_path):
    # The paper's own Table 1 as our runs' metrics.json: the relative lines must then be the
    # paper's Sec. 4.4 numbers (-18.3 % MPJPE from the table; excess jitter -81.29 %).
    runs = []
    for method in ("had", "agrol", "GT"):
        folder = tmp_path / method
        folder.mkdir()
        values = {k: v for k, v in paper.TABLE1[method].items() if v is not None}
        (folder / "metrics.json").write_text(json.dumps({method: values}))
        runs.append(folder)
    table = tables.build("table1", runs)
    mpjpe_line, jitter_line = claims.relative_to(table)
    assert "ours -18.3 %" in mpjpe_line and "Table 1 -18.3 %" in mpjpe_line
    assert "ours -81.3 %" in jitter_line and "Sec. 4.4: -81.29 %" in jitter_line
    found = {(c.lower, c.higher, c.metric): c for c in claims.table1_claims(table)}
    assert found[("had", "agrol", "mpjpe")].holds and found[("had", "agrol", "jitter")].holds
    assert found[("had", "avatarposer", "mpjpe")].holds is None  # no AvatarPoser run: not measured


def test_sweep_command_takes_overrides_before_and_after_its_options():
    from had_lightning.cli import build_parser

    args = build_parser().parse_args(["sweep", "sweeps/hparams.yaml", "a=1", "--storage", "journal:x.log", "b=2",
                                      "--workers", "2", "c=[1,2]"])
    assert (args.file, args.storage, args.workers, args.overrides) == ("sweeps/hparams.yaml", "journal:x.log", 2,
                                                                        ["a=1", "b=2", "c=[1,2]"])
    assert cli_main(["sweep", "no_such_sweep"]) == 2


def test_an_evaluate_study_refuses_a_changed_checkpoint(had_checkpoint, tmp_path):
    from had_lightning.sweeps.launch import open_storage, open_study

    data = torch.load(had_checkpoint, map_location="cpu", weights_only=True)
    ckpt = tmp_path / "best.ckpt"
    torch.save({"state_dict": data["state_dict"], "hyper_parameters": data["hyper_parameters"]}, ckpt)
    spec = replace(load_spec("table3_phases"), checkpoint=str(ckpt))
    storage = open_storage(f"sqlite:///{tmp_path / 's.db'}")
    open_study(spec, storage)
    open_study(spec, storage)  # the same weights (here without optimiser state): the same study
    key = next(iter(data["state_dict"]))
    data["state_dict"][key] = data["state_dict"][key] + 1  # retrained
    torch.save(data, ckpt)
    with pytest.raises(ValueError, match="changed since study"):
        open_study(spec, storage)


def test_a_retried_train_trial_resumes_in_its_run_folder(small_cache, tmp_path, monkeypatch):
    """A trial whose worker dies mid-training (here: its fit stops after epoch 0, the trial left
    RUNNING as a killed worker leaves it) is failed and queued again with the same params; the
    retry runs in the same run folder and its fit starts from the saved epoch, not from 0."""
    import lightning as L

    import had_lightning.training.run as run_file
    from had_lightning.sweeps.launch import fail_running, open_storage, open_study, work

    class Died(Exception):
        pass

    starts: list[int] = []

    class Watch(L.Callback):
        def __init__(self, die_at: int | None):
            self.die_at = die_at

        def on_train_start(self, trainer, pl_module):
            starts.append(trainer.current_epoch)

        def on_train_epoch_start(self, trainer, pl_module):
            if trainer.current_epoch == self.die_at:  # epoch 0 and its last.ckpt are done
                raise Died()

    real_fit, die_at = run_file.fit, [1]
    monkeypatch.setattr(run_file, "fit", lambda cfg, callbacks=(): real_fit(cfg, [*callbacks, Watch(die_at.pop())]))
    spec = replace(only(load_spec("table2_components"), "row", "lsm"), seeds=[0])
    extra = tiny(small_cache, "train.max_epochs=2", "eval.every_n_epochs=1", "data.samples_per_epoch=16")
    storage = open_storage(f"journal:{tmp_path / 'j.log'}")
    quiet_optuna()
    study = open_study(spec, storage, extra=extra)
    dying = study.ask()
    with pytest.raises(Died):  # the worker "dies": nobody tells the study
        Objective(spec, tmp_path / "runs", extra)(dying)
    (folder,) = [p for p in (tmp_path / "runs").iterdir() if p.is_dir()]
    assert (folder / "checkpoints" / "last.ckpt").exists() and starts == [0]
    assert fail_running(study, storage) == [dying.number]  # what a stale heartbeat does
    die_at.append(None)
    state = work(spec, study, tmp_path / "runs", extra, heartbeat=False)
    assert state.left == 0
    retry = study.trials[-1]
    assert retry.state is TrialState.COMPLETE and retry.system_attrs["failed_trial"] == dying.number
    (record,) = retry.user_attrs["records"]
    assert Path(record["folder"]) == folder and starts == [0, 1]  # same folder, resumed at epoch 1
    epochs = [json.loads(line)["epoch"] for line in (folder / "val_history.jsonl").read_text().splitlines()]
    assert epochs == sorted(set(epochs)) and epochs[-1] == 1  # one history, no duplicates


def test_a_trial_can_train_as_the_fit_command_in_its_own_processes(small_cache, tmp_path, monkeypatch, capfd):
    """fit_in: command: the trial's fit is ``python -m had_lightning fit OVERRIDES`` in a child,
    which trains as the command does (two DDP processes on this >= 2-core CPU), never the fit
    of the worker's process; the trial then tests its best checkpoint as any train trial."""
    import had_lightning.training.run as run_file
    from had_lightning.sweeps.launch import open_storage, open_study
    from had_lightning.sweeps.spec import FitIn

    def not_here(*args, **kwargs):
        raise AssertionError("the trial's fit ran in the worker's process")

    monkeypatch.setattr(run_file, "fit", not_here)
    spec = replace(only(load_spec("table2_components"), "row", "lsm"), seeds=[0], fit_in=FitIn.command)
    extra = tiny(small_cache, "data.samples_per_epoch=32")
    quiet_optuna()
    study = open_study(spec, open_storage(f"journal:{tmp_path / 'j.log'}"), extra=extra)
    trial = study.ask()
    value = Objective(spec, tmp_path / "runs", extra)(trial)
    (record,) = trial.user_attrs["records"]
    folder = Path(record["folder"])
    assert (folder / "checkpoints" / "best.ckpt").is_file() and math.isfinite(value)
    assert math.isfinite(record["metrics"]["test"]["han_sp"]["mpjpe"])
    assert shlex.split(record["commands"][0]) == ["python", "-m", "had_lightning", "fit",
                                                  *spec.overrides_for({"row": "lsm"}, extra), "train.seed=0",
                                                  f"run_dir={folder}"]
    out = capfd.readouterr()
    assert "MEMBER: 2/2" in out.out + out.err  # Lightning's DDP start-up line of the second process
    with pytest.raises(SpecError, match="no pruner"):
        parse_spec({"name": "x", "kind": "train", "fit_in": "command", "pruner": "median"})


def test_table5_folds_hold_out_a_dataset_or_whole_performers():
    """sweeps/table5_folds.yaml (issue 22 §1): four methods, three folds, nine recipes, >= 2
    seeds, the same training samples for every method; and no fold trains on what it tests."""
    spec = load_spec("table5_folds")
    assert set(spec.space["method"]) == set(tables.TABLE5_METHODS) and len(spec.seeds) >= 2
    assert set(spec.space["fold"]) == {"bandai2_to_cmu", "cmu_to_bandai2", "cmu_subjects"}
    assert set(spec.space["recipe"]) == {"plain", "augmented", "hands", "shipped", "floor", "paper_literal",
                                         "wrist_bend", "ema", "dropout"}
    ema = load_config([], [*spec.overrides, *spec.space["recipe"]["ema"]])
    assert ema.train.ema_decay == 0.999 and ema.train.position_loss == load_config([], []).train.position_loss
    dropped = load_config([], [*spec.overrides, *spec.space["recipe"]["dropout"]])
    assert dropped.han.dropout == dropped.agrol.dropout == 0.1 and dropped.avatarposer == load_config([], []).avatarposer
    literal = load_config([], [*spec.overrides, *spec.space["method"]["had"], *spec.space["recipe"]["paper_literal"]])
    assert literal.han == load_config([], ["experiment=paper_literal"]).han and literal.method.value == "had"
    assert literal.train.max_epochs == 16  # the sweep's budget, not the experiment's
    floor = load_config([], [*spec.overrides, *spec.space["recipe"]["floor"]])
    remedy = load_config(["configs/remedy/floor.yaml"], [])
    assert (floor.han, floor.agrol, floor.avatarposer) == (remedy.han, remedy.agrol, remedy.avatarposer)
    bend = load_config([], [*spec.overrides, *spec.space["recipe"]["wrist_bend"]])
    assert bend.data.augment == load_config(["configs/remedy/wrist_bend.yaml"], []).data.augment
    assert bend.data.augment.wrist_bend_deg == 25.0 and bend.data.augment.enabled
    hands = load_config([], [*spec.overrides, *spec.space["recipe"]["hands"]]).train.position_loss
    assert hands == load_config(["configs/remedy/hands.yaml"], []).train.position_loss
    for recipe in ("plain", "augmented"):  # the recipe before the wrists' term was the default
        assert not load_config([], [*spec.overrides, *spec.space["recipe"][recipe]]).train.position_loss.enabled
    # "shipped": each method's own defaults (no override), so its trials train what pretrained/ ships
    assert spec.space["recipe"]["shipped"] == []
    shipped = {m: load_config([], [*spec.overrides, *o]) for m, o in spec.space["method"].items()}
    assert shipped["had"].train.position_loss.hand_weight > 0 and shipped["agrol"].train.position_loss.hand_weight > 0
    assert not shipped["agrol_mlp"].train.position_loss.enabled  # experiment=agrol_mlp turns the term off
    samples = set()
    for overrides in spec.space["method"].values():
        cfg = load_config([], [*spec.overrides, *overrides])
        samples.add(cfg.data.samples_per_epoch * cfg.train.max_epochs)  # crops seen: the budget
    assert samples == {4096 * 16}
    splits = {fold: load_split(REPO / next(o.split("=", 1)[1] for o in overrides if o.startswith("data.split=")))
              for fold, overrides in spec.space["fold"].items()}
    raw = {fold: yaml.safe_load((REPO / next(o.split("=", 1)[1] for o in overrides if o.startswith("data.split=")))
                                .read_text()) for fold, overrides in spec.space["fold"].items()}
    cmu_take, bandai_take = "cmu/asfamc/86/86_01", "bandai2/data/dataset-2_walk_normal_001"
    assert splits["bandai2_to_cmu"].side(cmu_take) != "train" and splits["bandai2_to_cmu"].side(bandai_take) == "train"
    assert splits["cmu_to_bandai2"].side(bandai_take) != "train" and splits["cmu_to_bandai2"].side(cmu_take) == "train"
    assert all(t.startswith("cmu/") for t in raw["bandai2_to_cmu"]["test"])
    assert all(t.startswith("bandai2/") for t in raw["cmu_to_bandai2"]["test"])

    def subject(take: str) -> str | None:
        """CMU's subject of cmu/asfamc/01/01_02 and of a BVH conversion cmu/bvh/mb/01_02 alike
        (the Daz takes, cmu/bvh/daz/salsa/01, are numbered by take: other performers)."""
        name = take.rsplit("/", 1)[1]
        return name.split("_")[0] if "_" in name and take.startswith("cmu/") else None

    held = raw["cmu_subjects"]["test"]
    assert {subject(t) for t in held} == {"01", "02", "11"} and len(held) >= 20
    for side in ("train", "val"):
        assert not {subject(t) for t in raw["cmu_subjects"][side]} & {"01", "02", "11"}, side
    assert splits["cmu_subjects"].side("cmu/bvh/mb/02_01") != "train"  # the MotionBuilder twin of a test take


@pytest.mark.parametrize("name", ["hparams", "table2_components", "table5_cross_dataset"])
def test_sweeps_with_committed_tables_train_the_recipe_they_were_made_with(name):
    """Their tables in results/ were trained before the wrists' FK term became the default:
    re-running the sweep file must give those runs, so it switches the term off."""
    spec = load_spec(name)
    assert not load_config([], spec.overrides).train.position_loss.enabled
    assert load_config([], []).train.position_loss.enabled
