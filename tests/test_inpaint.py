"""Inpainting: the sampler's known rows (``diffusion.KnownRows``), run with toy denoisers, and
the ``inpaint`` join of offline windows (``apps.inpaint``) with a toy predictor.

The joins on real takes, against the seam bar, are in ``tests/test_apps_seamless.py``.
"""

from __future__ import annotations

import pytest
import torch

from had_lightning.apps.blend import DEFAULT_JOIN, Join, overlapping_starts
from had_lightning.apps.inpaint import check_join, inpaint_starts, inpainted_pieces
from had_lightning.diffusion import (
    KnownRows,
    PhasePlan,
    SamplerConfig,
    SamplerKind,
    composite_sample,
    sample_loop,
)
from diffusion_support import COND, K, MASK, SCHEDULE

AP = lambda x, t, c: 0.5 * torch.tanh(x) + 0.1  # noqa: E731
SP = lambda x, t, c: 0.9 * x - 0.2 * (t[:, None, None] / 1000)  # noqa: E731
KNOWN_X0 = torch.randn(2, 4, K, generator=torch.Generator().manual_seed(5))
FRAMES = torch.tensor([True, False, True, False])  # (N,)
PER_SAMPLE = torch.tensor([[True, True, False, False], [False, False, False, True]])  # (B, N)


def had(kind: SamplerKind, known: KnownRows | None = None, **kwargs) -> torch.Tensor:
    eta = 0.5 if kind is SamplerKind.ddim else 0.0  # DDIM with noise: every draw is used
    return composite_sample({"ap": AP, "sp": SP}, COND, SCHEDULE, SamplerConfig(steps=8, kind=kind, eta=eta),
                            torch.Generator().manual_seed(42), motion_dim=K, upper_mask=MASK, known=known, **kwargs)


def plain(kind: SamplerKind, known: KnownRows | None = None) -> torch.Tensor:
    return sample_loop(SP, COND, SCHEDULE.respace(5), torch.Generator().manual_seed(42), motion_dim=K, kind=kind,
                       eta=0.5, known=known)


#: Each sampler's output without known rows, summed in float64: computed before known rows
#: existed, so "no known rows" is the old sampler bit for bit (exact ==, not approx).
BEFORE = {("had", SamplerKind.ancestral): 6.027703231899068, ("had", SamplerKind.ddim): 5.441584501415491,
          ("plain", SamplerKind.ancestral): -4.165455339476466, ("plain", SamplerKind.ddim): -3.270774733275175}
SAMPLERS = {"had": had, "plain": plain}


@pytest.mark.parametrize("kind", list(SamplerKind))
@pytest.mark.parametrize("sampler", ["had", "plain"])
def test_without_known_rows_the_sampler_is_unchanged(sampler, kind):
    out = SAMPLERS[sampler](kind)
    assert float(out.double().sum()) == BEFORE[(sampler, kind)]
    nothing_known = KnownRows(KNOWN_X0, torch.zeros(4, dtype=torch.bool))
    assert torch.equal(SAMPLERS[sampler](kind, nothing_known), out)


@pytest.mark.parametrize("mask", [FRAMES, PER_SAMPLE], ids=["(N,)", "(B, N)"])
@pytest.mark.parametrize("kind", list(SamplerKind))
@pytest.mark.parametrize("sampler", ["had", "plain"])
def test_known_frames_come_out_exactly(sampler, kind, mask):
    out = SAMPLERS[sampler](kind, KnownRows(KNOWN_X0, mask))
    known = mask.expand(2, 4)  # (B, N)
    assert torch.equal(out[known], KNOWN_X0[known])


def test_the_other_frames_see_the_known_ones_through_the_network():
    """A denoiser mixing the frames (as the HANs' attention does) carries the known frames over."""
    mixing = lambda x, t, c: 0.5 * x + 0.5 * x.mean(dim=1, keepdim=True)  # noqa: E731
    free, known = (sample_loop(mixing, COND, SCHEDULE.respace(5), torch.Generator().manual_seed(1), motion_dim=K,
                               known=k) for k in (None, KnownRows(KNOWN_X0, FRAMES)))
    assert float((free[:, ~FRAMES] - known[:, ~FRAMES]).abs().min()) > 0


def test_the_known_values_enter_every_step_not_only_the_last():
    """The denoiser says 0 everywhere; the known frames are 3. Replaced in each step's x0 estimate,
    the x_t the last step sees is already ~3 there (sqrt(ᾱ) ~ 1 at the last step), ~0 elsewhere."""
    seen = []

    def zero(x, t, c):
        seen.append(x.clone())
        return torch.zeros_like(x)

    known = KnownRows(torch.full((2, 4, K), 3.0), FRAMES)
    composite_sample({"m": zero}, COND, SCHEDULE, SamplerConfig(steps=8, phases=PhasePlan.single),
                     torch.Generator().manual_seed(0), motion_dim=K, known=known)
    last = seen[-1]
    assert float((last[:, FRAMES] - 3.0).abs().max()) < 0.1 and float(last[:, ~FRAMES].abs().max()) < 0.5


def test_known_rows_of_the_wrong_shape_are_refused():
    with pytest.raises(ValueError, match="known rows"):
        had(SamplerKind.ancestral, KnownRows(KNOWN_X0[:, :3], FRAMES[:3]))
    with pytest.raises(ValueError, match="known rows"):
        had(SamplerKind.ancestral, KnownRows(KNOWN_X0, torch.ones(3, 4, dtype=torch.bool)))


