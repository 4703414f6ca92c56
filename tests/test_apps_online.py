"""The streaming reconstructor: push equals the batched measurement, causality, tracking loss, latency."""

from __future__ import annotations

import json
import math

import pytest
import torch

from apps_support import WINDOW, load_tiny, one_thread, tiny_run
from had_lightning.apps.online import StreamingReconstructor, online_predictions, stream_sparse
from had_lightning.apps.online_eval import measure_latency, split_takes
from had_lightning.apps.reconstruct import pose_from_rot6d
from had_lightning.cli import main as cli_main
from had_lightning.data.dataset import MotionCache
from had_lightning.diffusion import composite_sample
from had_lightning.geometry import MOTION_DIM, Joint, matrix_to_quaternion, quaternion_to_matrix
from had_lightning.inference import NoiseMode, predictor, sampler_denoisers, window_generators

FRAMES = WINDOW + 30  # past the point where the window fills


@pytest.fixture(scope="module")
def module(tmp_path_factory, prepared_cache):
    return load_tiny(tiny_run(tmp_path_factory, prepared_cache))


@pytest.fixture(scope="module")
def take(prepared_cache):
    return split_takes(MotionCache(prepared_cache), "test")[0]


@pytest.fixture(autouse=True)
def _one_thread():
    with one_thread():
        yield


def push_all(streamer, positions, quaternions):
    streamer.reset()
    return [streamer.push(p, q) for p, q in zip(positions, quaternions)]


def test_sampler_denoisers_are_what_the_module_predictor_runs(module):
    # The online predictor rebuilds the module's sampler; with the protocol's per-window
    # generators it must give the module's own numbers.
    sparse = torch.randn(3, WINDOW, 54)
    for name in ("had", "han_sp", "amr_only"):
        denoisers, config = sampler_denoisers(module, name)
        with torch.no_grad():
            x0 = composite_sample(denoisers, sparse, module.schedule, config, window_generators(sparse, module.cfg.eval.seed),
                                  motion_dim=MOTION_DIM, upper_mask=module.upper_mask)
        assert torch.allclose(x0 * module.std + module.mean, module.predictor(name)(sparse), atol=1e-6), name


@pytest.mark.parametrize("noise", [NoiseMode.fixed, NoiseMode.per_window])
def test_push_equals_the_batched_online_predictions(module, take, noise):
    positions, rotations = take.positions[:FRAMES], take.rotations[:FRAMES]
    valid = torch.ones(FRAMES, 3, dtype=torch.bool)
    valid[40:60, 1] = False  # a lost left hand in the middle
    quats = matrix_to_quaternion(rotations).clone()
    quats[~valid] = float("nan")
    poses = push_all(StreamingReconstructor(module, noise=noise), positions, quats)
    # The rotations the stream sees, bit for bit (per-window noise is seeded by the input's bytes).
    seen = quaternion_to_matrix(matrix_to_quaternion(rotations))
    rows = stream_sparse(positions, seen, valid)
    rot6d = online_predictions(predictor(module, "had", noise=noise), rows, WINDOW, batch_size=16)
    from had_lightning.apps.online import held_positions

    _, _, joints = pose_from_rot6d(rot6d, module.offsets.double(), held_positions(positions, valid)[:, 0])
    stream = torch.stack([p.positions for p in poses])
    assert float((stream - joints).abs().max()) < 1e-4
    assert [bool(p.held[1]) for p in poses] == (~valid[:, 1]).tolist()


def test_stream_rows_are_the_protocol_rows(take):
    rows = stream_sparse(take.positions, take.rotations)
    assert torch.allclose(rows[1:].float(), take.features.sparse, atol=1e-5)
    assert torch.equal(rows[0, 45:54], torch.zeros(9, dtype=rows.dtype))  # frame 0: no velocity


def test_outputs_never_read_the_future(module, take):
    positions, quats = take.positions[:FRAMES].clone(), matrix_to_quaternion(take.rotations[:FRAMES])
    streamer = StreamingReconstructor(module)
    first = push_all(streamer, positions, quats)
    positions[60:] += 0.5  # a different future
    second = push_all(streamer, positions, quats)
    assert all(torch.equal(a.positions, b.positions) for a, b in zip(first[:60], second[:60]))
    assert not torch.equal(first[70].positions, second[70].positions)


def test_a_lost_or_frozen_hand_still_gives_a_pose_every_frame(module, take):
    positions, quats = take.positions[:150].clone(), matrix_to_quaternion(take.rotations[:150]).clone()
    positions[:5, 2] = float("nan")  # right hand not seen yet at the start
    positions[60:120, 1] = float("nan")  # left hand lost for 1 s
    quats[60:120, 1] = 0.0
    positions[80:140, 2] = positions[79, 2]  # right hand frozen
    poses = push_all(StreamingReconstructor(module), positions, quats)
    assert len(poses) == 150 and all(torch.isfinite(p.positions).all() for p in poses)
    assert [bool(p.held[1]) for p in poses] == [60 <= i < 120 for i in range(150)]
    assert all(bool(p.held[2]) == (i < 5) for i, p in enumerate(poses))
    # The head stays on the tracked head throughout.
    for i in (0, 70, 130):
        assert torch.allclose(poses[i].positions[Joint.head], take.positions[i, 0], atol=1e-6)


