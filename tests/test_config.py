"""The experiment config: defaults, every shipped file, precedence, and one-line errors."""

from __future__ import annotations

import sys
import types
from enum import Enum
from pathlib import Path

import pytest
import yaml

from had_lightning import cli
from had_lightning.config import (
    EXPERIMENT_DIR,
    ConfigError,
    ExperimentConfig,
    Method,
    from_container,
    load_config,
    to_container,
)
from had_lightning.data.config import default_mocap_root
from had_lightning.data.dataset import SkeletonPolicy

EXPERIMENTS = sorted(EXPERIMENT_DIR.glob("*.yaml"))


def test_defaults_are_the_dataclass_defaults() -> None:
    cfg = load_config()
    assert isinstance(cfg, ExperimentConfig) and cfg == ExperimentConfig()
    assert cfg.method is Method.had and cfg.name == "had"
    assert cfg.data.window == 196  # protocol N
    assert cfg.data.skeleton is SkeletonPolicy.canonical  # protocol: one body for truth and prediction
    assert cfg.data.sources == [default_mocap_root()] and Path(cfg.data.split).is_file()
    assert cfg.train.optim.lr == 3e-4 and cfg.train.intermediate_supervision
    assert cfg.trainer.accelerator == "cpu"  # the CPU-sized main job


def test_there_are_experiment_files() -> None:
    assert {p.stem for p in EXPERIMENTS} >= {"paper", "agrol", "agrol_mlp", "avatarposer"}


def _leaves(tree: dict, prefix: str = ""):
    for key, value in tree.items():
        if isinstance(value, dict):
            yield from _leaves(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def _get(container: dict, dotted: str):
    for key in dotted.split("."):
        container = container[key]
    return container


@pytest.mark.parametrize("path", EXPERIMENTS, ids=[p.stem for p in EXPERIMENTS])
def test_every_experiment_file_loads_and_applies_every_key(path: Path) -> None:
    by_name = load_config([], [f"experiment={path.stem}"])
    assert load_config([path]) == by_name  # experiment=NAME is the file, loaded first
    saved = to_container(by_name)
    for key, value in _leaves(yaml.safe_load(path.read_text())):
        expected = pytest.approx(value) if isinstance(value, float) else value
        assert _get(saved, key) == expected, key


def test_experiment_paper_has_the_papers_sizes() -> None:
    cfg = load_config([], ["experiment=paper"])
    assert cfg.han.latent_dim == 512 and cfg.data.batch_size == 256 and cfg.data.window == 196
    assert cfg.schedule.steps == 1000 and cfg.sampler.steps == 8 and cfg.sampler.pmr_share == 0.25
    assert cfg.method is Method.had and cfg.train.optim.lr == 3e-4


def test_precedence_defaults_experiment_files_overrides(tmp_path: Path) -> None:
    first, second = tmp_path / "first.yaml", tmp_path / "second.yaml"
    first.write_text("train: {max_epochs: 5}\ndata: {batch_size: 32}\n")
    second.write_text("train: {max_epochs: 7}\n")
    assert load_config([first]).train.max_epochs == 5
    cfg = load_config([first, second])
    assert cfg.train.max_epochs == 7 and cfg.data.batch_size == 32  # the later file wins, per key
    assert load_config([first, second], ["train.max_epochs=9"]).train.max_epochs == 9
    # experiment=paper (batch 256) < a -c file (batch 32) < key=value; the rest stays the paper's.
    cfg = load_config([first], ["experiment=paper", "train.max_epochs=2"])
    assert (cfg.data.batch_size, cfg.han.latent_dim, cfg.train.max_epochs) == (32, 512, 2)
    assert load_config([], ["data.sources=[/a,/b]"]).data.sources == ["/a", "/b"]


def _one_line_error(files: list, overrides: list[str]) -> str:
    with pytest.raises(ConfigError) as caught:
        load_config(files, overrides)
    message = str(caught.value)
    assert "\n" not in message and message.startswith("config error")
    return message


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("train.max_epoch=3", "train.max_epoch"),  # misspelt
        ("train.max_epochs=abc", "train.max_epochs"),  # wrong type
        ("data.source=/data", "data.source"),  # the list is data.sources
        ("method=diffusion", "method"),  # not a Method
        ("data.skeleton=mean", "data.skeleton"),  # not a SkeletonPolicy
    ],
)
def test_bad_override_is_one_line_naming_the_key(override: str, key: str) -> None:
    assert f"'{key}'" in _one_line_error([], [override])


def test_bad_key_in_a_file_is_one_line_naming_the_key(tmp_path: Path) -> None:
    path = tmp_path / "typo.yaml"
    path.write_text("train:\n  optim: {learning_rate: 0.1}\n")
    assert "'train.optim.learning_rate'" in _one_line_error([path], [])
    assert "no such file" in _one_line_error([tmp_path / "missing.yaml"], [])
    assert "no experiment 'papr'" in _one_line_error([], ["experiment=papr"])
    assert "not key=value" in _one_line_error([], ["train.max_epochs"])


def test_cli_fit_with_a_misspelt_key_stops_before_training(tmp_path: Path, capsys, monkeypatch) -> None:
    # If the command got as far as training it would import this module and call fit.
    def fit(cfg):  # pragma: no cover - reaching it is the failure
        raise AssertionError("training started despite a bad config")

    monkeypatch.setitem(sys.modules, "had_lightning.training.run", types.SimpleNamespace(fit=fit))
    run_dir = tmp_path / "run"
    code = cli.main(["fit", "train.max_epoch=3", f"run_dir={run_dir}"])
    out, err = capsys.readouterr()
    assert code == 2 and out == ""
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "'train.max_epoch'" in lines[0]
    assert not run_dir.exists()
    assert cli.main(["fit", "train.max_epochs=abc"]) == 2
    assert "'train.max_epochs'" in capsys.readouterr().err


