"""The first hour: ``demo`` end to end, shipped run names wherever ``--run`` is, ``--version``,
and the API's batched input and smplx-style output."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from apps_support import EXAMPLE_CSV, REPO, one_thread
from had_lightning.cli import main as cli_main


@pytest.fixture(autouse=True)
def _one_thread():
    with one_thread():
        yield


@pytest.mark.slow
def test_demo_writes_every_output_and_they_open(tmp_path, mocap_root, capsys):
    import imageio_ffmpeg

    from had_lightning.apps.reconstruct import load_npz
    from had_lightning.data.bvh import read_bvh

    out = tmp_path / "demo"
    assert cli_main(["demo", "--out", str(out), "--threads", "1", "--mocap-root", str(mocap_root)]) == 0
    printed = capsys.readouterr().out
    assert "against the mocap: MPJPE" in printed and "next:" in printed and "make fit" in printed
    files = {p.name for p in out.iterdir()}
    assert {"salsa05.bvh", "salsa05_arm_ik.bvh", "salsa05.npz", "salsa05.mp4", "salsa05_timeline.png",
            "salsa05_joint_errors.png"} <= files
    ik_line = next(l for l in printed.splitlines() if "with --arm-ik" in l)
    hand = float(ik_line.split("Hand PE ")[1].split()[0])
    assert hand < 0.5, ik_line  # cm: the wrists on the trackers
    for name in files:
        assert str(out / name) in printed  # it says where each one is
    with np.load(out / "salsa05.npz") as z:
        assert {"poses", "trans", "betas", "mocap_framerate", "joints", "gt_joints"} <= set(z.files)
        assert z["poses"].shape == (360, 156)
    recon = load_npz(out / "salsa05.npz")
    mpjpe = float(recon.errors_cm().mean())
    assert f"MPJPE {mpjpe:.2f} cm" in printed and mpjpe < 20  # scored against the truth it wrote
    bvh = read_bvh(out / "salsa05.bvh")
    assert bvh.num_frames == 360 and bvh.fps == 60.0
    reader = imageio_ffmpeg.read_frames(str(out / "salsa05.mp4"))
    meta = next(reader)
    assert sum(1 for _ in reader) == 180 and meta["size"][0] > 100  # 360 frames at stride 2
    for name in ("salsa05_timeline.png", "salsa05_joint_errors.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_shipped_run_name_works_wherever_run_takes_a_folder(tmp_path, capsys):
    from had_lightning.inference.checkpoints import PRETRAINED_DIR, resolve_run

    assert resolve_run("had_default") == PRETRAINED_DIR / "had_default"
    assert resolve_run(str(REPO / "pretrained" / "agrol")) == REPO / "pretrained" / "agrol"
    with pytest.raises(FileNotFoundError, match="no run folder nope.*pretrained/ has: .*had_default"):
        resolve_run("nope")
    with pytest.raises(FileNotFoundError):
        resolve_run("runs/had_default")  # a path, not a name: never silently the shipped run
    out = tmp_path / "take.npz"
    assert cli_main(["reconstruct", "--run", "had_default", "--steps", "1", "--input", str(EXAMPLE_CSV),
                     "--output", str(out)]) == 0 and out.is_file()
    assert cli_main(["reconstruct", "--run", "nope", "--input", str(EXAMPLE_CSV), "--output", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: no run folder nope") and "agrol" in err[0]
    # `test` resolves it the same way (here up to the cache it is pointed at).
    assert cli_main(["test", "--run", "nope", "--quiet"]) == 2
    assert "no run folder nope" in capsys.readouterr().err


def test_version(capsys):
    import had_lightning

    with pytest.raises(SystemExit) as stop:
        cli_main(["--version"])
    assert stop.value.code == 0 and capsys.readouterr().out.strip() == f"had_lightning {had_lightning.__version__}"


def test_overlap_flag_is_checked_before_the_input_is_read(tmp_path, capsys):
    args = ["reconstruct", "--run", "had_default", "--input", str(tmp_path / "missing.csv"), "--output",
            str(tmp_path / "a.npz")]
    assert cli_main(args + ["--overlap", "196"]) == 2
    assert capsys.readouterr().err.strip() == ("error: --overlap must be from 0 to 195 (the model's window is 196 "
                                               "frames), got 196")
    assert cli_main(args + ["--overlap", "-1"]) == 2
    assert "--overlap must be at least 0" in capsys.readouterr().err


def test_the_api_takes_a_batch_and_returns_smplx_parameters():
    import had_lightning
    from had_lightning.apps.tracking_io import read_tracking
    from had_lightning.geometry import axis_angle_to_matrix, forward_kinematics

    raw = read_tracking(EXAMPLE_CSV)
    model = had_lightning.load_pretrained("had_default", steps=1)
    moved = raw.positions + np.array([1.0, -2.0, 0.0])  # the same dance, 2.2 m away
    positions, quaternions = np.stack([raw.positions, moved]), np.stack([raw.quaternions, raw.quaternions])
    one = had_lightning.reconstruct(raw.time, raw.positions, raw.quaternions, model=model)
    bodies = had_lightning.reconstruct(raw.time, positions, quaternions, model=model)
    assert len(bodies) == 2 and torch.allclose(bodies[0].positions, one.positions, atol=1e-9)
    params = had_lightning.reconstruct(raw.time, positions, quaternions, model=model, output="smplx")
    assert {k: tuple(v.shape) for k, v in params.items()} == {
        "global_orient": (2, 360, 3), "body_pose": (2, 360, 63), "transl": (2, 360, 3)}
    # The dict is the whole body: FK of its rotations through the skeleton, moved by transl, is it.
    for b, body in enumerate(bodies):
        rotations = axis_angle_to_matrix(torch.cat([params["global_orient"][b, :, None],
                                                    params["body_pose"][b].unflatten(-1, (21, 3))], dim=1))
        posed = forward_kinematics(rotations, body.offsets, params["transl"][b]).positions
        assert float((posed - body.positions).abs().max()) < 1e-6
    assert float((params["transl"][1] - params["transl"][0] - torch.tensor([1.0, -2.0, 0.0]).double())
                 .abs().max()) < 0.1  # moved with the trackers (up to its own noise: seeded by the input's bytes)
    with pytest.raises(ValueError, match="needs quaternions"):
        had_lightning.reconstruct(raw.time, positions, raw.quaternions, model=model)
