"""The protocol metrics: hand-computed cases, accumulation, and an independent reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
import roma
import torch
from scipy.spatial.transform import Rotation

from had_lightning.geometry import HANDS, LOWER_BODY, ROOT, UPPER_BODY, Joint
from had_lightning.metrics import (
    METRIC_DISPLAY_NAMES,
    METRIC_KEYS,
    METRIC_UNITS,
    MPJPE,
    MPJRE,
    MPJVE,
    TABLE1_KEYS,
    GeodesicRotationError,
    HandPE,
    Jitter,
    LowerJitter,
    LowerPE,
    ProtocolMetrics,
    Rot6dConversion,
    RootPE,
    UpperJitter,
    UpperPE,
    geodesic_rotation_error,
    jitter,
    mpjpe,
    mpjre,
    mpjve,
    protocol_metric_tensors,
    protocol_metrics,
    reference_matrix_to_axis_angle,
)

ERROR_KEYS = ("mpjre", "mpjpe", "mpjve", "hand_pe", "upper_pe", "lower_pe", "root_pe")
FPS = 60.0


def random_rot6d(rng: np.random.Generator, shape: tuple[int, ...]) -> torch.Tensor:
    """(*shape, 6) protocol 6D (first two columns) of uniformly random rotations, float64."""
    matrices = Rotation.random(int(np.prod(shape)), random_state=rng).as_matrix().reshape(*shape, 3, 3)
    return torch.from_numpy(np.concatenate([matrices[..., :, 0], matrices[..., :, 1]], axis=-1))


def random_positions(rng: np.random.Generator, num_frames: int) -> torch.Tensor:
    """(T, 22, 3) a smooth-ish random walk in metres, float64."""
    steps = rng.normal(scale=0.01, size=(num_frames, 22, 3))
    return torch.from_numpy(np.cumsum(steps, axis=0) + rng.normal(size=(1, 22, 3)))


def rotvec_rot6d(rotvecs: np.ndarray) -> torch.Tensor:
    """(..., 3) rotation vectors -> (..., 6) via scipy."""
    m = Rotation.from_rotvec(rotvecs.reshape(-1, 3)).as_matrix().reshape(*rotvecs.shape[:-1], 3, 3)
    return torch.from_numpy(np.concatenate([m[..., :, 0], m[..., :, 1]], axis=-1))


# --- Hand-computed cases --------------------------------------------------------------


def test_constant_one_cm_offset_gives_mpjpe_one_and_mpjve_zero():
    rng = np.random.default_rng(0)
    gt = random_positions(rng, 40)
    direction = torch.from_numpy(rng.normal(size=3))
    pred = gt + 0.01 * direction / direction.norm()  # every joint 1 cm away, every frame
    rot = random_rot6d(rng, (40, 22))
    values = protocol_metrics(pred, gt, rot, rot)
    for key in ("mpjpe", "hand_pe", "upper_pe", "lower_pe", "root_pe"):
        assert values[key] == pytest.approx(1.0, abs=1e-9)
    assert values["mpjve"] == pytest.approx(0.0, abs=1e-9)
    assert f"{values['mpjpe']:.2f}" == "1.00"


def test_constant_velocity_has_zero_jitter():
    rng = np.random.default_rng(1)
    start = torch.from_numpy(rng.normal(size=(1, 22, 3)))
    velocity = torch.from_numpy(rng.normal(size=(1, 22, 3)))  # m/s, per joint
    t = torch.arange(50, dtype=torch.float64)[:, None, None] / FPS
    positions = start + velocity * t
    assert float(jitter(positions)) == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("fps", [60.0, 30.0])
def test_cubic_motion_jitter_by_hand(fps):
    # x(s) = c s^3 (s in seconds) has third derivative 6c, and the third finite
    # difference of a cubic is exact: (6 c / fps^3) * fps^3 = 6c m/s^3 = 6c / 100 units.
    c = 50.0
    rng = np.random.default_rng(2)
    s = torch.arange(30, dtype=torch.float64) / fps
    positions = torch.from_numpy(rng.normal(size=(1, 22, 3))).repeat(30, 1, 1)  # static rest
    positions[..., 0] += c * s[:, None] ** 3  # every joint moves along world X
    expected = 6 * c / 100  # 3.0 in 10^2 m/s^3
    values = protocol_metrics(positions, positions.clone(), *(random_rot6d(rng, (30, 22)),) * 2, fps=fps)
    for key in ("jitter", "upper_jitter", "lower_jitter", "gt_jitter"):
        assert values[key] == pytest.approx(expected, rel=1e-9)


def test_jitter_is_of_the_prediction_only():
    rng = np.random.default_rng(3)
    gt = random_positions(rng, 30)
    pred = gt.clone()
    pred[..., 0] += 50.0 * (torch.arange(30, dtype=torch.float64)[:, None] / FPS) ** 3
    values = protocol_metrics(pred, gt, *(random_rot6d(rng, (30, 22)),) * 2)
    assert values["gt_jitter"] == pytest.approx(float(jitter(gt)), rel=1e-12)
    assert values["jitter"] == pytest.approx(float(jitter(pred)), rel=1e-12)
    assert values["jitter"] != pytest.approx(values["gt_jitter"])


def test_mpjre_of_one_rotated_joint_by_hand_and_root_excluded():
    num_frames = 5
    gt_rotvec = np.zeros((num_frames, 22, 3))
    pred_rotvec = gt_rotvec.copy()
    pred_rotvec[:, Joint.l_knee] = [0.3, 0.0, 0.0]  # 0.3 rad about x
    pred_rotvec[:, Joint.pelvis] = [0.0, 0.0, 1.0]  # a big root error, which must not count
    pred, gt = rotvec_rot6d(pred_rotvec), rotvec_rot6d(gt_rotvec)
    # One of 21 joints x 3 components differs, by 0.3 rad.
    assert float(mpjre(pred, gt)) == pytest.approx(0.3 / 63 * 180 / math.pi, rel=1e-9)
    assert float(geodesic_rotation_error(pred, gt)) == pytest.approx(0.3 / 21 * 180 / math.pi, rel=1e-9)


def test_mpjre_wraps_each_component_into_minus_pi_pi():
    gt_rotvec = np.zeros((3, 22, 3))
    pred_rotvec = gt_rotvec.copy()
    gt_rotvec[:, Joint.r_elbow] = [0.0, 0.0, 3.0]
    pred_rotvec[:, Joint.r_elbow] = [0.0, 0.0, -3.0]
    # The difference 6.0 rad wraps to 6.0 - 2 pi (the rotations are 0.28 rad apart).
    expected = abs(6.0 - 2 * math.pi) / 63 * 180 / math.pi
    assert float(mpjre(rotvec_rot6d(pred_rotvec), rotvec_rot6d(gt_rotvec))) == pytest.approx(expected, rel=1e-9)


def test_ground_truth_against_itself_gives_zero_errors():
    rng = np.random.default_rng(4)
    positions, rot = random_positions(rng, 60), random_rot6d(rng, (60, 22))
    values = protocol_metrics(positions, positions, rot, rot)
    assert tuple(values) == METRIC_KEYS
    for key in ERROR_KEYS:
        assert values[key] == 0.0
    assert values["jitter"] == values["gt_jitter"] > 0


def test_protocol_metrics_accepts_flat_rot6d_and_float32():
    rng = np.random.default_rng(5)
    positions, rot = random_positions(rng, 20), random_rot6d(rng, (20, 22))
    a = protocol_metrics(positions, positions + 0.01, rot, rot)
    b = protocol_metrics(positions.float(), (positions + 0.01).float(), rot.reshape(20, 132).float(), rot.float())
    for key in METRIC_KEYS:
        assert b[key] == pytest.approx(a[key], rel=1e-4, abs=1e-3)  # float32 round-off


def test_short_sequences_give_nan_for_differences():
    rng = np.random.default_rng(6)
    positions = random_positions(rng, 3)
    assert math.isnan(float(jitter(positions)))
    assert not math.isnan(float(mpjve(positions, positions)))


def test_sum_count_and_batch_dims():
    rng = np.random.default_rng(7)
    pred = torch.stack([random_positions(rng, 12) for _ in range(4)])  # (4, 12, 22, 3)
    gt = torch.stack([random_positions(rng, 12) for _ in range(4)])
    batched = mpjpe(pred, gt)
    assert batched.shape == (4,)
    for b in range(4):
        assert float(batched[b]) == pytest.approx(float(mpjpe(pred[b], gt[b])), rel=1e-12)
    sc = jitter(pred, sum_count=True)
    assert sc.count == 9 * 22 and torch.allclose(sc.mean(), jitter(pred))


def test_display_names_follow_table1():
    assert METRIC_KEYS == (
        "mpjre", "mpjpe", "mpjve", "hand_pe", "upper_pe", "lower_pe", "root_pe",
        "jitter", "upper_jitter", "lower_jitter", "gt_jitter",
    )
    assert [METRIC_DISPLAY_NAMES[k] for k in TABLE1_KEYS] == [
        "MPJRE", "MPJPE", "MPJVE", "Hand PE", "Upper PE", "Lower PE", "Root PE",
        "Jitter", "Upper Jitter", "Lower Jitter",
    ]
    assert METRIC_DISPLAY_NAMES["gt_jitter"] == "GT Jitter"
    assert METRIC_UNITS["mpjre"] == "deg" and METRIC_UNITS["mpjve"] == "cm/s"


# --- Accumulation ---------------------------------------------------------------------


def _sequences(rng: np.random.Generator, lengths: list[int]):
    out = []
    for n in lengths:
        gt = random_positions(rng, n)
        out.append((gt + torch.from_numpy(rng.normal(scale=0.02, size=gt.shape)), gt,
                    random_rot6d(rng, (n, 22)), random_rot6d(rng, (n, 22))))
    return out


def _pad(tensors: list[torch.Tensor], length: int) -> torch.Tensor:
    return torch.stack([torch.cat([t, t[-1:].expand(length - t.shape[0], *t.shape[1:])]) for t in tensors])


def test_classes_fed_in_uneven_batches_equal_the_function():
    rng = np.random.default_rng(8)
    lengths = [17, 40, 9, 25, 33, 12, 20]
    seqs = _sequences(rng, lengths)
    expected = {key: np.mean([protocol_metrics(*s)[key] for s in seqs]) for key in METRIC_KEYS}

    collection = ProtocolMetrics()
    singles = {
        "mpjre": MPJRE(), "mpjpe": MPJPE(), "mpjve": MPJVE(), "hand_pe": HandPE(), "upper_pe": UpperPE(),
        "lower_pe": LowerPE(), "root_pe": RootPE(), "jitter": Jitter(), "upper_jitter": UpperJitter(),
        "lower_jitter": LowerJitter(), "gt_jitter": Jitter(),
    }
    geodesic = GeodesicRotationError()
    for group in ([0, 1, 2], [3], [4, 5, 6]):  # uneven batches, padded to their longest
        n = max(lengths[i] for i in group)
        batch = [_pad([seqs[i][k] for i in group], n) for k in range(4)]
        group_lengths = torch.tensor([lengths[i] for i in group])
        collection.update(*batch, lengths=group_lengths)
        pred_pos, gt_pos, pred_rot, gt_rot = batch
        for key, metric in singles.items():
            if key == "mpjre":
                metric.update(pred_rot, gt_rot, lengths=group_lengths)
            elif key == "gt_jitter":
                metric.update(gt_pos, lengths=group_lengths)
            elif "jitter" in key:
                metric.update(pred_pos, lengths=group_lengths)
            else:
                metric.update(pred_pos, gt_pos, lengths=group_lengths)
        geodesic.update(pred_rot, gt_rot, lengths=group_lengths)

    result = collection.compute()
    for key in METRIC_KEYS:
        assert float(result[key]) == pytest.approx(expected[key], rel=1e-12)
        assert float(singles[key].compute()) == pytest.approx(expected[key], rel=1e-12)
    expected_geodesic = np.mean([float(geodesic_rotation_error(s[2], s[3])) for s in seqs])
    assert float(geodesic.compute()) == pytest.approx(expected_geodesic, rel=1e-12)


def test_protocol_metrics_class_merges_like_processes():
    rng = np.random.default_rng(9)
    seqs = _sequences(rng, [10, 30, 15, 22])
    whole, first, second = ProtocolMetrics(), ProtocolMetrics(), ProtocolMetrics()
    for s in seqs:
        whole.update(*s)  # one (T, 22, C) sequence per call
    first.update(*seqs[0])
    for s in seqs[1:]:
        second.update(*s)
    first.merge_state(second)  # what the "sum" reduction does across processes
    a, b = whole.compute(), first.compute()
    for key in METRIC_KEYS:
        assert float(a[key]) == pytest.approx(float(b[key]), rel=1e-12)


# --- An independent reference (numpy + scipy, no package code) -------------------------


def numpy_reference(pred_pos, gt_pos, pred_6d, gt_6d, fps=60.0):
    """The protocol's metrics written from protocol.md alone, for (T, 22, 3) / (T, 22, 6)."""

    def rotvec(six):
        a, b = six[..., :3], six[..., 3:]
        m = np.stack([a, b, np.cross(a, b)], axis=-1)
        return Rotation.from_matrix(m.reshape(-1, 3, 3)).as_rotvec().reshape(*six.shape[:-1], 3)

    body = [j for j in range(22) if j != 0]
    d = rotvec(gt_6d[:, body]) - rotvec(pred_6d[:, body])
    d = np.where(d > np.pi, d - 2 * np.pi, d)
    d = np.where(d < -np.pi, d + 2 * np.pi, d)
    dist = np.sqrt(((gt_pos - pred_pos) ** 2).sum(-1))  # (T, 22)

    def jit(p, idx):
        third = (p[3:] - 3 * p[2:-1] + 3 * p[1:-2] - p[:-3])[:, idx] * fps**3
        return np.sqrt((third**2).sum(-1)).mean() / 100

    vel = lambda p: (p[1:] - p[:-1]) * fps  # noqa: E731
    upper = [3, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21]
    lower = [0, 1, 2, 4, 5, 7, 8, 10, 11]
    every = list(range(22))
    return {
        "mpjre": np.abs(d).mean() * 180 / np.pi,
        "mpjpe": dist.mean() * 100,
        "mpjve": np.sqrt(((vel(gt_pos) - vel(pred_pos)) ** 2).sum(-1)).mean() * 100,
        "hand_pe": dist[:, [20, 21]].mean() * 100,
        "upper_pe": dist[:, upper].mean() * 100,
        "lower_pe": dist[:, lower].mean() * 100,
        "root_pe": dist[:, [0]].mean() * 100,
        "jitter": jit(pred_pos, every),
        "upper_jitter": jit(pred_pos, upper),
        "lower_jitter": jit(pred_pos, lower),
        "gt_jitter": jit(gt_pos, every),
    }


