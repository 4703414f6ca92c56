"""Issue 22 §2's sampler switches: x_T's scale (``sampler.noise_scale``), K samples averaged
(``sampler.samples``) and the spread diagnostic (``evaluation.spread``, ``spread``).

Each switch is checked where it acts, so a switch the code ignored fails here: the toy
loops' x_T, the predictor of a small HAD and AGRoL on real bundled windows (against today's
path re-assembled and an independent Gram-Schmidt mean), the spread of deterministic and
of noisy samples, what results record, and the command.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import replace
from pathlib import Path

import pytest
import torch

from had_lightning.cli import main as cli_main
from had_lightning.config import ConfigError, load_config, with_eval_overrides
from had_lightning.data.dataset import MotionCache
from had_lightning.diffusion import SamplerConfig, SamplerKind, composite_sample, sample_loop
from had_lightning.evaluation import EvalSequence, evaluate
from had_lightning.evaluation.spread import GROUPS, sample_spread
from had_lightning.geometry import Joint, MOTION_DIM, mean_rot6d
from had_lightning.inference import (TrainedModel, plan_record, predictor, sample_predictor, sampler_denoisers,
                                     window_generators)
from had_lightning.inference.onnx_export import unrolled_sampler
from had_lightning.training.scored import ScoredOn
from diffusion_support import COND, K, MASK, SCHEDULE

pytestmark = pytest.mark.usefixtures("one_thread")  # conftest.py

WINDOW = 12
TINY = ["han.latent_dim=16", "han.ife_blocks=1", "han.hmr_dim=8", f"data.window={WINDOW}", "train.compile=false",
        "agrol.latent_dim=16", "agrol.num_blocks=1"]
SEED = 1234
SHIPPED = Path(__file__).resolve().parents[1] / "pretrained" / "had_cmu"


def first_inputs():
    """An affine denoiser that keeps every x_t it is called with."""
    seen: list[torch.Tensor] = []

    def denoise(x, t, c):
        seen.append(x.clone())
        return 0.3 * x + 0.5

    return denoise, seen


# --- x_T's scale, on the toy loops --------------------------------------------------------

@pytest.mark.parametrize("scale", [1.0, 0.5, 0.0])
def test_noise_scale_scales_x_t_of_both_loops(scale):
    z = torch.randn((*COND.shape[:-1], K), generator=torch.Generator().manual_seed(3))  # what x_T draws
    den, seen = first_inputs()
    composite_sample({"ap": den, "sp": den}, COND, SCHEDULE, SamplerConfig(noise_scale=scale),
                     torch.Generator().manual_seed(3), motion_dim=K, upper_mask=MASK)
    assert torch.equal(seen[0], z * scale if scale != 1.0 else z)  # 1: today's x_T bit for bit
    den, seen = first_inputs()
    sample_loop(den, COND, SCHEDULE.respace(5), torch.Generator().manual_seed(3), motion_dim=K, noise_scale=scale)
    assert torch.equal(seen[0], z * scale if scale != 1.0 else z)


def test_noise_scale_zero_starts_two_seeds_at_zero_and_keeps_the_steps_noise():
    starts, outs = [], {}
    for seed in (1, 2):
        den, seen = first_inputs()
        outs[seed] = composite_sample({"ap": den, "sp": den}, COND, SCHEDULE, SamplerConfig(noise_scale=0.0),
                                      torch.Generator().manual_seed(seed), motion_dim=K, upper_mask=MASK)
        starts.append(seen[0])
    assert torch.equal(starts[0], torch.zeros_like(starts[0])) and torch.equal(starts[0], starts[1])
    assert not torch.allclose(outs[1], outs[2])  # ancestral steps still draw their posterior noise
    # With an x0 affine in x_t the sample is affine in x_T and the steps' noise: only x_T's
    # scale changed, so out(1) - out(1/2) = out(1/2) - out(0), only if every later draw is the same.
    den = lambda x, t, c: 0.3 * x + 0.5  # noqa: E731
    out = {s: sample_loop(den, COND, SCHEDULE.respace(5), torch.Generator().manual_seed(4), motion_dim=K,
                          noise_scale=s) for s in (1.0, 0.5, 0.0)}
    assert not torch.allclose(out[1.0], out[0.5])
    assert torch.allclose(out[1.0] - out[0.5], out[0.5] - out[0.0], atol=1e-6)


def test_noise_scale_one_is_the_pinned_sampler():
    """test_diffusion's pinned run (from before the switch) with noise_scale = 1 given."""
    from test_diffusion import PINNED_ANCESTRAL_ROW, PINNED_ANCESTRAL_SUM

    ap = lambda x, t, c: 0.5 * torch.tanh(x) + 0.1  # noqa: E731
    sp = lambda x, t, c: 0.9 * x - 0.2 * (t[:, None, None] / 1000)  # noqa: E731
    config = SamplerConfig(steps=8, noise_scale=1.0)
    out = composite_sample({"ap": ap, "sp": sp}, COND, SCHEDULE, config, torch.Generator().manual_seed(42),
                           motion_dim=K, upper_mask=MASK)
    assert float(out.sum()) == pytest.approx(PINNED_ANCESTRAL_SUM, abs=1e-4)
    assert out[0, 0].tolist() == pytest.approx(PINNED_ANCESTRAL_ROW, abs=1e-5)
    half = composite_sample({"ap": ap, "sp": sp}, COND, SCHEDULE, replace(config, noise_scale=0.5),
                            torch.Generator().manual_seed(42), motion_dim=K, upper_mask=MASK)
    assert not torch.allclose(half, out)


