"""Seamless offline takes (``apps.blend``, ``apps.inpaint``): overlapping windows joined, on real takes.

The protocol's back-to-back windows leave a seam every N rows (18 cm at the right wrist
between frames 195 and 196 of the salsa example, for had_default); the apps' overlapping windows, crossfaded
(``blend``) or each inpainted after the one before it (``inpaint``), must not: at every
window boundary the largest joint's jump from one frame to the next stays within the
take's own 99th percentile of such jumps.
"""

from __future__ import annotations

import zipfile

import pytest
import torch

from apps_support import EXAMPLE_CSV, one_thread
from had_lightning.apps.blend import (
    Join,
    blend_rot6d,
    blended_pieces,
    check_overlap,
    overlapping_starts,
    window_weights,
)
from had_lightning.apps.inpaint import JOIN_STARTS
from had_lightning.apps.reconstruct import reconstruct, tracking_from_mocap
from had_lightning.apps.tracking_io import load_tracking
from had_lightning.bench.sampling.join_seams import frame_jumps_cm, seam_metric, window_boundaries
from had_lightning.geometry import Joint, axis_angle_to_matrix, geodesic_angle, matrix_to_rot6d, rot6d_to_matrix

N = 196  # had_default's window
#: A test-split bandai2 clip of 869 frames: six blended windows, four protocol seams.
BANDAI2_CLIP = "data/dataset-2_walk_elderly_016.bvh"
SEAM_CM = 3.0  # the bar for the salsa wrist at frame 196


@pytest.fixture(scope="module")
def model():
    import had_lightning

    return had_lightning.load_pretrained("had_default")


@pytest.fixture(autouse=True)
def _one_thread():
    with one_thread():
        yield


def boundaries(num_rows: int, overlap: int, join: Join = Join.blend) -> list[int]:
    """The frames where a window starts or ends inside the take (overlap 0: the protocol's seams)."""
    if overlap == 0:
        return list(range(N, num_rows, N))
    return window_boundaries(JOIN_STARTS[join](num_rows, N, overlap), N)


def worst_boundary_and_p99(positions: torch.Tensor, overlap: int, join: Join = Join.blend) -> tuple[float, float]:
    """The largest joint's worst jump at a window boundary and the take's p99 of such jumps (cm)."""
    return seam_metric(positions, boundaries(positions.shape[0], overlap, join))


@pytest.fixture(scope="module")
def bandai2(model, mocap_root, tmp_path_factory):
    """(tracking, truth) of BANDAI2_CLIP on had_default's skeleton."""
    with zipfile.ZipFile(mocap_root / "bandai2" / "data.zip") as z:
        path = z.extract(BANDAI2_CLIP, tmp_path_factory.mktemp("bandai2"))
    return tracking_from_mocap(path, model.offsets.double())


def test_the_salsa_example_has_no_seam(model):
    tracking = load_tracking(EXAMPLE_CSV)
    seamed = reconstruct(model, tracking, overlap=0)
    blended = reconstruct(model, tracking)
    overlap = check_overlap(None, N)
    wrist_before = float(frame_jumps_cm(seamed.positions)[N - 1, Joint.r_wrist])
    wrist_after = float(frame_jumps_cm(blended.positions)[N - 1, Joint.r_wrist])
    print(f"\nsalsa right wrist 195 -> 196: {wrist_before:.2f} cm back to back, {wrist_after:.2f} cm blended")
    assert wrist_before > 5 * SEAM_CM  # the seam the protocol's windows leave (18 cm)
    assert wrist_after <= SEAM_CM
    worst, p99 = worst_boundary_and_p99(blended.positions, overlap)
    print(f"salsa: worst boundary jump {worst:.2f} cm, p99 {p99:.2f} cm")
    assert worst <= p99
    assert worst_boundary_and_p99(seamed.positions, 0)[0] > p99