def test_latency_is_measured_per_pushed_frame(module, take):
    stats = measure_latency(StreamingReconstructor(module), take.positions, matrix_to_quaternion(take.rotations),
                            frames=30, warmup=3)
    assert 0 < stats.p50_ms <= stats.p99_ms <= stats.max_ms and stats.frames == 30 and stats.threads == 1
    assert 0 < stats.cpu_p50_ms <= stats.cpu_p99_ms


def test_stream_command_reports_online_offline_loss_and_latency(module, tmp_path_factory, prepared_cache, tmp_path, capsys):
    run = tiny_run(tmp_path_factory, prepared_cache)
    out = tmp_path / "stream.json"
    assert cli_main(["stream", "--run", str(run), "--cache", str(prepared_cache), "--max-takes", "1",
                     "--latency-frames", "10", "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    for side in ("offline", "online"):
        assert math.isfinite(report[side]["mpjpe"]) and report[side]["mpjpe"] > 0
    loss = report["loss"]
    assert loss["tracker"] == "left_hand" and loss["seconds"] == 1.0 and loss["takes"] == 1
    assert math.isfinite(loss["during"]["lost_joint_pe"])
    assert report["latency"]["p99_ms"] >= report["latency"]["p50_ms"] > 0
    text = capsys.readouterr().out
    assert "online (causal)" in text and "p50" in text and out.with_suffix(".md").exists()


def test_stream_a_file_with_gaps_repeats_and_a_dropped_tracker(module, take, tmp_path_factory, prepared_cache,
                                                               tmp_path, capsys):
    from had_lightning.apps.tracking_io import write_tracking

    frames = 150
    time = torch.arange(frames, dtype=torch.float64) / 60
    positions, quats = take.positions[:frames].clone(), matrix_to_quaternion(take.rotations[:frames]).clone()
    positions[110:130, 1] = float("nan")  # the left hand drops out for 20 frames
    keep = [i for i in range(frames) if not 50 <= i < 80]  # 30 frames missing: a 0.5 s gap in the stamps
    keep = keep[:90] + [keep[89], keep[89]] + keep[90:]  # one stamp sent three times
    path = tmp_path / "live.npz"
    write_tracking(path, time[keep].numpy(), positions[keep].numpy(), quats[keep].numpy())
    run = tiny_run(tmp_path_factory, prepared_cache)
    out = tmp_path / "live.json"
    assert cli_main(["stream", "--run", str(run), "--input", str(path), "--out", str(out)]) == 0
    report = json.loads(out.read_text())
    assert report["frames"] == len(keep) == 122
    assert report["max_runs_per_push"] == 1  # the latency bound: no push ever runs the model twice
    assert report["model_runs"] == len(keep) - 2  # the repeated stamps cost nothing
    assert report["repeated"] == [90, 91]  # file frames 90, 91 repeat frame 89's stamp
    assert report["gaps"] == [{"frame": 50, "time_s": pytest.approx(80 / 60), "missing": 30}]
    # 20 frames lost, two of them sent three times: 22 file frames show the hand held.
    assert report["held"] == [{"tracker": "left_hand", "first_frame": 80, "frames": 22, "start_s": pytest.approx(110 / 60)}]
    assert report["after_gap_max_ms"] > 0
    text = capsys.readouterr().out
    assert "held left_hand: 22 frame(s) from frame 80" in text and "gap: 30 frame(s) missing before frame 50" in text


def test_the_frame_after_a_gap_has_no_velocity(module, take):
    positions, quats = take.positions[:80], matrix_to_quaternion(take.rotations[:80])
    streamer = StreamingReconstructor(module)
    rows = []
    for i in list(range(40)) + list(range(60, 80)):  # frames 40..59 never arrive
        pose = streamer.push(positions[i], quats[i], time=i / 60)
        rows.append(streamer.rows[-1])
        assert pose.gap_frames == (20 if i == 60 else 0) and pose.calls == 1
    after = rows[40]
    assert torch.equal(after[45:54], torch.zeros(9, dtype=after.dtype))  # no jump over the missing 1/3 s
    assert not torch.equal(rows[41][45:54], torch.zeros(9, dtype=after.dtype))


def test_the_hand_loss_skips_takes_too_short_for_its_second_after(module, take):
    # A take with room for a window and the two seconds in all, but not for the two seconds
    # after its middle (as many bandai2 takes are), is left out rather than read past its end.
    from had_lightning.apps.online_eval import Take, hand_loss, shortest_loss_take

    fixed = predictor(module, "had", noise=NoiseMode.fixed)
    span = 60  # frames: the default 1 s at 60 fps
    frames = 2 * span + WINDOW + 32  # 200: a window and 2 s fit, but the middle is 100 frames from the end
    assert frames < shortest_loss_take(span, WINDOW) <= 4 * span
    assert take.positions.shape[0] >= 4 * span
    short = Take(take.name, take.positions[:frames], take.rotations[:frames], take.features, take.offsets)
    with pytest.raises(ValueError, match=r"no take is long enough \(239 frames\)"):
        hand_loss(fixed, [short], WINDOW)
    result = hand_loss(fixed, [short, take], WINDOW)
    assert result.takes == 1 and math.isfinite(result.after["lost_joint_pe"])