# --- the predictor, on real windows ------------------------------------------------------------

@pytest.fixture(scope="module")
def cache(prepared_cache) -> MotionCache:
    return MotionCache(prepared_cache)


def tiny_model(cache: MotionCache, method: str) -> TrainedModel:
    torch.manual_seed(0)
    model = TrainedModel(load_config([], [*TINY, f"method={method}"]))
    model.mean.copy_(cache.normalizer.mean)
    model.std.copy_(cache.normalizer.std)
    model.offsets.copy_(cache.offsets)
    return model


@pytest.fixture(scope="module")
def had(cache) -> TrainedModel:
    return tiny_model(cache, "had")


@pytest.fixture(scope="module")
def agrol(cache) -> TrainedModel:
    return tiny_model(cache, "agrol")


@pytest.fixture(scope="module")
def sparse(cache) -> torch.Tensor:
    """(3, 12, 54): three real windows of a test take."""
    take = cache.split_features("test")[0]
    return take.sparse[: 3 * WINDOW].float().reshape(3, WINDOW, -1)


@pytest.fixture(scope="module")
def short_takes(cache) -> list[EvalSequence]:
    """Two test takes cut to 30 frames (3 windows of 12 each, the last one shifted back)."""
    return [EvalSequence(s.name, s.sparse[:30], s.rot6d[:30], s.positions[:30]) for s in cache.split_features("test")[:2]]


def todays_predict(model, name: str, sampler: SamplerConfig, sparse: torch.Tensor, generators) -> torch.Tensor:
    """The predictor's path before K existed: one composite sample, de-normalised."""
    denoisers, sampler = sampler_denoisers(model, name, sampler)
    with torch.inference_mode():
        x0 = composite_sample(denoisers, sparse, model.schedule, sampler, generators, motion_dim=MOTION_DIM,
                              upper_mask=model.upper_mask)
    return x0 * model.std + model.mean


def gram_schmidt_6d(rot6d: torch.Tensor) -> torch.Tensor:
    """(..., 132) -> (..., 132): each joint's two columns made orthonormal (Zhou et al. 2019), written out."""
    x = rot6d.unflatten(-1, (22, 6))
    a = x[..., :3] / x[..., :3].norm(dim=-1, keepdim=True)
    b = x[..., 3:] - (a * x[..., 3:]).sum(-1, keepdim=True) * a
    return torch.cat([a, b / b.norm(dim=-1, keepdim=True)], dim=-1).flatten(-2)