def test_joint_groups_are_the_protocols():
    assert sorted(UPPER_BODY) == [3, 6, 9, 12, 13, 14, 15, 16, 17, 18, 19, 20, 21]
    assert sorted(LOWER_BODY) == [0, 1, 2, 4, 5, 7, 8, 10, 11]
    assert HANDS == (20, 21) and ROOT == (0,)


@pytest.mark.parametrize("seed", [10, 11, 12])
def test_agrees_with_an_independent_reference_on_random_motion(seed):
    rng = np.random.default_rng(seed)
    num_frames = int(rng.integers(10, 80))
    gt_pos = random_positions(rng, num_frames)
    pred_pos = gt_pos + torch.from_numpy(rng.normal(scale=0.03, size=gt_pos.shape))
    gt_6d, pred_6d = random_rot6d(rng, (num_frames, 22)), random_rot6d(rng, (num_frames, 22))
    ours = protocol_metrics(pred_pos, gt_pos, pred_6d, gt_6d)
    ref = numpy_reference(pred_pos.numpy(), gt_pos.numpy(), pred_6d.numpy(), gt_6d.numpy())
    for key in METRIC_KEYS:
        assert ours[key] == pytest.approx(ref[key], abs=1e-6), key


# --- The reference axis-angle of a non-rotation ----------------------------------------


