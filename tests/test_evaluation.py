"""The evaluation loop: window bookkeeping, padding, head alignment, and the reference rows."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from had_lightning.evaluation import (
    HEAD_ORIENTATION,
    EvalResult,
    EvalSequence,
    MeanPosePredictor,
    Window,
    align_to_head,
    evaluate,
    evaluate_ground_truth,
    head_aligned_positions,
    make_windows,
    predict_sequences,
    render_table,
)
from had_lightning.geometry import (
    Joint,
    axis_angle_to_matrix,
    forward_kinematics,
    heading_rotation,
    matrix_to_rot6d,
    rot6d_to_matrix,
)
from had_lightning.metrics import METRIC_KEYS, Rot6dConversion

N = 196
ERROR_KEYS = ("mpjre", "mpjpe", "mpjve", "hand_pe", "upper_pe", "lower_pe", "root_pe")
FRAME_ID = -1  # the sparse channel the synthetic sequences use to carry a global frame id


def make_offsets(rng: np.random.Generator) -> torch.Tensor:
    return torch.from_numpy(rng.normal(scale=0.1, size=(22, 3)))


def make_sequences(lengths: list[int], offsets: torch.Tensor, seed: int = 0) -> list[EvalSequence]:
    """Random-pose takes through ``offsets``; sparse carries the head 6D and a frame id."""
    rng = np.random.default_rng(seed)
    sequences, next_id = [], 0
    for k, n in enumerate(lengths):
        rotvecs = torch.from_numpy(rng.normal(scale=0.4, size=(n, 22, 3)))
        local = axis_angle_to_matrix(rotvecs)  # (T, 22, 3, 3)
        translation = torch.from_numpy(np.cumsum(rng.normal(scale=0.01, size=(n, 3)), axis=0))
        fk = forward_kinematics(local, offsets, translation)
        sparse = torch.from_numpy(rng.normal(size=(n, 54)))
        sparse[:, HEAD_ORIENTATION] = matrix_to_rot6d(fk.rotations[:, Joint.head])
        sparse[:, FRAME_ID] = torch.arange(next_id, next_id + n, dtype=torch.float64)
        next_id += n
        sequences.append(EvalSequence(
            name=f"take_{k}", sparse=sparse, rot6d=matrix_to_rot6d(local).reshape(n, 132), positions=fk.positions,
        ))
    return sequences


class OraclePredictor:
    """Returns the ground truth of each input frame, found by the frame id channel."""

    def __init__(self, sequences: list[EvalSequence]):
        self.table = torch.cat([s.rot6d for s in sequences])  # ids are 0.. in order
        self.batch_sizes: list[int] = []

    def __call__(self, sparse: torch.Tensor) -> torch.Tensor:
        self.batch_sizes.append(sparse.shape[0])
        return self.table[sparse[..., FRAME_ID].long()]  # (B, N, 132)


# --- Windows --------------------------------------------------------------------------


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("r", [0, 1, 100, 195])
def test_windows_cover_each_frame_exactly_once(k, r):
    num_frames = N * k + r
    windows = make_windows(num_frames, N)
    kept = torch.cat([w.frame_indices(N)[w.keep_from :] for w in windows])
    assert kept.tolist() == list(range(num_frames))
    assert len(windows) == k + (r > 0)
    for w in windows:
        assert 0 <= w.start <= num_frames - N  # no padding once the take is long enough
    # Non-overlapping steps of N; only the last one is shifted back to end on the last frame.
    assert [w.start for w in windows[:k]] == [N * i for i in range(k)]
    assert all(w.keep_from == 0 for w in windows[:k])
    if r:
        assert windows[-1] == Window(start=num_frames - N, keep_from=N - r)


@pytest.mark.parametrize("num_frames", [1, 50, 195])
def test_short_sequences_get_one_front_padded_window(num_frames):
    (window,) = make_windows(num_frames, N)
    assert window == Window(start=num_frames - N, keep_from=N - num_frames)
    rows = window.frame_indices(N)
    assert rows[: N - num_frames].tolist() == [0] * (N - num_frames)
    assert rows[N - num_frames :].tolist() == list(range(num_frames))


def test_a_50_frame_sequence_is_padded_and_unpadded():
    offsets = make_offsets(np.random.default_rng(0))
    (seq,) = make_sequences([50], offsets)
    inputs = []

    def recording(sparse):
        inputs.append(sparse.clone())
        out = torch.zeros(*sparse.shape[:-1], 132, dtype=sparse.dtype)
        out[..., 0] = sparse[..., FRAME_ID]  # which input frame this row came from
        out[..., 1] = torch.arange(sparse.shape[1], dtype=sparse.dtype)  # which window row
        return out

    (prediction,) = predict_sequences(recording, [seq], window=N)
    (batch,) = inputs
    assert batch.shape == (1, N, 54)
    assert torch.equal(batch[0, : N - 50], seq.sparse[:1].expand(N - 50, 54))  # first frame repeated in front
    assert torch.equal(batch[0, N - 50 :], seq.sparse)
    assert prediction.shape == (50, 132)
    assert prediction[:, 0].tolist() == seq.sparse[:, FRAME_ID].tolist()
    assert prediction[:, 1].tolist() == list(range(N - 50, N))  # the padding rows are cut


def test_windows_of_many_sequences_share_batches():
    offsets = make_offsets(np.random.default_rng(1))
    lengths = [50, N, 2 * N + 37, 3 * N, 120]
    seqs = make_sequences(lengths, offsets, seed=1)
    small, large = OraclePredictor(seqs), OraclePredictor(seqs)
    a = predict_sequences(small, seqs, window=N, batch_size=3)
    b = predict_sequences(large, seqs, window=N, batch_size=1000)
    num_windows = sum(len(make_windows(n, N)) for n in lengths)
    assert small.batch_sizes == [3, 3, 3] and sum(small.batch_sizes) == num_windows == 9
    assert large.batch_sizes == [num_windows]
    for s, x, y in zip(seqs, a, b):
        assert torch.equal(x, s.rot6d) and torch.equal(y, s.rot6d)


# --- Head alignment and the loop ------------------------------------------------------


def test_head_alignment_puts_the_head_exactly_on_target():
    rng = np.random.default_rng(2)
    for dtype in (torch.float32, torch.float64):
        positions = torch.from_numpy(rng.normal(size=(30, 22, 3))).to(dtype)
        target = torch.from_numpy(rng.normal(scale=5.0, size=(30, 3))).to(dtype)
        aligned = align_to_head(positions, target)
        assert torch.equal(aligned[:, Joint.head], target)
        # A rigid translation per frame: the body's shape is untouched.
        shape = lambda p: p - p[:, :1]  # noqa: E731
        torch.testing.assert_close(shape(aligned), shape(positions), atol=1e-5, rtol=0)


def test_head_aligned_fk_recovers_world_positions():
    offsets = make_offsets(np.random.default_rng(3))
    (seq,) = make_sequences([40], offsets, seed=3)
    rot6d = seq.rot6d.reshape(40, 22, 6)
    for conversion in Rot6dConversion:
        positions = head_aligned_positions(rot6d, offsets, seq.positions[:, Joint.head], conversion)
        torch.testing.assert_close(positions, seq.positions, atol=1e-12, rtol=0)


def test_a_perfect_predictor_gives_zero_errors():
    offsets = make_offsets(np.random.default_rng(4))
    seqs = make_sequences([50, N, 2 * N + 37], offsets, seed=4)
    result = evaluate(OraclePredictor(seqs), seqs, offsets, window=N, batch_size=2, method="oracle")
    assert set(result.per_sequence) == {s.name for s in seqs}
    for key in ERROR_KEYS:
        assert result.mean[key] == pytest.approx(0.0, abs=1e-8), key
    assert result.mean["jitter"] == pytest.approx(result.mean["gt_jitter"], rel=1e-9)
    gt = evaluate_ground_truth(seqs)
    assert all(gt.mean[key] == 0.0 for key in ERROR_KEYS)
    for key in ("jitter", "upper_jitter", "lower_jitter", "gt_jitter"):
        assert gt.mean[key] == pytest.approx(result.mean[key], rel=1e-9)
    # The reported number is the plain mean over sequences, not weighted by length.
    values = [v["gt_jitter"] for v in gt.per_sequence.values()]
    assert gt.mean["gt_jitter"] == pytest.approx(sum(values) / 3, rel=1e-12)


def numpy_head_aligned_fk(rot6d: np.ndarray, offsets: np.ndarray, head_target: np.ndarray) -> np.ndarray:
    """(T, 22, 6), (22, 3), (T, 3) -> (T, 22, 3), from protocol.md alone: Gram-Schmidt, FK with
    zero translation, the whole body moved so that the head lands on the tracked head."""
    a, b = rot6d[..., :3], rot6d[..., 3:]
    x = a / np.linalg.norm(a, axis=-1, keepdims=True)
    y = b - (x * b).sum(-1, keepdims=True) * x
    y = y / np.linalg.norm(y, axis=-1, keepdims=True)
    local = np.stack([x, y, np.cross(x, y)], axis=-1)  # (T, 22, 3, 3), columns
    parents = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19]  # protocol.md's tree
    glob, pos = [None] * 22, [None] * 22
    for j, p in enumerate(parents):
        glob[j] = local[:, j] if p < 0 else glob[p] @ local[:, j]
        pos[j] = np.broadcast_to(offsets[j], (len(rot6d), 3)) if p < 0 else pos[p] + glob[p] @ offsets[j]
    positions = np.stack(pos, axis=1)
    return positions + (head_target - positions[:, 15])[:, None]


def test_evaluate_scores_a_wrong_predictor_like_an_independent_reference():
    """A predictor that is wrong everywhere, as a network is (noisy, non-orthonormal 6D on every
    joint): evaluate's per-take and mean numbers equal the protocol computed in numpy to 1e-9."""
    from test_metrics import numpy_mpjre_raw, numpy_reference

    offsets = make_offsets(np.random.default_rng(5))
    seqs = make_sequences([30, 70, N + 11], offsets, seed=5)
    oracle = OraclePredictor(seqs)
    noise = torch.from_numpy(np.random.default_rng(55).normal(scale=0.1, size=oracle.table.shape))

    def noisy(sparse):  # a function of the input frame, whichever window it sits in
        return oracle(sparse) + noise[sparse[..., FRAME_ID].long()]

    result = evaluate(noisy, seqs, offsets, window=16, batch_size=5)
    start = 0
    for seq in seqs:
        n = seq.rot6d.shape[0]
        pred_6d = (seq.rot6d + noise[start : start + n]).reshape(n, 22, 6).numpy()
        start += n
        gt_6d, gt_pos = seq.rot6d.reshape(n, 22, 6).numpy(), seq.positions.numpy()
        pred_pos = numpy_head_aligned_fk(pred_6d, offsets.numpy(), gt_pos[:, Joint.head])
        expected = numpy_reference(pred_pos, gt_pos, pred_6d, gt_6d) | {"mpjre": numpy_mpjre_raw(pred_6d, gt_6d)}
        got = result.per_sequence[seq.name]
        for key in METRIC_KEYS:
            assert got[key] == pytest.approx(expected[key], abs=1e-9), (seq.name, key)
        assert got["mpjpe"] > 1.0  # cm: wrong everywhere
    for key in METRIC_KEYS:  # the plain mean over takes
        assert result.mean[key] == pytest.approx(np.mean([v[key] for v in result.per_sequence.values()]), abs=1e-12)