def sample_k_generators(sparse: torch.Tensor, seed: int, k: int) -> list[torch.Generator]:
    """Sample k's generators as plan.sample_generators documents them, computed here."""
    windows = sparse.float().contiguous().numpy()
    return [torch.Generator().manual_seed(zlib.crc32(f"sample {k}".encode(), zlib.crc32(w.tobytes(), seed)))
            for w in windows]


@pytest.mark.parametrize("method, name", [("had", "had"), ("had", "han_sp"), ("agrol", "agrol")])
def test_one_sample_is_todays_predictor(request, method, name, sparse):
    model = request.getfixturevalue(method)
    config = SamplerConfig(samples=1, noise_scale=1.0)
    want = todays_predict(model, name, config, sparse, window_generators(sparse, SEED))
    assert torch.equal(predictor(model, name, config, SEED)(sparse), want)
    assert torch.equal(predictor(model, name, SamplerConfig(), SEED)(sparse), want)  # the defaults


@pytest.mark.parametrize("method, name", [("had", "had"), ("agrol", "agrol")])
def test_two_samples_are_the_mean_of_two_single_samples(request, method, name, sparse):
    model = request.getfixturevalue(method)
    config = SamplerConfig(samples=2)
    got = predictor(model, name, config, SEED)(sparse)  # (3, 12, 132)
    one = todays_predict(model, name, config, sparse, window_generators(sparse, SEED))
    two = todays_predict(model, name, config, sparse, sample_k_generators(sparse, SEED, 1))
    want = gram_schmidt_6d((one + two) / 2)
    assert torch.allclose(got, want, atol=1e-5), (got - want).abs().max()
    assert not torch.allclose(got, one, atol=1e-3)  # K = 2 is not the first sample
    # each joint of the output is a rotation: orthonormal columns
    cols = got.unflatten(-1, (22, 2, 3))
    assert torch.allclose(cols.norm(dim=-1), torch.ones(()), atol=1e-5)
    assert torch.allclose((cols[..., 0, :] * cols[..., 1, :]).sum(-1), torch.zeros(()), atol=1e-5)
    # the samples themselves: sample 0 is K = 1's output, and K = 4 starts with K = 2's two
    samples = sample_predictor(model, name, config, SEED)(sparse)
    assert samples.shape == (2, *sparse.shape[:2], MOTION_DIM)
    assert torch.allclose(samples[0], one, atol=1e-6)  # a batch of 2B windows: equal to float rounding
    four = sample_predictor(model, name, replace(config, samples=4), SEED)(sparse)
    assert torch.allclose(four[:2], samples, atol=1e-5)


def test_samples_inpaint_the_known_frames_each(had, sparse, cache):
    truth = cache.split_features("test")[0].rot6d[: 3 * WINDOW].float().reshape(3, WINDOW, -1)
    mask = torch.zeros(WINDOW, dtype=torch.bool)
    mask[:4] = True
    samples = sample_predictor(had, "had", SamplerConfig(samples=3), SEED)(sparse, known_rot6d=truth, known_mask=mask)
    assert torch.allclose(samples[:, :, :4], truth[None, :, :4].expand(3, -1, -1, -1), atol=1e-5)
    assert not torch.allclose(samples[0, :, 4:], samples[1, :, 4:], atol=1e-3)
    row_mask = mask.expand(3, -1).clone()  # (B, N) masks are repeated per sample too
    out = predictor(had, "had", SamplerConfig(samples=3), SEED)(sparse, known_rot6d=truth, known_mask=row_mask)
    assert torch.allclose(out[:, :4], gram_schmidt_6d(truth[:, :4]), atol=1e-5)