def torchgeometry_rule(m: np.ndarray, eps: float = 1e-6) -> np.ndarray:
    """(N, 3, 3) -> (N, 3): torchgeometry 0.1.2's rotation_matrix_to_angle_axis, in numpy.

    Transcribed line by line (mask arithmetic on the transposed matrix, Shepperd
    candidates, ceres' quaternion_to_angle_axis) from the library that the reference
    code (human_body_prior's matrot2aa) calls.
    """
    r = np.transpose(m, (0, 2, 1))
    mask_d2 = r[:, 2, 2] < eps
    mask_d0_d1 = r[:, 0, 0] > r[:, 1, 1]
    mask_d0_nd1 = r[:, 0, 0] < -r[:, 1, 1]
    t0 = 1 + r[:, 0, 0] - r[:, 1, 1] - r[:, 2, 2]
    q0 = np.stack([r[:, 1, 2] - r[:, 2, 1], t0, r[:, 0, 1] + r[:, 1, 0], r[:, 2, 0] + r[:, 0, 2]], -1)
    t1 = 1 - r[:, 0, 0] + r[:, 1, 1] - r[:, 2, 2]
    q1 = np.stack([r[:, 2, 0] - r[:, 0, 2], r[:, 0, 1] + r[:, 1, 0], t1, r[:, 1, 2] + r[:, 2, 1]], -1)
    t2 = 1 - r[:, 0, 0] - r[:, 1, 1] + r[:, 2, 2]
    q2 = np.stack([r[:, 0, 1] - r[:, 1, 0], r[:, 2, 0] + r[:, 0, 2], r[:, 1, 2] + r[:, 2, 1], t2], -1)
    t3 = 1 + r[:, 0, 0] + r[:, 1, 1] + r[:, 2, 2]
    q3 = np.stack([t3, r[:, 1, 2] - r[:, 2, 1], r[:, 2, 0] - r[:, 0, 2], r[:, 0, 1] - r[:, 1, 0]], -1)
    c0 = (mask_d2 & mask_d0_d1)[:, None].astype(float)
    c1 = (mask_d2 & ~mask_d0_d1)[:, None].astype(float)
    c2 = (~mask_d2 & mask_d0_nd1)[:, None].astype(float)
    c3 = (~mask_d2 & ~mask_d0_nd1)[:, None].astype(float)
    q = q0 * c0 + q1 * c1 + q2 * c2 + q3 * c3
    q = q / np.sqrt(t0[:, None] * c0 + t1[:, None] * c1 + t2[:, None] * c2 + t3[:, None] * c3) * 0.5
    sin_theta = np.sqrt((q[:, 1:] ** 2).sum(-1))
    cos_theta = q[:, 0]
    two_theta = 2 * np.where(cos_theta < 0, np.arctan2(-sin_theta, -cos_theta), np.arctan2(sin_theta, cos_theta))
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(sin_theta**2 > 0, two_theta / sin_theta, 2.0)
    return q[:, 1:] * k[:, None]