def test_a_bandai2_clip_has_no_seam_in_any_batching(model, bandai2):
    tracking, truth = bandai2
    overlap = check_overlap(None, N)
    seamed = reconstruct(model, tracking, overlap=0, truth=truth)
    blended = reconstruct(model, tracking, truth=truth)
    assert len(overlapping_starts(blended.num_frames, N, overlap)) >= 5
    worst, p99 = worst_boundary_and_p99(blended.positions, overlap)
    seam, seamed_p99 = worst_boundary_and_p99(seamed.positions, 0)
    print(f"\nbandai2 {BANDAI2_CLIP}: worst boundary jump {worst:.2f} cm (p99 {p99:.2f}) blended, "
          f"{seam:.2f} cm (p99 {seamed_p99:.2f}) back to back; MPJPE {float(blended.errors_cm().mean()):.2f} cm "
          f"blended, {float(seamed.errors_cm().mean()):.2f} back to back")
    assert worst <= p99 and seam > seamed_p99
    # Two windows a call: the rows wait across calls for their next window, and come out the same.
    small = reconstruct(model, tracking, batch_size=2)
    assert float((small.positions - blended.positions).abs().max()) < 1e-6
    # Blending does not cost accuracy (the protocol's windows score within a few per cent).
    assert float(blended.errors_cm().mean()) < 1.05 * float(seamed.errors_cm().mean())


# The inpainting join (issue 25 §1's second remedy), measured on the same takes by the same bar.
# It fails the bar where the blend passes (``bench --joins``; numbers in apps/blend.py's
# docstring): that is why blend is the default. The day inpainting passes, this fails, and the
# default is to be revisited.
def test_blend_is_the_default_join_because_inpainting_leaves_seams(model, bandai2):
    overlap = check_overlap(None, N)
    salsa = reconstruct(model, load_tracking(EXAMPLE_CSV), join=Join.inpaint)
    wrist = float(frame_jumps_cm(salsa.positions)[N - 1, Joint.r_wrist])
    worst, p99 = worst_boundary_and_p99(salsa.positions, overlap, Join.inpaint)
    print(f"\nsalsa inpainted: right wrist 195 -> 196 {wrist:.2f} cm; worst boundary jump {worst:.2f} cm, p99 {p99:.2f}")
    assert wrist > SEAM_CM and worst > p99  # x0 replacement: the known rows end in a seam (11.5 cm)
    tracking, truth = bandai2
    inpainted = reconstruct(model, tracking, truth=truth, join=Join.inpaint)
    worst_i, p99_i = worst_boundary_and_p99(inpainted.positions, overlap, Join.inpaint)
    blended = reconstruct(model, tracking, truth=truth)
    worst_b, p99_b = worst_boundary_and_p99(blended.positions, overlap)
    print(f"bandai2: worst boundary jump / p99 inpainted {worst_i:.2f} / {p99_i:.2f}, blended {worst_b:.2f} / {p99_b:.2f}")
    assert worst_i / p99_i > worst_b / p99_b  # 1.03 against 0.73
    assert reconstruct(model, tracking, truth=truth, join=None).positions.equal(blended.positions)  # the default


def test_the_join_switch_is_followed_by_the_api_and_the_command(model, tmp_path):
    """``join`` changes the take (both share the first window's sample up to the blend's first
    crossfade), and the API and ``reconstruct --join`` give what ``apps.reconstruct`` gives."""
    import had_lightning
    from had_lightning.apps.reconstruct import load_npz
    from had_lightning.apps.tracking_io import read_tracking
    from had_lightning.cli import main as cli_main

    tracking = load_tracking(EXAMPLE_CSV)
    blended, inpainted = (reconstruct(model, tracking, join=j) for j in (Join.blend, Join.inpaint))
    assert torch.equal(reconstruct(model, tracking).positions, blended.positions)  # blend: the default
    first_ramp = overlapping_starts(blended.num_frames, N, check_overlap(None, N))[1]
    # (one window a call against three: float rounding only)
    torch.testing.assert_close(inpainted.positions[:first_ramp], blended.positions[:first_ramp], atol=1e-6, rtol=0)
    assert float((inpainted.positions - blended.positions).norm(dim=-1).max()) > 0.01  # > 1 cm somewhere
    raw = read_tracking(EXAMPLE_CSV)
    api = had_lightning.reconstruct(raw.time, raw.positions, raw.quaternions, model=model, join="inpaint")
    assert torch.allclose(api.positions, inpainted.positions)
    assert cli_main(["reconstruct", "--run", "had_default", "--input", str(EXAMPLE_CSV), "--join", "inpaint",
                     "--output", str(tmp_path / "take.npz")]) == 0
    assert torch.allclose(load_npz(tmp_path / "take.npz").positions, inpainted.positions.float().double())