@pytest.mark.parametrize("method, name", [("had", "had"), ("agrol", "agrol")])
def test_noise_scale_reaches_the_predictor(request, method, name, sparse):
    model = request.getfixturevalue(method)
    full = predictor(model, name, SamplerConfig(), SEED)(sparse)
    half = predictor(model, name, SamplerConfig(noise_scale=0.5), SEED)(sparse)
    assert (full - half).abs().max() > 1e-5  # a small untrained network: x_t moves its x0 a little
    # DDIM with eta 0 from x_T = 0 is deterministic: two seeds give one sample
    still = SamplerConfig(kind=SamplerKind.ddim, eta=0.0, noise_scale=0.0)
    assert torch.equal(predictor(model, name, still, 1)(sparse), predictor(model, name, still, 2)(sparse))
    assert not torch.equal(predictor(model, name, replace(still, noise_scale=1.0), 1)(sparse),
                           predictor(model, name, replace(still, noise_scale=1.0), 2)(sparse))


def test_the_real_networks_start_at_zero_with_noise_scale_zero(had, sparse):
    denoisers, config = sampler_denoisers(had, "had", SamplerConfig(noise_scale=0.0))
    starts = []

    def recording(net, seen: list):
        def call(x, t, c):
            seen.append(x.clone())
            return net(x, t, c)
        return call

    for seed in (1, 2):
        seen: list = []
        recorded = {k: recording(net, seen) for k, net in denoisers.items()}
        composite_sample(recorded, sparse, had.schedule, config, window_generators(sparse, seed),
                         motion_dim=MOTION_DIM, upper_mask=had.upper_mask)
        starts.append(seen[0])
    assert torch.equal(starts[0], torch.zeros_like(starts[0])) and torch.equal(starts[0], starts[1])


def test_mean_rot6d_of_one_rotation_is_it():
    from had_lightning.geometry import axis_angle_to_rot6d

    r = axis_angle_to_rot6d(torch.tensor([[0.3, -0.2, 0.9], [1e-7, 0.0, 0.0]], dtype=torch.float64))  # (2, 6)
    assert torch.allclose(mean_rot6d(torch.stack([r, r, r]), dim=0), r, atol=1e-12)
    flipped = torch.stack([r, -r])  # a mean of 0: no rotation to make of it, but no crash in the shape
    assert mean_rot6d(flipped, dim=0).shape == r.shape


# --- the spread ---------------------------------------------------------------------------------

def test_identical_samples_spread_nothing(had, short_takes, cache):
    still = SamplerConfig(kind=SamplerKind.ddim, eta=0.0, noise_scale=0.0, samples=3)
    result = sample_spread(sample_predictor(had, "had", still, SEED), short_takes, cache.offsets, 3, window=WINDOW)
    for take in result.per_sequence.values():
        assert max(take["spread"]) < 1e-4  # cm: float rounding of one batch of identical rows
        assert take["mean_error"] == pytest.approx(take["sample_error"], rel=1e-6, abs=1e-5)  # float32 positions
    assert set(result.groups()) == set(GROUPS)


def test_noisy_samples_spread_and_match_the_protocol_metrics(had, short_takes, cache):
    config = SamplerConfig(samples=3)
    result = sample_spread(sample_predictor(had, "had", config, SEED), short_takes, cache.offsets, 3, window=WINDOW)
    spread = result.per_joint("spread")
    assert spread[Joint.head] < 1e-4  # the head is put on the tracked head (to float rounding)
    assert min(s for j, s in enumerate(spread) if j != Joint.head) > 0
    groups = result.groups()
    # "error of their mean" is the K = 3 predictor's protocol error, "one sample" K = 1's
    many = evaluate(predictor(had, "had", config, SEED), short_takes, cache.offsets, window=WINDOW).mean
    one = evaluate(predictor(had, "had", replace(config, samples=1), SEED), short_takes, cache.offsets,
                   window=WINDOW).mean
    for group, key in (("all", "mpjpe"), ("hands", "hand_pe"), ("upper", "upper_pe"), ("lower", "lower_pe"),
                       ("root", "root_pe")):
        assert groups[group]["mean_error"] == pytest.approx(many[key], abs=1e-4), group
        assert groups[group]["sample_error"] == pytest.approx(one[key], abs=1e-4), group
    assert -1 <= result.correlation() <= 1
    table = result.to_markdown()
    assert "| hands |" in table and "| l_wrist |" in table and "spread of 3 samples" in table
    with pytest.raises(ValueError, match="at least 2"):
        sample_spread(sample_predictor(had, "had", config, SEED), short_takes, cache.offsets, 1, window=WINDOW)