def _raw_matrices(six: np.ndarray) -> np.ndarray:
    a, b = six[:, :3], six[:, 3:]
    return np.stack([a, b, np.cross(a, b)], axis=-1)


def test_reference_axis_angle_replicates_torchgeometry_on_raw_matrices():
    rng = np.random.default_rng(13)
    rotations = random_rot6d(rng, (2000,)).numpy()
    six = np.concatenate([rng.normal(size=(2000, 6)), rotations + rng.normal(scale=0.05, size=(2000, 6))])
    raw = _raw_matrices(six)
    ours = reference_matrix_to_axis_angle(torch.from_numpy(raw)).numpy()
    np.testing.assert_allclose(ours, torchgeometry_rule(raw), atol=1e-10)
    # roma (Markley: the largest diagonal) picks other candidates on non-rotations,
    # which is why the package does not call it for MPJRE.
    assert np.abs(roma.rotmat_to_rotvec(torch.from_numpy(raw)).numpy() - ours).max() > 1e-3


def test_reference_axis_angle_of_rotations_is_the_usual_one():
    rng = np.random.default_rng(14)
    rotvecs = Rotation.random(500, random_state=rng).as_rotvec()
    rotvecs[:5] *= 1e-9  # tiny angles
    rotvecs[5] = 0.0
    matrices = torch.from_numpy(Rotation.from_rotvec(rotvecs).as_matrix())
    np.testing.assert_allclose(reference_matrix_to_axis_angle(matrices).numpy(), rotvecs, atol=1e-10)
    np.testing.assert_allclose(reference_matrix_to_axis_angle(matrices.float()).numpy(), rotvecs, atol=1e-5)