def test_from_container_round_trips_and_names_unknown_keys() -> None:
    cfg = load_config([], ["experiment=agrol"])
    saved = to_container(cfg)
    assert isinstance(saved["method"], str) and not any(isinstance(v, Enum) for _, v in _leaves(saved))
    assert from_container(saved) == cfg

    unknown = to_container(cfg)
    unknown["train"]["max_epoch"] = 3
    with pytest.raises(ConfigError, match=r"'train\.max_epoch'") as caught:
        from_container(unknown)
    assert "\n" not in str(caught.value)

    renamed = to_container(cfg)
    renamed["data"]["window_size"] = renamed["data"].pop("window")  # a field renamed since the checkpoint
    with pytest.raises(ConfigError, match=r"'data\.window_size'"):
        from_container(renamed)


def test_the_makefile_fit_overrides_load() -> None:
    makefile = (Path(__file__).resolve().parents[1] / "Makefile").read_text()
    line = next(l for l in makefile.splitlines() if "had_lightning fit" in l)
    overrides = [w.replace("$(DATA)", "../shared/data/mocap").strip('"') for w in line.split("fit", 1)[1].split() if "=" in w]
    load_config([], overrides)


# ---- portable paths ----------------------------------------------------------------------

def test_stored_paths_are_portable_and_resolve_in_this_checkout(tmp_path: Path, monkeypatch) -> None:
    from had_lightning.config import MOCAP_MARK, REPO_ROOT, localize, mocap_root, portable

    monkeypatch.chdir(tmp_path)  # relative config paths are the project's, wherever we run from
    cfg = load_config([], ["run_dir=runs/x", "data.sources=[../shared/data/mocap/cmu]", "data.cache_dir=cache/c",
                           "data.split=configs/data/splits/bundled.yaml"])
    assert cfg.run_dir == str(REPO_ROOT / "runs" / "x")
    stored = to_container(cfg)
    assert stored["run_dir"] == "runs/x" and stored["data"]["cache_dir"] == "cache/c"
    assert stored["data"]["split"] == "configs/data/splits/bundled.yaml"
    if Path(mocap_root()) == (REPO_ROOT.parent / "shared" / "data" / "mocap").resolve():
        assert stored["data"]["sources"] == [MOCAP_MARK + "/cmu"]
    assert from_container(stored) == cfg
    assert portable(str(tmp_path / "mine")) == str(tmp_path / "mine")  # outside both roots: absolute

    # Another machine's absolute paths (an older checkpoint) land in this checkout.
    assert localize("/elsewhere/checkout/cache/bundled") == str(REPO_ROOT / "cache" / "bundled")
    assert localize("/home/someone/shared/data/mocap/cmu/bvh") == str(Path(mocap_root()) / "cmu" / "bvh")
    other = tmp_path / "other_checkout"
    (other / "had_lightning").mkdir(parents=True)
    (other / "had_lightning" / "__init__.py").write_text("")
    (other / "pyproject.toml").write_text("")
    (other / "cache" / "bundled").mkdir(parents=True)  # it exists, and is still not ours to use
    assert localize(str(other / "cache" / "bundled")) == str(REPO_ROOT / "cache" / "bundled")
    assert localize(str(tmp_path)) == str(tmp_path)  # the user's own folder stays
    old = to_container(cfg)
    old["data"].update(cache_dir=str(other / "cache" / "bundled"), sources=["/m/shared/data/mocap"])
    assert from_container(old).data.cache_dir == str(REPO_ROOT / "cache" / "bundled")
    assert from_container(old).data.sources == [mocap_root()]


def test_the_shipped_run_configs_hold_no_absolute_path() -> None:
    from had_lightning.config import PATH_KEYS

    for path in (Path(__file__).resolve().parents[1] / "pretrained").glob("*/config.yaml"):
        stored = yaml.safe_load(path.read_text())
        for key in PATH_KEYS:
            try:
                value = _get(stored, key)
            except KeyError:  # a key newer than the run (train.branch_from): nothing stored
                continue
            for item in value if isinstance(value, list) else [value]:
                assert item is None or not Path(item).is_absolute(), (path, key, item)


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("train.precision=fp17", "train.precision"),
        ("train.max_epochs=-3", "train.max_epochs"),
        ("train.max_epochs=0", "train.max_epochs"),
        ("train.max_steps=0", "train.max_steps"),
        ("train.checkpoint_every_n_steps=-1", "train.checkpoint_every_n_steps"),
        ("data.batch_size=0", "data.batch_size"),
        ("data.samples_per_epoch=8", "data.samples_per_epoch"),  # fewer than one batch of 64
        ("eval.every_n_epochs=0", "eval.every_n_epochs"),
        ("trainer.accelerator=tpu9", "trainer.accelerator"),
    ],
)
def test_a_value_out_of_range_is_one_line_naming_the_key(override: str, key: str) -> None:
    assert f"'{key}'" in _one_line_error([], [override])
    assert load_config([], ["train.max_epochs=-1", "train.max_steps=10"]).train.max_epochs == -1  # -1: no epoch limit