def test_eval_result_renders_a_table1_row():
    per_sequence = {
        "a": {key: float(i) for i, key in enumerate(METRIC_KEYS)},
        "b": {key: float(i) + 1.0 for i, key in enumerate(METRIC_KEYS)},
    }
    result = EvalResult.from_per_sequence("HAD", per_sequence)
    assert result.mean["mpjre"] == 0.5 and result.num_sequences == 2
    row = result.to_markdown_row()
    assert row == "| HAD | " + " | ".join(f"{i + 0.5:.2f}" for i in range(10)) + " |"
    text = str(result)
    assert text.splitlines()[0].startswith("| Method | MPJRE | MPJPE | MPJVE | Hand PE | Upper PE")
    assert text.splitlines()[0].endswith("| Jitter | Upper Jitter | Lower Jitter |")
    gt = EvalResult.from_per_sequence("GT", {"a": {key: 0.0 for key in METRIC_KEYS} | {"jitter": 4.0}})
    table = render_table([result, result], ground_truth=gt).splitlines()
    assert len(table) == 5 and table[-1].startswith("| GT | 0.00 |") and "4.00" in table[-1]
    fallback = render_table([result]).splitlines()[-1]
    assert fallback.startswith("| GT | 0.00") and "–" in fallback
    assert f"{result.mean['gt_jitter']:.2f}" in fallback