# --- what results record, and what refuses the switches -------------------------------------------

def test_results_record_how_they_were_sampled(had, agrol):
    for model, name in ((had, "had"), (agrol, "agrol")):
        assert plan_record(model, name)["samples"] == 1 and plan_record(model, name)["noise_scale"] == 1.0
        before = model.cfg
        try:
            model.cfg = with_eval_overrides(model.cfg, ["sampler.samples=4", "sampler.noise_scale=0.5"])
            record = plan_record(model, name)
        finally:
            model.cfg = before
        assert (record["samples"], record["noise_scale"]) == (4, 0.5)
    for bad in ("sampler.samples=0", "sampler.noise_scale=-1"):
        with pytest.raises(ConfigError, match=bad.split("=")[0]):
            load_config([], [bad])


def test_an_older_table_without_the_switches_is_the_same_table():
    sampler = {"steps": 8, "pmr_share": 0.25, "phases": "had", "kind": "ancestral", "eta": 0.0}  # before #22 §2
    old = ScoredOn("abc", "cache/x", "test", ["t"], ["had"], sampler, 1234)
    same = replace(old, sampler={**sampler, "noise_scale": 1.0, "samples": 1})
    assert old.differences(same) == []
    changed = old.differences(replace(old, sampler={**sampler, "noise_scale": 1.0, "samples": 4}))
    assert len(changed) == 1 and "sampler.samples=4, the table's 1" in changed[0]


def test_the_exported_sampler_refuses_what_it_cannot_run(had):
    assert unrolled_sampler(had, "had") is not None
    before = had.cfg
    try:
        had.cfg = with_eval_overrides(had.cfg, ["sampler.samples=2"])
        with pytest.raises(ValueError, match="one sample"):
            unrolled_sampler(had, "had")
    finally:
        had.cfg = before


# --- the command ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def one_take(prepared_cache, tmp_path_factory) -> Path:
    from had_lightning.sweeps.subset import shortest_takes, subset_cache

    return subset_cache(prepared_cache, tmp_path_factory.mktemp("one_take"), shortest_takes(prepared_cache, 1))


def test_the_spread_command_writes_its_table(one_take, tmp_path, capsys):
    out = tmp_path / "spread"
    argv = ["spread", "--ckpt", str(SHIPPED / "checkpoints" / "best.ckpt"), "--cache", str(one_take), "--samples", "2",
            "--out", str(out), "sampler.noise_scale=0.5"]
    assert cli_main(argv) == 0
    data = json.loads((out / "spread.json").read_text())
    assert data["samples"] == 2 and data["takes"] == 1 and set(data["groups"]) == set(GROUPS)
    assert data["record"]["plans"]["had"]["samples"] == 2 and data["record"]["plans"]["had"]["noise_scale"] == 0.5
    assert data["groups"]["hands"]["spread"] > 0
    assert "| hands |" in (out / "spread.md").read_text() and "noise_scale=0.5" in capsys.readouterr().out
    assert cli_main(["spread", "--ckpt", str(SHIPPED / "checkpoints" / "best.ckpt"), "--cache", str(one_take),
                     "--samples", "1"]) == 2
    assert "at least 2" in capsys.readouterr().err
    assert cli_main(["spread", "--ckpt", str(SHIPPED / "checkpoints" / "best.ckpt"), "han.latent_dim=8"]) == 2
