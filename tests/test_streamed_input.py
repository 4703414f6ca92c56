"""``reconstruct``'s input stage streams (issue #24, item 10): the CSV is read block by block,
the numbers are those of the in-memory path, and the memory does not grow with the take."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from had_lightning.apps.api import tracking_from_arrays
from had_lightning.apps.device import TrackingError

from had_lightning.apps.reconstruct import window_groups
from had_lightning.apps.tracking_io import read_tracking, write_tracking
from had_lightning.apps.tracking_stream import StreamedTracking, csv_blocks
from had_lightning.evaluation.loop import make_windows

from apps_support import EXAMPLE_CSV, REPO

#: Small blocks, so the example's 361 frames cross several block boundaries.
ROWS = 50
#: Input rows built at a time in the memory test: 64 windows of the tiny model's N = 48.
TEST_ROWS_PER_CHUNK = 64 * 48
#: The short take of the memory test: past the first chunks, where the blocks held settle (7.2 min).
SHORT_FRAMES = 26_088


@pytest.mark.parametrize(("rows", "window", "batch"), [(1, 48, 4), (47, 48, 4), (48, 48, 4), (1000, 48, 3), (999, 196, 64)])
def test_window_groups_are_make_windows(rows: int, window: int, batch: int) -> None:
    groups = list(window_groups(rows, window, batch))
    plan = make_windows(rows, window)
    assert [w for g in groups for w in g] == plan and all(len(g) <= batch for g in groups)


def _take(tmp_path: Path, edit=None, fps: float | None = None) -> tuple[Path, tuple]:
    raw = read_tracking(EXAMPLE_CSV)
    time, pos, quat = raw.time.copy(), raw.positions.copy(), raw.quaternions.copy()
    if fps is not None:
        time = np.arange(len(time)) / fps
    if edit is not None:
        edit(time, pos, quat)
    path = tmp_path / "take.csv"
    write_tracking(path, time, pos, quat)
    back = read_tracking(path)
    return path, (back.time, back.positions, back.quaternions)


def _lose(time, pos, quat) -> None:
    pos[45:130, 1] = np.nan  # the left hand lost across two block boundaries
    quat[:3, 2] = 0.0  # the right hand lost from the start


@pytest.mark.parametrize("case", ["60 fps", "90 fps", "72 fps", "gaps", "tpose"])
def test_streamed_is_the_in_memory_take(tmp_path: Path, case: str) -> None:
    fps = {"90 fps": 90.0, "72 fps": 72.0}.get(case)
    path, arrays = _take(tmp_path, _lose if case == "gaps" else None, fps)
    spread = np.linalg.norm(arrays[1][:, 1, :2] - arrays[1][:, 2, :2], axis=-1)  # hands apart, horizontally
    options = {"fill_gaps": case == "gaps", "tpose_frame": int(np.argmax(spread)) if case == "tpose" else None}
    whole = tracking_from_arrays(*arrays, source=str(path), **options)
    streamed = StreamedTracking(csv_blocks(path, rows=ROWS), str(path), **options)
    assert streamed.num_frames == whole.num_frames and streamed.notes == whole.notes
    for lo, hi in ((0, whole.num_frames), (whole.num_frames - 70, whole.num_frames), (3, 140)):
        for mine, theirs in zip(streamed.frames(lo, hi), whole.frames(lo, hi)):
            torch.testing.assert_close(mine, theirs, atol=1e-12, rtol=0)


@pytest.mark.parametrize("edit", [
    lambda t, p, q: t.__setitem__(123, np.nan),
    lambda t, p, q: t.__setitem__(slice(200, None), t[200:] - 1.0),
    lambda t, p, q: p.__setitem__((150, 2, 0), 5e3),
    lambda t, p, q: p.__setitem__((180, 0), np.nan),
])
def test_streamed_faults_are_the_in_memory_ones(tmp_path: Path, edit) -> None:
    path, arrays = _take(tmp_path, edit)
    with pytest.raises(TrackingError) as whole:
        tracking_from_arrays(*arrays, source=str(path))
    with pytest.raises(TrackingError) as streamed:
        StreamedTracking(csv_blocks(path, rows=ROWS), str(path))
    assert str(streamed.value) == str(whole.value)


def _measure(csv: Path, whole: bool = False) -> dict:
    # A fixed mmap threshold: glibc's moving one keeps freed blocks resident at random, and the
    # peak would measure the allocator's history rather than what the stage holds.
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(REPO), MALLOC_MMAP_THRESHOLD_="65536")
    args = [sys.executable, "-m", "had_lightning.apps.input_memory", str(csv),
            "--rows-per-chunk", str(TEST_ROWS_PER_CHUNK)] + (["--whole"] if whole else [])
    done = subprocess.run(args, cwd=REPO, env=env, capture_output=True, text=True, timeout=600, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def _long_csv(path: Path, frames: int) -> None:
    """``frames`` of the example looped (a plausible take of any length), written fast."""
    raw = read_tracking(EXAMPLE_CSV)
    reps = -(-frames // raw.num_frames)
    time = np.arange(frames) / 60.0
    pos = np.tile(raw.positions, (reps, 1, 1))[:frames]
    quat = np.tile(raw.quaternions, (reps, 1, 1))[:frames]
    table = np.concatenate([time[:, None], np.concatenate([pos, quat], -1).reshape(frames, -1)], 1)
    from had_lightning.apps.tracking_files import csv_columns

    np.savetxt(path, table, fmt="%.6f", delimiter=",", header=",".join(csv_columns()), comments="")


def test_the_input_stage_memory_does_not_grow_with_the_take(tmp_path: Path) -> None:
    """10x the frames, under 1.2x the peak (the in-memory path: ~5x, measured in input_memory's doc)."""
    short, long = tmp_path / "short.csv", tmp_path / "long.csv"
    _long_csv(short, SHORT_FRAMES)
    _long_csv(long, 10 * SHORT_FRAMES)
    a, b = _measure(short), _measure(long)
    print(f"\ninput stage peak growth (streamed): {a['peak_growth_bytes'] / 1e6:.1f} MB for {a['frames']} frames, "
          f"{b['peak_growth_bytes'] / 1e6:.1f} MB for {b['frames']} frames")
    assert (a["frames"], b["frames"]) == (SHORT_FRAMES, 10 * SHORT_FRAMES)
    assert b["peak_growth_bytes"] < 1.2 * a["peak_growth_bytes"]


@pytest.mark.parametrize("online", [False, True])
def test_reconstruct_reads_a_streamed_take_as_the_whole(monkeypatch, online: bool) -> None:
    """The model's body from a streamed take is the in-memory take's, with every request trimming the blocks held."""
    import had_lightning
    from had_lightning.apps import tracking_stream
    from had_lightning.apps.reconstruct import reconstruct
    from had_lightning.apps.tracking_io import load_tracking

    from apps_support import one_thread

    monkeypatch.setattr(tracking_stream, "STREAM_BLOCK_FRAMES", 16)  # keep 16 frames behind a request, not 4096
    module = had_lightning.load_pretrained("had_default", steps=1)
    whole = load_tracking(EXAMPLE_CSV)
    streamed = StreamedTracking(csv_blocks(EXAMPLE_CSV, rows=ROWS), str(EXAMPLE_CSV))
    with one_thread():
        a = reconstruct(module, whole, online=online, batch_size=1 if not online else 32)
        b = reconstruct(module, streamed, online=online, batch_size=1 if not online else 32)
    for name in ("time", "local_rotations", "root_translation", "positions", "tracker_positions", "tracker_rotations"):
        torch.testing.assert_close(getattr(b, name), getattr(a, name), atol=0, rtol=0)