# --- The mean-pose reference ----------------------------------------------------------


def test_mean_pose_predictor_faces_where_the_head_faces():
    rng = np.random.default_rng(6)
    frames = matrix_to_rot6d(axis_angle_to_matrix(torch.from_numpy(rng.normal(scale=0.3, size=(500, 22, 3)))))
    # A Z-up world: the mean root carries the Y-up -> Z-up turn, as AMASS stores bodies.
    y_up_to_z_up = torch.from_numpy(Rotation.from_euler("x", 90, degrees=True).as_matrix())
    frames[:, Joint.pelvis] = matrix_to_rot6d(y_up_to_z_up @ rot6d_to_matrix(frames[:, Joint.pelvis]))
    predictor = MeanPosePredictor.from_frames(frames.reshape(500, 132))

    yaw = torch.from_numpy(rng.uniform(-math.pi, math.pi, size=(2, 7)))
    lean = Rotation.from_rotvec(rng.normal(scale=0.3, size=(14, 3))).as_matrix()
    lean = torch.from_numpy(lean).reshape(2, 7, 3, 3)
    head = (axis_angle_to_matrix(torch.stack([0 * yaw, 0 * yaw, yaw], -1))
            @ y_up_to_z_up @ lean)  # (B, N, 3, 3)
    sparse = torch.from_numpy(rng.normal(size=(2, 7, 54)))
    sparse[..., HEAD_ORIENTATION] = matrix_to_rot6d(head)

    out = predictor(sparse)
    assert out.shape == (2, 7, 132) and out.dtype == sparse.dtype
    rotations = rot6d_to_matrix(out.reshape(2, 7, 22, 6))
    # Valid rotations: the 6D already is the first two columns of an orthonormal matrix.
    torch.testing.assert_close(matrix_to_rot6d(rotations).reshape(2, 7, 132), out, atol=1e-12, rtol=0)
    root = rotations[..., Joint.pelvis, :, :]
    torch.testing.assert_close(heading_rotation(root), heading_rotation(head), atol=1e-9, rtol=0)
    # The body is the mean pose, the root keeps the mean root's lean relative to its heading.
    torch.testing.assert_close(rotations[..., 1:, :, :], predictor.local_rotations[1:].expand(2, 7, 21, 3, 3))
    lean_of_root = heading_rotation(root).transpose(-1, -2) @ root
    torch.testing.assert_close(lean_of_root, predictor.root_facing_x.expand(2, 7, 3, 3), atol=1e-9, rtol=0)


def test_mean_pose_predictor_runs_through_evaluate():
    offsets = make_offsets(np.random.default_rng(7))
    seqs = make_sequences([50, 250], offsets, seed=7)
    predictor = MeanPosePredictor.from_frames(torch.cat([s.rot6d for s in seqs]))
    result = evaluate(predictor, seqs, offsets, method="Mean pose")
    assert all(math.isfinite(result.mean[key]) for key in METRIC_KEYS)
    assert result.mean["mpjpe"] > 0 and "| Mean pose |" in result.to_markdown_row()
