"""``fit`` and ``test`` on bad configs and bad checkpoint files: one line, exit 2, nothing made.

Each case ends in exactly one ``error: ...`` line on stderr that names the key or the file
and the fault, exit code 2, and (for ``fit``) no run folder: the config, the machine, the
data and the output folder are all checked before anything is created.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from had_lightning import cli
from had_lightning.config import load_config, to_container

TINY = ["data.window=48", "han.latent_dim=16", "han.ife_blocks=1", "han.hmr_dim=8", "han.tfp_scales=[2,4]",
        "train.compile=false"]


@pytest.fixture(scope="module")
def good_checkpoint(tmp_path_factory) -> Path:
    """A real checkpoint of an untrained tiny HAD pair: state_dict + hyper-parameters, as fit writes."""
    from had_lightning.training.module import MotionModule

    module = MotionModule(to_container(load_config([], TINY)))
    path = tmp_path_factory.mktemp("ckpt") / "good.ckpt"
    torch.save({"state_dict": module.state_dict(), "hyper_parameters": dict(module.hparams), "epoch": 0,
                "global_step": 0}, path)
    return path


def _write(path: Path, content: bytes | str) -> Path:
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    return path


def _edited(good: Path, path: Path, edit) -> Path:
    ckpt = torch.load(good, weights_only=True)
    edit(ckpt)
    torch.save(ckpt, path)
    return path


def _truncated(good: Path, path: Path) -> Path:
    data = good.read_bytes()
    return _write(path, data[: len(data) // 2])


def _bad_yaml(tmp: Path) -> Path:
    return _write(tmp / "broken.yaml", "train:\n  max_epochs: [1, 2\n data: {")


# (id, argv from (tmp folder, good checkpoint, cache), words the one error line must hold)
CASES = [
    ("ckpt_empty", lambda t, g, c: ["test", "--ckpt", str(_write(t / "e.ckpt", b""))], ["e.ckpt", "empty"]),
    ("ckpt_text", lambda t, g, c: ["test", "--ckpt", str(_write(t / "t.ckpt", "not a checkpoint\n"))],
     ["t.ckpt", "text file"]),
    ("ckpt_truncated", lambda t, g, c: ["test", "--ckpt", str(_truncated(g, t / "half.ckpt"))],
     ["half.ckpt", "truncated"]),
    ("ckpt_no_hparams", lambda t, g, c: ["test", "--ckpt", str(_edited(g, t / "n.ckpt", lambda k: k.pop("hyper_parameters")))],
     ["n.ckpt", "no hyper-parameters"]),
    ("ckpt_foreign_hparams", lambda t, g, c: ["test", "--ckpt", str(_edited(
        g, t / "f.ckpt", lambda k: k.update(hyper_parameters={"lr": 0.1, "hidden": 64})))],
     ["f.ckpt", "without a had_lightning config", "hidden"]),
    ("ckpt_foreign_config", lambda t, g, c: ["test", "--ckpt", str(_edited(
        g, t / "c.ckpt", lambda k: k["hyper_parameters"].update(config={"encoder": {"layers": 4}})))],
     ["c.ckpt", "'encoder'"]),
    ("ckpt_missing", lambda t, g, c: ["test", "--ckpt", str(t / "absent.ckpt")], ["absent.ckpt"]),
    ("run_missing", lambda t, g, c: ["test", "--run", str(t / "no_run")], ["no_run"]),
    ("test_threads", lambda t, g, c: ["test", "--ckpt", str(g), "--threads", "-2"], ["--threads -2"]),
    ("test_out_is_a_file", lambda t, g, c: ["test", "--ckpt", str(g), "--out", str(_write(t / "out.txt", "x"))],
     ["--out", "out.txt", "is a file"]),
    ("fit_bad_yaml", lambda t, g, c: ["fit", "-c", str(_bad_yaml(t)), f"run_dir={t / 'run'}"],
     ["broken.yaml", "not valid YAML"]),
    ("fit_precision", lambda t, g, c: ["fit", "train.precision=fp17", f"run_dir={t / 'run'}"],
     ["'train.precision'", "fp17"]),
    ("fit_gpu_here", lambda t, g, c: ["fit", "trainer.accelerator=gpu", f"run_dir={t / 'run'}"],
     ["'trainer.accelerator'", "no CUDA GPU"]),
    ("fit_negative_epochs", lambda t, g, c: ["fit", "train.max_epochs=-3", f"run_dir={t / 'run'}"],
     ["'train.max_epochs'", "-3"]),
    ("fit_batch_zero", lambda t, g, c: ["fit", "data.batch_size=0", f"run_dir={t / 'run'}"], ["'data.batch_size'"]),
    ("fit_window_too_long", lambda t, g, c: ["fit", f"data.cache_dir={c}", "data.window=100000", "data.auto_prepare=false",
                                             f"run_dir={t / 'run'}"], ["'data.window'", "longer than every training take"]),
    ("fit_no_sources", lambda t, g, c: ["fit", f"data.sources=[{t / 'nowhere'}]", f"data.cache_dir={t / 'cache'}",
                                        f"run_dir={t / 'run'}"], ["'data.sources'", "nowhere"]),
    ("fit_run_dir_is_a_file", lambda t, g, c: ["fit", f"run_dir={_write(t / 'taken', 'x')}"], ["run_dir", "is a file"]),
    ("fit_threads", lambda t, g, c: ["fit", f"run_dir={t / 'run'}", "--threads", "-2"], ["--threads -2"]),
]


@pytest.mark.parametrize(("argv", "words"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_fault_is_one_line_and_exit_2(argv, words, tmp_path, good_checkpoint, prepared_cache, capsys):
    if "trainer.accelerator=gpu" in argv(tmp_path, good_checkpoint, prepared_cache) and torch.cuda.is_available():
        pytest.skip("this machine has a GPU")
    args = argv(tmp_path, good_checkpoint, prepared_cache)
    before = sorted(p.name for p in tmp_path.iterdir())
    code = cli.main(args)
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, (code, err[-2000:])
    assert len(lines) == 1 and lines[0].startswith("error: "), err[-2000:]
    for word in words:
        assert word in lines[0], (word, lines[0])
    assert "Traceback" not in out + err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no run folder, no cache, no output
