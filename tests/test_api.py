"""The Python API: the README's example runs as written, and it is the command's own path."""

from __future__ import annotations

import re

import numpy as np
import torch

from apps_support import EXAMPLE_CSV, REPO, one_thread

README = REPO / "README.md"


def readme_example() -> str:
    """The first ```python block of the README's "Python API" section."""
    text = README.read_text()
    section = text[text.index("## Python API"):]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_readme_example_runs_and_its_numbers_hold(mocap_root, monkeypatch, capsys):
    code = readme_example().replace("../shared/data/mocap", str(mocap_root))
    monkeypatch.chdir(REPO)
    scope: dict = {}
    with one_thread():
        exec(compile(code, "README.md (Python API)", "exec"), scope)
    body, pose, scores, mine, truth = (scope[k] for k in ("body", "pose", "scores", "mine", "truth"))
    assert body.positions.shape == (360, 22, 3) and body.local_rotations.shape == (360, 22, 3, 3)
    assert body.root_translation.shape == (360, 3) and body.time.shape == (360,)
    # The head is on the tracked head, the pose of a pushed frame is a body.
    assert torch.allclose(body.positions[:, 15], body.tracker_positions[:, 0], atol=1e-9)
    assert pose.positions.shape == (22, 3) and not bool(pose.held.any())
    # The scores are the protocol's formulas on these arrays: MPJPE is the mean joint distance.
    mpjpe = float((mine.positions - truth.positions[:600]).norm(dim=-1).mean()) * 100.0
    assert abs(scores["mpjpe"] - mpjpe) < 1e-9
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == "torch.Size([360]) torch.Size([360, 22, 3, 3]) torch.Size([360, 3]) torch.Size([360, 22, 3])"
    assert printed[-1].startswith(f"MPJPE {scores['mpjpe']:.2f} cm")


def test_the_api_is_the_commands_path(tmp_path):
    import had_lightning
    from had_lightning.apps.reconstruct import load_npz
    from had_lightning.apps.tracking_io import read_tracking
    from had_lightning.cli import main as cli_main

    raw = read_tracking(EXAMPLE_CSV)
    with one_thread():
        model = had_lightning.load_pretrained("had_default")
        # numpy and torch arrays alike
        body = had_lightning.reconstruct(torch.from_numpy(raw.time), torch.from_numpy(raw.positions),
                                         torch.from_numpy(raw.quaternions), model=model)
        assert cli_main(["reconstruct", "--run", str(REPO / "pretrained" / "had_default"), "--input", str(EXAMPLE_CSV),
                         "--output", str(tmp_path / "take.npz")]) == 0
    written = load_npz(tmp_path / "take.npz")
    assert torch.allclose(written.positions, body.positions.float().double())
    assert torch.allclose(written.root_translation, body.root_translation, atol=1e-12)


def test_protocol_metrics_takes_numpy(tmp_path):
    import had_lightning
    from had_lightning.metrics import protocol_metrics

    gen = torch.Generator().manual_seed(0)
    gt = torch.randn(20, 22, 3, generator=gen, dtype=torch.float64)
    pred = gt + 0.01 * torch.randn(20, 22, 3, generator=gen, dtype=torch.float64)
    gt6, pred6 = torch.randn(20, 132, generator=gen, dtype=torch.float64), torch.randn(20, 132, generator=gen, dtype=torch.float64)
    ours = had_lightning.protocol_metrics(pred.numpy(), gt.numpy(), pred6.numpy(), gt6.numpy())
    assert ours == protocol_metrics(pred, gt, pred6, gt6)


def test_load_pretrained_names_what_exists():
    import pytest

    import had_lightning

    with pytest.raises(FileNotFoundError, match=r"pretrained/: \[.*'had_default'"):
        had_lightning.load_pretrained("no_such_model")
    assert np.isclose(float(had_lightning.load_pretrained(REPO / "pretrained" / "had_default").cfg.data.window), 196)
