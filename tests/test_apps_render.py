"""``render``: the video is real (frame count, frames that change), the plots are pictures."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from apps_support import EXAMPLE_CSV, load_tiny, one_thread, tiny_run
from had_lightning.apps import render
from had_lightning.apps.reconstruct import reconstruct, tracking_from_mocap
from had_lightning.cli import main as cli_main
from had_lightning.data.dataset import MotionCache

FRAMES = 6


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, prepared_cache):
    return tiny_run(tmp_path_factory, prepared_cache)


@pytest.fixture(scope="module")
def recon(run_dir, prepared_cache):
    """A reconstruction with its truth: the first test take, cut to 2 s."""
    module = load_tiny(run_dir)
    entry = MotionCache(prepared_cache).takes("test")[0]
    with one_thread():
        tracking, truth = tracking_from_mocap(entry["source_file"], module.offsets.double())
        keep = slice(0, 121)
        tracking.time, tracking.positions, tracking.rotations = tracking.time[keep], tracking.positions[keep], tracking.rotations[keep]
        truth.positions, truth.local_rotations = truth.positions[:120], truth.local_rotations[:120]
        return reconstruct(module, tracking, truth=truth)


def gif_frames(path) -> list[np.ndarray]:
    image = Image.open(path)
    frames = []
    for k in range(image.n_frames):
        image.seek(k)
        frames.append(np.asarray(image.convert("RGB")))
    return frames


def assert_moving_picture(frames: list[np.ndarray]) -> None:
    assert len(frames) == FRAMES
    assert frames[0].shape[0] > 100 and frames[0].shape[1] > 200
    for a, b in zip(frames, frames[1:]):
        assert (a != b).any(axis=-1).mean() > 1e-3  # more than a few pixels change from frame to frame
    assert len(np.unique(frames[0].reshape(-1, 3), axis=0)) > 20  # a picture, not a blank


def test_gif_has_the_frames_and_they_change(recon, tmp_path):
    result = render.render_video(recon, tmp_path / "clip.gif", stride=10, max_frames=FRAMES, dpi=40)
    assert result.format == "gif" and result.frames == FRAMES and result.path.exists()
    assert_moving_picture(gif_frames(result.path))


def test_mp4_without_ffmpeg_is_an_error_not_a_gif(recon, tmp_path, monkeypatch):
    monkeypatch.setattr(render, "ffmpeg_exe", lambda: None)
    with pytest.raises(ValueError, match="no ffmpeg to write MP4"):
        render.render_video(recon, tmp_path / "clip.mp4", stride=10, max_frames=FRAMES, dpi=40)
    assert list(tmp_path.iterdir()) == []


def test_mp4_has_the_frames_and_they_change(recon, tmp_path, monkeypatch):
    # No system ffmpeg needed: imageio-ffmpeg's own binary writes it (and reads it back here).
    import imageio_ffmpeg

    monkeypatch.setattr(render.shutil, "which", lambda name: None)
    assert render.ffmpeg_exe() == imageio_ffmpeg.get_ffmpeg_exe()
    result = render.render_video(recon, tmp_path / "clip.mp4", stride=10, max_frames=FRAMES, dpi=40)
    assert result.format == "mp4" and result.path.suffix == ".mp4"
    assert result.path.read_bytes()[4:8] == b"ftyp"  # an MP4 container
    reader = imageio_ffmpeg.read_frames(str(result.path))
    meta = next(reader)
    width, height = meta["size"]
    frames = [np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader]
    assert meta["codec"].startswith("h264")
    assert_moving_picture(frames)


def test_plots_and_still_are_pictures(recon, tmp_path):
    written = render.render_all(recon, tmp_path / "clip.gif", tmp_path / "plots", tmp_path / "still.png", stride=20,
                                max_frames=2, dpi=40)
    names = {p.name for p in written}
    assert names == {"clip.gif", "clip_joint_errors.png", "clip_timeline.png", "still.png"}
    for p in written[1:]:
        image = np.asarray(Image.open(p).convert("RGB"))
        assert image.shape[0] > 200 and len(np.unique(image.reshape(-1, 3), axis=0)) > 20, p


def test_render_command_from_the_example_csv(run_dir, tmp_path, capsys):
    with one_thread():
        assert cli_main(["render", "--run", str(run_dir), "--input", str(EXAMPLE_CSV), "--output", str(tmp_path / "v.gif"),
                         "--max-frames", "3", "--stride", "30", "--dpi", "40"]) == 0
    assert (tmp_path / "v.gif").exists() and (tmp_path / "v_timeline.png").exists()
    assert not (tmp_path / "v_joint_errors.png").exists()  # no truth in a tracking file
    capsys.readouterr()
    assert cli_main(["render", "--output", str(tmp_path / "w.gif")]) == 2
    assert capsys.readouterr().err.strip().startswith("error: give --reconstruction")