@pytest.mark.parametrize("rows", [197, 230, 391, 392, 1000, 12_345])
@pytest.mark.parametrize("overlap", [1, 49, 120])
def test_windows_cover_the_take_with_at_least_the_overlap(rows, overlap):
    starts = overlapping_starts(rows, N, overlap)
    assert starts[0] == 0 and starts[-1] + N == rows
    shared = [a + N - b for a, b in zip(starts, starts[1:])]
    assert min(shared) >= overlap and max(shared) - min(shared) <= 1  # spread evenly
    # Two neighbours' weights add up to 1 across the rows they share (a crossfade).
    if len(starts) == 2 or shared[0] <= N // 2:
        a, b = window_weights(starts, 0, N), window_weights(starts, 1, N)
        torch.testing.assert_close(a[starts[1]:] + b[: shared[0]], torch.ones(shared[0], dtype=torch.float64))
    # Not one window more than the overlap needs.
    assert len(starts) == 1 or (len(starts) - 2) * (N - overlap) + N < rows


def test_the_blend_of_two_rotations_is_a_rotation_between_them():
    a = axis_angle_to_matrix(torch.tensor([[0.0, 0.0, 0.0]], dtype=torch.float64).expand(22, 3))
    b = axis_angle_to_matrix(torch.tensor([[0.0, 0.0, 1.2]], dtype=torch.float64).expand(22, 3))
    sixd = torch.stack([matrix_to_rot6d(a).flatten(), matrix_to_rot6d(b).flatten()])  # (2, 132)
    for w in (0.0, 0.3, 0.5, 1.0):
        mixed = rot6d_to_matrix(blend_rot6d((1 - w) * sixd[:1] + w * sixd[1:], torch.ones(1, dtype=torch.float64))
                                .unflatten(-1, (22, 6)))[0]
        torch.testing.assert_close(mixed @ mixed.transpose(-1, -2), torch.eye(3, dtype=torch.float64).expand(22, 3, 3))
        angle = geodesic_angle(a, mixed)
        assert bool((angle <= 1.2 + 1e-9).all()) and abs(float(angle[0] + geodesic_angle(mixed, b)[0]) - 1.2) < 1e-9


def test_pieces_cover_every_row_once_with_a_toy_predictor():
    rows, window, overlap = 500, 40, 10
    seen = []

    def predictor(batch):  # each window's output: its first input row's value, everywhere
        seen.append(batch.shape[0])
        return batch[:, :1, :1].expand(-1, window, 132).clone()

    values = torch.arange(rows, dtype=torch.float64)[:, None].expand(rows, 54)
    pieces = list(blended_pieces(predictor, lambda lo, hi: values[lo:hi], rows, window, overlap, batch_size=3))
    firsts = [first for first, _ in pieces]
    assert firsts[0] == 0 and sum(p.shape[0] for _, p in pieces) == rows
    assert all(a + p.shape[0] == b for (a, p), b in zip(pieces, firsts[1:]))
    assert sum(seen) == len(overlapping_starts(rows, window, overlap)) and max(seen) == 3


def test_overlap_is_checked_against_the_window():
    assert check_overlap(None, N) == 49 and check_overlap(None, 48) == 12 and check_overlap(0, N) == 0
    with pytest.raises(ValueError, match="--overlap must be from 0 to 195"):
        check_overlap(N, N)
