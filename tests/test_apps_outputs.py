"""Output files: the ``.npz`` is an AMASS take (key by key, read back by AMASS's reader and ours),
and an existing file is replaced only when it is ours (or with ``--force``)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from apps_support import EXAMPLE_CSV, REPO, one_thread
from had_lightning.apps.reconstruct import load_npz, write_outputs
from had_lightning.apps.tracking_io import read_tracking
from had_lightning.cli import main as cli_main
from had_lightning.geometry import JOINT_NAMES, forward_kinematics, rest_positions

RUN = str(REPO / "pretrained" / "had_default")


@pytest.fixture(scope="module")
def body():
    import had_lightning

    raw = read_tracking(EXAMPLE_CSV)
    with one_thread():
        return had_lightning.reconstruct(raw.time[:241], raw.positions[:241], raw.quaternions[:241], model="had_default")


def test_npz_follows_the_amass_schema_key_by_key(body, tmp_path):
    [path] = write_outputs(body, [tmp_path / "take.npz"])
    frames = body.num_frames
    with np.load(path, allow_pickle=False) as z:
        # AMASS (SMPL-H): what AMASS-reading tools look up.
        assert z["poses"].shape == (frames, 156) and z["poses"].dtype == np.float64
        assert np.allclose(z["poses"][:, 66:], 0.0)  # the hands: SMPL-H's 30 hand joints, zero
        assert z["trans"].shape == (frames, 3) and z["trans"].dtype == np.float64
        assert z["betas"].shape == (16,) and np.all(z["betas"] == 0)
        assert str(z["gender"]) == "neutral" and z["gender"].dtype.kind == "U"
        assert z["mocap_framerate"].shape == () and float(z["mocap_framerate"]) == 60.0
        # The body joints are axis-angle local rotations (joint 0 global), AMASS's order = JOINT_NAMES.
        from had_lightning.geometry import axis_angle_to_matrix

        rotations = axis_angle_to_matrix(torch.from_numpy(z["poses"][:, :66]).unflatten(-1, (22, 3)))
        assert torch.allclose(rotations, body.local_rotations, atol=1e-9)
        assert np.allclose(z["trans"], body.root_translation.numpy())
        # The project's extra keys.
        assert z["joints"].shape == (frames, 22, 3) and z["offsets"].shape == (22, 3)
        assert list(z["joint_names"]) == list(JOINT_NAMES) and z["time"].shape == (frames,)
        assert z["tracker_positions"].shape == (frames, 3, 3) and z["tracker_rotations"].shape == (frames, 3, 3, 3)
        assert str(z["method"]) == "had" and str(z["writer"]).startswith("had_lightning ")
        assert set(z.files) == {"poses", "trans", "betas", "gender", "mocap_framerate", "joints", "offsets",
                                "joint_names", "time", "tracker_positions", "tracker_rotations", "method", "writer"}
    # AMASS's reader (the one `data prepare` uses) reads it as a take: rest pelvis + trans is the root.
    from had_lightning.data.amass import read_amass

    rest = rest_positions(body.offsets).numpy()
    source = read_amass(path, rest)
    assert source.fps == 60.0 and source.local_rotations.shape == (frames, 22, 3, 3)
    offsets = torch.from_numpy(source.skeleton.offsets)  # root entry: the rest pelvis
    joints = forward_kinematics(torch.from_numpy(source.local_rotations), offsets,
                                torch.from_numpy(source.root_translation) - offsets[0]).positions
    assert float((joints - body.positions).norm(dim=-1).max()) < 1e-5
    # ... and so does ours (render --reconstruction).
    back = load_npz(path)
    assert torch.allclose(back.positions, body.positions, atol=1e-6)
    assert torch.allclose(back.local_rotations, body.local_rotations, atol=1e-9)


def test_an_existing_output_is_replaced_only_when_ours_or_forced(tmp_path, capsys):
    from had_lightning.apps.tracking_io import write_tracking

    raw = read_tracking(EXAMPLE_CSV)
    take = tmp_path / "take.npz"
    write_tracking(take, raw.time[:200], raw.positions[:200], raw.quaternions[:200])
    out = tmp_path / "take.bvh"
    out.write_text("my notes, not a BVH\n")
    argv = ["reconstruct", "--run", RUN, "--threads", "1", "--input", str(take), "--output", str(out)]
    assert cli_main(argv) == 2
    assert "was not written by had_lightning; pass --force" in capsys.readouterr().err
    assert out.read_text() == "my notes, not a BVH\n"
    assert cli_main(argv + ["--force"]) == 0
    first = out.read_text()
    assert first.startswith("HIERARCHY\nROOT pelvis")
    assert cli_main(argv + ["--online"]) == 0  # ours now: replaced without --force
    assert out.read_text() != first


def test_long_commands_report_progress_in_a_log(tmp_path, monkeypatch, capsys):
    """Without a terminal, progress is a line every LOG_EVERY_S seconds (0 here: every step)."""
    from had_lightning.apps import progress
    from had_lightning.apps.tracking_io import write_tracking

    monkeypatch.setattr(progress, "LOG_EVERY_S", 0.0)
    raw = read_tracking(EXAMPLE_CSV)
    take = tmp_path / "take.npz"
    write_tracking(take, raw.time[:200], raw.positions[:200], raw.quaternions[:200])
    with one_thread():
        assert cli_main(["reconstruct", "--run", RUN, "--input", str(take), "--output", str(tmp_path / "t.npz")]) == 0
        assert cli_main(["render", "--reconstruction", str(tmp_path / "t.npz"), "--output", str(tmp_path / "t.gif"),
                         "--max-frames", "3", "--stride", "30", "--dpi", "30"]) == 0
    err = capsys.readouterr().err.splitlines()
    assert "reconstruct: 199/199 frames (100.0 %)" in err
    assert [l for l in err if l.startswith("render t.gif:")] == [f"render t.gif: {k}/3 frames ({100 * k / 3:.1f} %)"
                                                                 for k in (1, 2, 3)]
