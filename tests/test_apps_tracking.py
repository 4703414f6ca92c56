"""Tracking files: the three formats, the checks and repairs, 60 fps, conventions, calibration."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from apps_support import EXAMPLE_CSV
from had_lightning.apps.device import (
    UNITY_TO_MODEL,
    Calibration,
    Convention,
    TrackingError,
    from_unity,
    load_calibration,
    standing_rotation,
    to_unity,
    tpose_calibration,
)
from had_lightning.apps.tracking_io import load_tracking, prepare_tracking, read_tracking, write_tracking
from had_lightning.data.retarget import Y_UP_TO_Z_UP
from had_lightning.geometry import TRACKERS, axis_angle_to_matrix, forward_kinematics, geodesic_angle, quaternion_to_matrix


def random_rotations(*shape: int, seed: int = 0) -> torch.Tensor:
    gen = torch.Generator().manual_seed(seed)
    return axis_angle_to_matrix(torch.randn(*shape, 3, generator=gen, dtype=torch.float64) * 1.5)


def synthetic_take(frames: int = 120, fps: float = 60.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smooth (T,), (T, 3, 3), (T, 3, 4): trackers moving on circles, turning steadily."""
    t = np.arange(frames) / fps
    phase = np.array([0.0, 1.0, 2.0])
    pos = np.stack([0.3 * np.cos(t[:, None] + phase), 0.3 * np.sin(t[:, None] + phase), 1.2 + 0.1 * np.sin(2 * t[:, None] + phase)], -1)
    axis = torch.tensor([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], dtype=torch.float64)
    angle = torch.from_numpy(t)[:, None, None] * 0.8 + torch.arange(3.0, dtype=torch.float64)[None, :, None]
    start = random_rotations(3, seed=seed)
    # The head starts upright (body +Y on world +Z, tilted a little): a headset that is not
    # upright while a reading of its numbers would be is refused (plausibility, issue #24).
    start[0] = torch.from_numpy(Y_UP_TO_Z_UP) @ axis_angle_to_matrix(torch.tensor([0.2, 0.5, 0.1], dtype=torch.float64))
    rot = axis_angle_to_matrix(axis[None] * angle) @ start  # (T, 3, 3, 3)
    from had_lightning.geometry import matrix_to_quaternion

    return t, pos, matrix_to_quaternion(rot).numpy()


@pytest.mark.parametrize("suffix", [".csv", ".json", ".npz"])
def test_formats_round_trip(tmp_path, suffix):
    time, pos, quat = synthetic_take()
    path = tmp_path / f"take{suffix}"
    write_tracking(path, time, pos, quat)
    raw = read_tracking(path)
    assert raw.num_frames == len(time)
    np.testing.assert_allclose(raw.time, time, atol=1e-6)
    np.testing.assert_allclose(raw.positions, pos, atol=1e-6)
    np.testing.assert_allclose(raw.quaternions, quat, atol=1e-6)
    tracking = prepare_tracking(raw)
    assert tracking.notes == [] and tracking.num_frames == len(time)
    np.testing.assert_allclose(tracking.rotations.numpy(), quaternion_to_matrix(torch.from_numpy(quat)).numpy(), atol=1e-5)


def test_example_csv_is_a_clean_60fps_take():
    tracking = load_tracking(EXAMPLE_CSV)
    assert tracking.num_frames == 361 and tracking.notes == []
    assert EXAMPLE_CSV.stat().st_size < 500_000
    steps = torch.diff(tracking.time)
    assert torch.allclose(steps, torch.full_like(steps, 1 / 60), atol=1e-5)
    head_height = tracking.positions[:, 0, 2]
    assert 1.2 < float(head_height.mean()) < 1.9  # Z-up, metres: a standing adult's head joint


def _csv_with(tmp_path, edit) -> str:
    time, pos, quat = synthetic_take()
    edit(time, pos, quat)
    path = tmp_path / "edited.csv"
    write_tracking(path, time, pos, quat)
    return path


def test_missing_column_names_it(tmp_path):
    path = tmp_path / "cut.csv"
    time, pos, quat = synthetic_take()
    write_tracking(path, time, pos, quat)
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    drop = header.index("left_hand_qw")
    path.write_text("\n".join(",".join(c for k, c in enumerate(line.split(",")) if k != drop) for line in lines))
    with pytest.raises(TrackingError, match="missing column.*left_hand_qw"):
        read_tracking(path)


def test_lost_samples_fail_or_are_held(tmp_path):
    def lose(time, pos, quat):
        pos[10:20, 1] = np.nan

    path = _csv_with(tmp_path, lose)
    with pytest.raises(TrackingError, match=r"left_hand is lost in 10 frame\(s\).*frame 10.*--fill-gaps") as err:
        load_tracking(path)
    assert "\n" not in str(err.value)
    tracking = load_tracking(path, fill_gaps=True)
    assert torch.isfinite(tracking.positions).all()
    assert torch.equal(tracking.positions[10:20, 1], tracking.positions[9, 1].expand(10, 3))
    assert torch.equal(tracking.rotations[10:20, 1], tracking.rotations[9, 1].expand(10, 3, 3))
    assert any("left_hand" in n and "10 lost" in n for n in tracking.notes)