def test_metric_tensors_match_floats():
    rng = np.random.default_rng(15)
    seq = _sequences(rng, [14])[0]
    tensors, floats = protocol_metric_tensors(*seq), protocol_metrics(*seq)
    assert all(float(tensors[k]) == floats[k] for k in METRIC_KEYS)


# --- MPJRE on network-like (noisy, non-orthonormal) 6D ---------------------------------


def numpy_mpjre_raw(pred_6d: np.ndarray, gt_6d: np.ndarray) -> float:
    """protocol.md's MPJRE in numpy: raw matrices [a, b, a x b] (no re-orthonormalising),
    torchgeometry's axis-angle, component differences wrapped into [-pi, pi], joints 1..21."""
    body = list(range(1, 22))

    def rotvec(six):
        flat = six[:, body].reshape(-1, 6)
        return torchgeometry_rule(_raw_matrices(flat)).reshape(six.shape[0], len(body), 3)

    d = rotvec(gt_6d) - rotvec(pred_6d)
    d = np.where(d > np.pi, d - 2 * np.pi, d)
    d = np.where(d < -np.pi, d + 2 * np.pi, d)
    return float(np.abs(d).mean() * 180 / np.pi)


def noisy_rot6d(rng: np.random.Generator, shape: tuple[int, ...], scale: float = 0.15) -> torch.Tensor:
    """(*shape, 6) what a network outputs: a rotation's 6D plus noise (columns neither unit nor orthogonal)."""
    return random_rot6d(rng, shape) + torch.from_numpy(rng.normal(scale=scale, size=(*shape, 6)))


