"""Clean stops (issue #24, item 6): SIGTERM to a real ``reconstruct`` or ``data prepare``
process leaves no partial file behind; an interrupted prepare's finished takes are reused."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from had_lightning.data.cache import prepare
from had_lightning.data.integrity import JOURNAL
from had_lightning.data.splits import load_split
from had_lightning.apps.tracking_io import read_tracking, write_tracking

from apps_support import EXAMPLE_CSV, REPO

PRETRAINED = REPO / "pretrained" / "had_default"
#: How long a test waits for the process to get going (imports, the model) on a busy machine.
START_S = 240.0
SIGTERM_EXIT = 128 + signal.SIGTERM


def _start(*args: str) -> subprocess.Popen:
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-m", "had_lightning", *args], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for(proc: subprocess.Popen, ready, what: str) -> None:
    deadline = time.monotonic() + START_S
    while not ready():
        if proc.poll() is not None:
            out, err = proc.communicate()
            raise AssertionError(f"finished (rc {proc.returncode}) before {what}: {err[-2000:]}")
        if time.monotonic() > deadline:
            proc.kill()
            raise AssertionError(f"no {what} within {START_S:g} s")
        time.sleep(0.05)


def _long_take(path: Path, copies: int) -> None:
    """The example repeated ``copies`` times, one after the other (a long take of plausible motion)."""
    raw = read_tracking(EXAMPLE_CSV)
    step = float(raw.time[1] - raw.time[0])
    span = raw.num_frames * step
    time_ = np.concatenate([raw.time + k * span for k in range(copies)])
    write_tracking(path, time_, np.tile(raw.positions, (copies, 1, 1)), np.tile(raw.quaternions, (copies, 1, 1)))


def test_sigterm_during_reconstruct_leaves_no_partial_output(tmp_path: Path) -> None:
    take = tmp_path / "take.csv"
    _long_take(take, copies=60)  # 6 min at 60 fps: far longer than the seconds this test waits
    out = tmp_path / "out"
    out.mkdir()
    proc = _start("reconstruct", "--run", str(PRETRAINED), "--input", str(take), "--threads", "1",
                  "--output", str(out / "body.bvh"), "--output", str(out / "body.npz"))
    _wait_for(proc, lambda: any(p.name.endswith(".parts") for p in out.iterdir()), "partial outputs")
    time.sleep(0.5)  # well inside the writing
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == SIGTERM_EXIT, err
    assert err.strip().splitlines()[-1] == "error: stopped by SIGTERM: no output was written; its partial files are removed"
    assert list(out.iterdir()) == []


def test_sigterm_during_prepare_keeps_finished_takes_for_the_next_run(mocap_root: Path, tmp_path: Path) -> None:
    src, out = tmp_path / "src" / "01", tmp_path / "cache"
    src.mkdir(parents=True)
    shutil.copyfile(mocap_root / "cmu/asfamc/01/01.asf", src / "01.asf")
    amcs = sorted((mocap_root / "cmu/asfamc/01").glob("*.amc"))
    for amc in amcs:
        shutil.copyfile(amc, src / amc.name)
    split = tmp_path / "split.yaml"
    split.write_text("default: train\n")
    proc = _start("data", "prepare", "--source", str(src.parent), "--out", str(out), "--split", str(split), "--quiet")
    _wait_for(proc, lambda: (out / JOURNAL).exists() and (out / JOURNAL).read_text().count("\n") >= 1, "a stored take")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == SIGTERM_EXIT, err
    assert err.strip().splitlines()[-1].startswith("error: stopped by SIGTERM: takes finished so far are kept")
    left = [p.name for p in out.rglob("*") if p.name.startswith(".") and p.name != JOURNAL]
    assert left == [], left  # no half-written take
    finished = (out / JOURNAL).read_text().count("\n")
    assert 1 <= finished < len(amcs)
    report = prepare([src.parent], out, load_split(split), progress=False)
    assert report.reused == finished and report.converted == len(amcs) - finished
    assert f"reused {finished} take(s) that an interrupted `data prepare` had finished" in report.notes


def _reconstruction_file(mocap_root: Path, path: Path) -> None:
    """A reconstruction ``.npz`` of a real take (its own truth as the body): something to render."""
    import torch

    from had_lightning.apps.reconstruct import Reconstruction, tracking_from_mocap, write_outputs
    from had_lightning.data.convert import ReaderOptions, convert_file

    take = mocap_root / "cmu/asfamc/01/01_06.amc"  # long enough to be stopped in the middle
    offsets = torch.from_numpy(convert_file(take, ReaderOptions()).offsets).double()
    tracking, truth = tracking_from_mocap(take, offsets)
    recon = Reconstruction(time=tracking.time[1:], local_rotations=truth.local_rotations,
                           root_translation=truth.positions[:, 0] - offsets[0], positions=truth.positions,
                           offsets=offsets, tracker_positions=tracking.positions[1:],
                           tracker_rotations=tracking.rotations[1:], method="truth")
    write_outputs(recon, [path])


def test_sigterm_during_render_leaves_no_partial_video(mocap_root: Path, tmp_path: Path) -> None:
    recon = tmp_path / "take.npz"
    _reconstruction_file(mocap_root, recon)
    out = tmp_path / "out"
    out.mkdir()
    video = out / "take.mp4"
    proc = _start("render", "--reconstruction", str(recon), "--output", str(video), "--stride", "1", "--dpi", "30",
                  "--threads", "1")
    _wait_for(proc, lambda: video.exists() and video.stat().st_size > 0, "a video being written")
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == SIGTERM_EXIT, err
    assert err.strip().splitlines()[-1] == "error: stopped by SIGTERM: the video being drawn is removed"
    assert list(out.iterdir()) == []