def test_lost_from_the_start_takes_the_first_valid_pose(tmp_path):
    def lose(time, pos, quat):
        quat[:5, 2] = 0.0  # a zero quaternion is no orientation

    tracking = load_tracking(_csv_with(tmp_path, lose), fill_gaps=True)
    assert torch.equal(tracking.rotations[:5, 2], tracking.rotations[5, 2].expand(5, 3, 3))


def test_non_unit_quaternions_are_renormalised_with_a_note(tmp_path):
    clean = load_tracking(_csv_with(tmp_path, lambda t, p, q: None))

    def scale(time, pos, quat):
        quat[:, 0] *= 1.1

    tracking = load_tracking(_csv_with(tmp_path, scale))
    assert any("renormalised 120 quaternion" in n for n in tracking.notes)
    assert torch.allclose(tracking.rotations, clean.rotations, atol=1e-5)


@pytest.mark.parametrize("where,message", [(30, "goes backwards at frame 30"), (31, "repeats at frame 31")])
def test_time_must_increase(tmp_path, where, message):
    def edit(time, pos, quat):
        time[where] = time[where - 2] if message.startswith("goes") else time[where - 1]

    with pytest.raises(TrackingError, match=message):
        load_tracking(_csv_with(tmp_path, edit))


def test_other_rates_are_resampled_to_60fps(tmp_path):
    for fps in (30.0, 120.0, 90.0):
        time, pos, quat = synthetic_take(frames=int(2 * fps), fps=fps)
        path = tmp_path / f"at{int(fps)}.npz"
        write_tracking(path, time, pos, quat)
        tracking = load_tracking(path)
        expected = int(math.floor((time[-1] - time[0]) * 60 + 1e-6)) + 1
        assert tracking.num_frames == expected and any("resampled" in n for n in tracking.notes), fps
        assert torch.allclose(torch.diff(tracking.time), torch.full((expected - 1,), 1 / 60, dtype=torch.float64))
        # Where the 60 fps grid meets an input stamp, the input comes out unchanged.
        ratio = fps / 60 if fps >= 60 else None
        if ratio and float(ratio).is_integer():
            keep = slice(None, None, int(ratio))
            assert torch.allclose(tracking.positions, torch.from_numpy(pos[keep][:expected]), atol=1e-9)
        if fps == 30.0:
            assert torch.allclose(tracking.positions[::2], torch.from_numpy(pos), atol=1e-9)
            # In between: half-way (linear) positions, and a rotation half-way between its neighbours.
            mid = 0.5 * (pos[:-1] + pos[1:])
            assert torch.allclose(tracking.positions[1::2], torch.from_numpy(mid), atol=1e-9)
            a, b = tracking.rotations[0:-2:2], tracking.rotations[2::2]
            half = geodesic_angle(a, tracking.rotations[1:-1:2])
            assert torch.allclose(half, 0.5 * geodesic_angle(a, b), atol=1e-6)


def test_stamp_jitter_within_tolerance_keeps_the_frames(tmp_path):
    time, pos, quat = synthetic_take()
    time = time + np.random.default_rng(0).uniform(-3e-4, 3e-4, len(time))  # +-0.3 ms
    path = tmp_path / "jitter.npz"
    write_tracking(path, time, pos, quat)
    tracking = load_tracking(path)
    assert tracking.notes == [] and torch.allclose(tracking.positions, torch.from_numpy(pos))


def test_too_slow_a_rate_is_refused(tmp_path):
    time, pos, quat = synthetic_take(frames=40, fps=10.0)
    path = tmp_path / "slow.npz"
    write_tracking(path, time, pos, quat)
    with pytest.raises(TrackingError, match="10 fps; at least 20"):
        load_tracking(path)


def test_unity_formulas_and_round_trip():
    gen = torch.Generator().manual_seed(1)
    pos = torch.randn(50, 3, 3, generator=gen, dtype=torch.float64)
    rot = random_rotations(50, 3, seed=2)
    u_pos, u_quat = to_unity(pos, rot)
    back_pos, back_rot = from_unity(u_pos, u_quat)
    assert torch.allclose(back_pos, pos, atol=1e-12) and torch.allclose(back_rot, rot, atol=1e-10)
    # The documented formulas: p = (x, z, y); (-qx, -qz, -qy, qw) is M R(q) M.
    assert torch.equal(u_pos[..., [0, 2, 1]], pos)
    q = torch.nn.functional.normalize(torch.randn(100, 4, generator=gen, dtype=torch.float64), dim=-1)
    m = UNITY_TO_MODEL
    world = torch.stack([-q[:, 0], -q[:, 2], -q[:, 1], q[:, 3]], -1)
    assert torch.allclose(quaternion_to_matrix(world), m @ quaternion_to_matrix(q) @ m, atol=1e-12)