# --- the inpaint join -------------------------------------------------------------------

@pytest.mark.parametrize("rows", [197, 230, 391, 392, 1000, 12_345])
@pytest.mark.parametrize("overlap", [1, 49, 120])
def test_each_window_starts_overlap_rows_before_the_last_ends(rows, overlap, window=196):
    starts = inpaint_starts(rows, window, overlap)
    assert starts[0] == 0 and starts[-1] + window == rows
    assert all(b == a + window - overlap for a, b in zip(starts[:-2], starts[1:-1]))
    assert starts[-2] + window - starts[-1] >= overlap  # the last shares at least the overlap
    assert len(starts) == len(overlapping_starts(rows, window, overlap))  # the blend's cost in windows


def test_pieces_cover_every_row_once_given_the_previous_windows_tail():
    rows, window, overlap = 500, 40, 10
    calls = []

    def predictor(sparse, known_rot6d=None, known_mask=None):  # each output row: its input row's index + 0.5
        calls.append((sparse, known_rot6d, known_mask))
        return sparse[:, :, :1].expand(-1, -1, 132) + 0.5

    values = torch.arange(rows, dtype=torch.float64)[:, None].expand(rows, 54)
    pieces = list(inpainted_pieces(predictor, lambda lo, hi: values[lo:hi], rows, window, overlap))
    starts = inpaint_starts(rows, window, overlap)
    assert [first for first, _ in pieces] == [0] + [s + window for s in starts[:-1]]
    assert torch.equal(torch.cat([p for _, p in pieces])[:, 0], torch.arange(rows, dtype=torch.float64) + 0.5)
    assert len(calls) == len(starts) and all(sparse.shape == (1, window, 54) for sparse, _, _ in calls)
    assert calls[0][1] is None  # the first window has nothing before it
    for k, (sparse, known, mask) in enumerate(calls[1:], start=1):
        shared = starts[k - 1] + window - starts[k]
        assert mask.tolist() == [True] * shared + [False] * (window - shared)
        assert torch.equal(known[0, :shared, 0], sparse[0, :shared, 0] + 0.5)  # the previous window's output


def test_the_join_is_checked():
    assert DEFAULT_JOIN is Join.blend  # apps/blend.py's docstring: why
    assert check_join(None, diffusion=True) is DEFAULT_JOIN and check_join(None, diffusion=False) is Join.blend
    assert check_join("inpaint", diffusion=True) is Join.inpaint
    with pytest.raises(ValueError, match="--join inpaint needs a diffusion method"):
        check_join("inpaint", diffusion=False)
    with pytest.raises(ValueError, match="--join must be one of blend, inpaint"):
        check_join("seam", diffusion=True)


def test_the_join_flag_is_checked_before_the_input_is_read(tmp_path, capsys):
    from had_lightning.cli import main as cli_main

    args = ["reconstruct", "--input", str(tmp_path / "missing.csv"), "--output", str(tmp_path / "a.npz")]
    assert cli_main(args + ["--run", "agrol_mlp", "--join", "inpaint"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --join inpaint needs a diffusion method")
    assert cli_main(args + ["--run", "had_default", "--online", "--join", "blend"]) == 2
    assert "--join is for the offline windows" in capsys.readouterr().err


def test_a_regressor_refuses_known_rows():
    from had_lightning import load_pretrained
    from had_lightning.inference import CannotInpaint, predictor

    model = load_pretrained("agrol_mlp")
    predict = predictor(model, "agrol_mlp")
    window = int(model.cfg.data.window)
    with pytest.raises(CannotInpaint, match="cannot be conditioned on known rows"):
        predict(torch.zeros(1, window, 54), known_rot6d=torch.zeros(1, window, 132),
                known_mask=torch.zeros(window, dtype=torch.bool))


def test_the_bench_measures_the_seam_as_the_seam_test_does():
    """``bench --joins``'s metric on a take with one planted seam; its table prints the cost ratio."""
    from had_lightning.bench.sampling.join_seams import render_joins, seam_metric, window_boundaries

    steps = torch.linspace(0, 1, 300, dtype=torch.float64)[:, None, None].expand(300, 22, 3).clone()  # ~0.58 cm a frame
    steps[150:] += 0.2  # 34.6 cm into frame 150
    assert window_boundaries([0, 104], 196) == [104, 196]
    worst, p99 = seam_metric(steps, [150])
    assert worst == pytest.approx(0.2 * 3**0.5 * 100 + 100 * 3**0.5 / 299, rel=1e-9)
    assert p99 == pytest.approx(100 * 3**0.5 / 299, rel=1e-6)
    join = {"worst_boundary_cm": 1.0, "p99_cm": 2.0, "boundary_over_p99": 0.5, "wrist_jump_196_cm": 0.7,
            "mpjpe_cm": None, "windows": 3}
    result = {"run": "had_default", "window": 196, "overlap": 49, "rounds": 3,
              "salsa": {"frames": 360, "blend": {**join, "s_per_frame": 1e-3}, "inpaint": {**join, "s_per_frame": 1.5e-3}}}
    table = render_joins(result)
    assert "| salsa (360 frames) | inpaint | 3 | 1.00 / 2.00 | 0.50 |" in table and "1.50x |" in table