@pytest.mark.parametrize("seed", [30, 31])
def test_mpjre_of_noisy_6d_is_the_raw_rule_of_an_independent_reference(seed):
    """Gram-Schmidt before the axis-angle (a proper rotation, then any method) gives other
    numbers on network output; the protocol's MPJRE does not re-orthonormalise."""
    rng = np.random.default_rng(seed)
    num_frames = 25
    gt_6d, pred_6d = random_rot6d(rng, (num_frames, 22)), noisy_rot6d(rng, (num_frames, 22))
    expected = numpy_mpjre_raw(pred_6d.numpy(), gt_6d.numpy())
    positions = random_positions(rng, num_frames)
    assert protocol_metrics(positions, positions, pred_6d, gt_6d)["mpjre"] == pytest.approx(expected, abs=1e-9)
    assert float(mpjre(pred_6d, gt_6d)) == pytest.approx(expected, abs=1e-9)
    # the class, fed two sequences of 7 and 18 frames in one padded batch: the mean of their values
    parts = [slice(0, 7), slice(7, num_frames)]
    metric = MPJRE()
    metric.update(_pad([pred_6d[p] for p in parts], 18), _pad([gt_6d[p] for p in parts], 18), lengths=torch.tensor([7, 18]))
    per_sequence = [numpy_mpjre_raw(pred_6d[p].numpy(), gt_6d[p].numpy()) for p in parts]
    assert float(metric.compute()) == pytest.approx(sum(per_sequence) / 2, abs=1e-9)
    # ... and the test can tell the two rules apart at this noise level:
    gram_schmidt = float(mpjre(pred_6d, gt_6d, conversion=Rot6dConversion.gram_schmidt))
    assert abs(gram_schmidt - expected) > 0.1  # degrees, against the 1e-9 above