def test_unity_camera_becomes_an_upright_head_facing_forward():
    # A Unity camera 1.6 m up, identity rotation: looking along Unity +z, up +y, right +x.
    pos, rot = from_unity(torch.tensor([0.2, 1.6, 0.5], dtype=torch.float64), torch.tensor([0.0, 0.0, 0.0, 1.0], dtype=torch.float64))
    assert torch.allclose(pos, torch.tensor([0.2, 0.5, 1.6], dtype=torch.float64))
    left, up, forward = rot[:, 0], rot[:, 1], rot[:, 2]  # SMPL body axes in the model's Z-up world
    assert torch.allclose(up, torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64))
    assert torch.allclose(forward, torch.tensor([0.0, 1.0, 0.0], dtype=torch.float64))  # Unity +z -> model +y
    assert torch.allclose(left, torch.tensor([-1.0, 0.0, 0.0], dtype=torch.float64))  # Unity right is +x


def test_unity_file_reads_like_its_amass_twin(tmp_path):
    time, pos, quat = synthetic_take()
    amass = tmp_path / "amass.csv"
    write_tracking(amass, time, pos, quat)
    u_pos, u_quat = to_unity(torch.from_numpy(pos), quaternion_to_matrix(torch.from_numpy(quat)))
    unity = tmp_path / "unity.csv"
    write_tracking(unity, time, u_pos.numpy(), u_quat.numpy())
    a, u = load_tracking(amass), load_tracking(unity, Convention.unity)
    assert torch.allclose(a.positions, u.positions, atol=1e-5) and torch.allclose(a.rotations, u.rotations, atol=1e-5)


def tpose_trackers(heading: float, offsets: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Trackers of the rest T-pose turned to ``heading`` (radians about Z), standing Z-up."""
    turn = axis_angle_to_matrix(torch.tensor([0.0, 0.0, heading], dtype=torch.float64))
    local = torch.eye(3, dtype=torch.float64).repeat(22, 1, 1)
    local[0] = turn @ torch.from_numpy(Y_UP_TO_Z_UP)
    fk = forward_kinematics(local, offsets, torch.tensor([0.3, -0.2, 0.95], dtype=torch.float64))
    return fk.positions[list(TRACKERS)], fk.rotations[list(TRACKERS)]


def test_tpose_calibration_recovers_the_joint_orientations():
    offsets = torch.zeros(22, 3, dtype=torch.float64)
    from had_lightning.geometry import PARENTS

    # A plausible body: bones along +-X for the arms, +Y up the spine, -Y down the legs.
    for j, parent in enumerate(PARENTS):
        if parent >= 0:
            offsets[j] = torch.tensor([0.15 * (1 if j in (13, 16, 18, 20) else -1 if j in (14, 17, 19, 21) else 0),
                                       0.12 if j in (3, 6, 9, 12, 15) else -0.2 if j in (1, 2, 4, 5, 7, 8, 10, 11) else 0.0,
                                       0.0], dtype=torch.float64)
    true_pos, true_rot = tpose_trackers(0.7, offsets)
    device_fix = random_rotations(3, seed=5)  # what each device's own axes are, in the joint's frame
    device_rot = true_rot @ device_fix.transpose(-1, -2)
    calibration = tpose_calibration(true_pos, device_rot)
    _, fixed = calibration.apply(true_pos, device_rot)
    assert torch.allclose(fixed, true_rot, atol=1e-10)
    # The same fix holds at any other pose of the devices.
    other = random_rotations(3, seed=6)
    _, again = calibration.apply(true_pos, other @ device_fix.transpose(-1, -2))
    assert torch.allclose(again, other, atol=1e-10)
    assert torch.allclose(standing_rotation(true_pos[1] - true_pos[2]), true_rot[0], atol=1e-10)


def test_tpose_calibration_refuses_hands_together():
    pos = torch.tensor([[0.0, 0.0, 1.6], [0.1, 0.0, 1.0], [-0.1, 0.0, 1.0]], dtype=torch.float64)
    with pytest.raises(TrackingError, match="hands are 0.20 m apart"):
        tpose_calibration(pos, torch.eye(3, dtype=torch.float64).repeat(3, 1, 1))


def test_calibration_file_round_trip(tmp_path):
    calibration = Calibration(random_rotations(3, seed=7), torch.tensor([[0.0, -0.05, -0.1], [0, 0, 0], [0.01, 0, 0]],
                                                                           dtype=torch.float64))
    path = tmp_path / "calibration.json"
    path.write_text(json.dumps(calibration.to_json()))
    back = load_calibration(path)
    assert torch.allclose(back.rotations, calibration.rotations, atol=1e-12)
    assert torch.allclose(back.offsets, calibration.offsets)
    pos, rot = back.apply(torch.zeros(3, 3, dtype=torch.float64), torch.eye(3, dtype=torch.float64).repeat(3, 1, 1))
    assert torch.allclose(pos[0], calibration.rotations[0] @ calibration.offsets[0])
