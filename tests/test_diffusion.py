"""Schedule math, the samplers and HAD's composite sampler, run with toy lambda denoisers."""

from __future__ import annotations

import ast
import math
from enum import Enum
from pathlib import Path

import pytest
import torch

from had_lightning.diffusion import (
    NoiseSchedule,
    PhasePlan,
    SamplerConfig,
    SamplerKind,
    ScheduleConfig,
    ScheduleKind,
    StepKind,
    composite_sample,
    denoiser_calls,
    linear_betas,
    merge_upper_lower,
    pmr_steps,
    sample_loop,
    step_plan,
)
from diffusion_support import COND, K, MASK, SCHEDULE



def recorder(value: float, calls: list, name: str):
    """A denoiser returning the constant ``value`` and logging (name, t) per call."""
    def denoise(x_t, t, cond):
        assert t.dtype == torch.long and t.shape == (x_t.shape[0],) and (t == t[0]).all()
        calls.append((name, int(t[0])))
        return torch.full_like(x_t, value)

    return denoise


def run(config: SamplerConfig, seed: int = 0, **kwargs):
    calls: list = []
    nets = {"ap": recorder(1.0, calls, "ap"), "sp": recorder(-1.0, calls, "sp")}
    out = composite_sample(nets, COND, SCHEDULE, config, torch.Generator().manual_seed(seed),
                           motion_dim=K, upper_mask=MASK, **kwargs)
    return out, calls


# --- schedule ---------------------------------------------------------------------------

def test_respaced_five_steps_are_agrols_test_schedule():
    spaced = SCHEDULE.respace(5)
    assert spaced.timesteps.tolist() == [0, 200, 400, 600, 800]
    assert torch.allclose(spaced.alphas_cumprod, SCHEDULE.alphas_cumprod[[0, 200, 400, 600, 800]], rtol=1e-12)
    assert torch.equal(spaced.respace(5).timesteps, spaced.timesteps)  # respacing to its own length: no-op


def test_cosine_alpha_bar_matches_the_formula():
    f = lambda u: math.cos((u + 0.008) / 1.008 * math.pi / 2) ** 2  # noqa: E731
    for t in (0, 1, 100, 500, 900, 980):
        # ᾱ after steps 0..t is abar((t+1)/T); the beta clip at 0.999 only bites at the very end
        assert math.isclose(float(SCHEDULE.alphas_cumprod[t]), f((t + 1) / 1000) / f(0), rel_tol=1e-9)
    assert float(SCHEDULE.betas.max()) == pytest.approx(0.999)


def test_linear_schedule_endpoints():
    betas = linear_betas(1000)
    assert float(betas[0]) == pytest.approx(1e-4) and float(betas[-1]) == pytest.approx(0.02)
    lin = NoiseSchedule.from_config(ScheduleConfig(kind=ScheduleKind.linear, steps=1000))
    assert torch.allclose(lin.alphas_cumprod, torch.cumprod(1 - betas, 0))


def test_q_sample_statistics():
    g = torch.Generator().manual_seed(0)
    x0 = torch.full((20000, 4), 2.0)
    for t in (50, 500, 950):
        k = torch.full((x0.shape[0],), t)
        xt = SCHEDULE.q_sample(x0, k, torch.randn(x0.shape, generator=g))
        abar = float(SCHEDULE.alphas_cumprod[t])
        assert float(xt.mean()) == pytest.approx(2.0 * math.sqrt(abar), abs=0.02)
        assert float(xt.std()) == pytest.approx(math.sqrt(1 - abar), abs=0.02)


def test_q_sample_per_sample_steps():
    g = torch.Generator().manual_seed(3)
    x0, noise = torch.randn(3, 4, K, generator=g), torch.randn(3, 4, K, generator=g)
    k = torch.tensor([0, 500, 999])
    xt = SCHEDULE.q_sample(x0, k, noise)
    for i, t in enumerate(k.tolist()):
        abar = float(SCHEDULE.alphas_cumprod[t])
        # float32 coefficients against float64 ones: a few ulps on values up to ~4.
        assert torch.allclose(xt[i], math.sqrt(abar) * x0[i] + math.sqrt(1 - abar) * noise[i], atol=1e-5, rtol=1e-5)


def test_posterior_matches_the_papers_sigma():
    x0, xt = torch.randn(3, 4, K), torch.randn(3, 4, K)
    spaced = SCHEDULE.respace(5)
    for k in (1, 2, 4):
        abar, prev = float(spaced.alphas_cumprod[k]), float(spaced.alphas_cumprod[k - 1])
        beta = 1 - abar / prev
        post = spaced.posterior(x0, xt, k)
        # Sec. 3.1: sigma² = (1 - ᾱ_{t-1}) / (1 - ᾱ_t) · β_t; the mean of q(x_{t-1} | x_t, x0)
        assert float(post.variance[0, 0, 0]) == pytest.approx((1 - prev) / (1 - abar) * beta, rel=1e-6)
        mean = (math.sqrt(prev) * beta / (1 - abar)) * x0 + (math.sqrt(1 - beta) * (1 - prev) / (1 - abar)) * xt
        assert torch.allclose(post.mean, mean, atol=1e-6)
    # per-sample steps give the same numbers as one step for the batch
    per_sample = spaced.posterior(x0, xt, torch.tensor([2, 2, 2]))
    assert torch.allclose(per_sample.mean, spaced.posterior(x0, xt, 2).mean)


def test_sample_timesteps_is_uniform_and_seeded():
    a = SCHEDULE.sample_timesteps(5000, "cpu", torch.Generator().manual_seed(1))
    b = SCHEDULE.sample_timesteps(5000, "cpu", torch.Generator().manual_seed(1))
    assert torch.equal(a, b) and a.dtype == torch.long
    assert 0 <= int(a.min()) and int(a.max()) <= 999 and abs(float(a.float().mean()) - 499.5) < 15
    assert not torch.equal(a, SCHEDULE.sample_timesteps(5000, "cpu", torch.Generator().manual_seed(2)))


def test_sample_timesteps_draws_every_step_uniformly():
    """The distribution, not a summary of it: every one of R steps drawn, counts passing a
    chi-square test, mean and variance those of the discrete uniform on 0..R-1."""
    from scipy.stats import chisquare

    for schedule in (SCHEDULE.respace(20), SCHEDULE):
        r, n = schedule.num_steps, 200 * schedule.num_steps
        draws = schedule.sample_timesteps(n, "cpu", torch.Generator().manual_seed(3))
        counts = torch.bincount(draws, minlength=r)
        assert counts.shape == (r,) and int(counts.min()) > 0  # all values hit, none outside 0..R-1
        assert chisquare(counts.numpy()).pvalue > 1e-3
        mean, var = (r - 1) / 2, (r**2 - 1) / 12
        assert abs(float(draws.double().mean()) - mean) < 4 * math.sqrt(var / n)
        assert float(draws.double().var()) == pytest.approx(var, rel=0.05)


# --- plain samplers ---------------------------------------------------------------------

@pytest.mark.parametrize("kind", list(SamplerKind))
def test_a_perfect_denoiser_gives_back_x0(kind):
    x0 = torch.randn(2, 4, K, generator=torch.Generator().manual_seed(3))
    out = sample_loop(lambda x, t, c: x0, COND, SCHEDULE.respace(5), torch.Generator().manual_seed(0),
                      motion_dim=K, kind=kind)
    if kind is SamplerKind.ddim:
        assert torch.equal(out, x0)  # at the last step ᾱ_prev = 1: exactly x0_hat
    else:
        assert torch.allclose(out, x0, atol=1e-6)


def test_ddim_eta_zero_is_deterministic_and_consistent():
    """With eta = 0 and a perfect denoiser every x_k lies on sqrt(ᾱ_k) x0 + sqrt(1-ᾱ_k) eps, eps fixed."""
    x0 = torch.randn(2, 4, K, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    spaced, seen = SCHEDULE.respace(5), []

    def perfect(x, t, c):
        seen.append(x.clone())
        return x0

    sample_loop(perfect, COND.double(), spaced, torch.Generator().manual_seed(0), motion_dim=K,
                kind=SamplerKind.ddim)
    eps = [(x - spaced.alphas_cumprod[k].sqrt().item() * x0) / (1 - spaced.alphas_cumprod[k]).sqrt().item()
           for x, k in zip(seen, reversed(range(5)))]
    for e in eps[1:]:
        assert torch.allclose(e, eps[0], atol=1e-9)  # float64: k = 0 divides by sqrt(1 - ᾱ_0) ~ 0.006


def test_sampler_uses_only_the_generator():
    den = lambda x, t, c: 0.5 * x  # noqa: E731
    a = sample_loop(den, COND, SCHEDULE.respace(5), torch.Generator().manual_seed(7), motion_dim=K)
    torch.manual_seed(123)  # global RNG must not matter
    b = sample_loop(den, COND, SCHEDULE.respace(5), torch.Generator().manual_seed(7), motion_dim=K)
    c = sample_loop(den, COND, SCHEDULE.respace(5), torch.Generator().manual_seed(8), motion_dim=K)
    assert torch.equal(a, b) and not torch.equal(a, c)


# --- HAD's composite sampler ------------------------------------------------------------

def test_pmr_takes_upper_from_ap_and_lower_from_sp():
    merged = merge_upper_lower(torch.ones(2, 4, K), -torch.ones(2, 4, K), MASK)
    assert merged[..., MASK].eq(1).all() and merged[..., ~MASK].eq(-1).all()
    # the last step returns its x0 estimate, so a PMR-only run ends on the merge
    out, calls = run(SamplerConfig(steps=5, phases=PhasePlan.pmr_only))
    assert torch.allclose(out, merged, atol=1e-6)
    assert [name for name, _ in calls] == ["ap", "sp"] * 5
    assert all(calls[2 * i][1] == calls[2 * i + 1][1] for i in range(5))  # both see the same step


def test_amr_alternates_starting_with_ap():
    out, calls = run(SamplerConfig(steps=6, phases=PhasePlan.amr_only))
    assert [name for name, _ in calls] == ["ap", "sp", "ap", "sp", "ap", "sp"]
    assert [t for _, t in calls] == [833, 666, 500, 333, 166, 0]  # original indices, descending
    assert torch.allclose(out, -torch.ones_like(out), atol=1e-6)  # last step: SP's estimate


def test_had_runs_pmr_then_amr():
    out, calls = run(SamplerConfig(steps=8, pmr_share=0.25))
    assert [name for name, _ in calls] == ["ap", "sp", "ap", "sp"] + ["ap", "sp"] * 3
    assert step_plan(SamplerConfig(steps=8)) == [StepKind.pmr] * 2 + [StepKind.ap, StepKind.sp] * 3
    assert [t for _, t in calls] == [875, 875, 750, 750, 625, 500, 375, 250, 125, 0]


@pytest.mark.parametrize("steps, share, rp", [(8, 0.25, 2), (5, 0.25, 1), (2, 0.25, 1), (8, 0.5, 4),
                                              (8, 0.75, 6), (10, 0.25, 3), (1, 0.25, 0), (3, 1.0, 3)])
def test_number_of_denoiser_calls_is_2rp_plus_ra(steps, share, rp):
    config = SamplerConfig(steps=steps, pmr_share=share)
    assert pmr_steps(steps, share) == rp
    _, calls = run(config)
    assert len(calls) == 2 * rp + (steps - rp) == denoiser_calls(config)
    # with a pair denoiser the PMR steps are one call each
    pair_calls: list = []
    def pair(x, t, c):
        pair_calls.append(int(t[0]))
        return torch.ones_like(x), -torch.ones_like(x)
    out_pair, single_calls = run(config, pair_denoiser=pair)
    assert len(pair_calls) == rp and len(single_calls) == steps - rp
    assert torch.allclose(out_pair, run(config)[0])


def test_single_mode_is_the_plain_sampler():
    den = lambda x, t, c: torch.tanh(x) + 0.01 * t[:, None, None]  # noqa: E731
    config = SamplerConfig(steps=5, phases=PhasePlan.single)
    a = composite_sample({"agrol": den}, COND, SCHEDULE, config, torch.Generator().manual_seed(0), motion_dim=K)
    b = sample_loop(den, COND, SCHEDULE.respace(5), torch.Generator().manual_seed(0), motion_dim=K)
    assert torch.equal(a, b)
    with pytest.raises(ValueError):
        composite_sample({"a": den, "b": den}, COND, SCHEDULE, config, torch.Generator(), motion_dim=K)


def test_pinned_output_for_a_fixed_seed():
    """A run whose every step depends on x_t; numbers computed once and pinned."""
    ap = lambda x, t, c: 0.5 * torch.tanh(x) + 0.1  # noqa: E731
    sp = lambda x, t, c: 0.9 * x - 0.2 * (t[:, None, None] / 1000)  # noqa: E731
    out = {}
    for kind in SamplerKind:
        out[kind] = composite_sample({"ap": ap, "sp": sp}, COND, SCHEDULE, SamplerConfig(steps=8, kind=kind),
                                     torch.Generator().manual_seed(42), motion_dim=K, upper_mask=MASK)
    assert float(out[SamplerKind.ancestral].sum()) == pytest.approx(PINNED_ANCESTRAL_SUM, abs=1e-4)
    assert out[SamplerKind.ancestral][0, 0].tolist() == pytest.approx(PINNED_ANCESTRAL_ROW, abs=1e-5)
    assert float(out[SamplerKind.ddim].sum()) == pytest.approx(PINNED_DDIM_SUM, abs=1e-4)


def independent_loop(kind: SamplerKind, seed: int = 42, steps: int = 8, share: float = 0.25) -> torch.Tensor:
    """test_pinned_output's run recomputed from the papers, in float64, sharing no package code:
    the cosine alpha-bar, t_k = floor(k T / R), the posterior of Eq. (2) (DDIM with eta 0),
    Rp = floor(share R + 0.5) PMR steps (upper body from AP, the rest from SP), then AMR
    alternating AP, SP; noise drawn from the generator in the sampler's order."""
    big_t, s_ = 1000, 0.008
    f = lambda u: math.cos((u + s_) / (1 + s_) * math.pi / 2) ** 2  # noqa: E731
    alphas, abar_full = [], []
    for i in range(big_t):
        alphas.append(1 - min(1 - f((i + 1) / big_t) / f(i / big_t), 0.999))
        abar_full.append(alphas[-1] * (abar_full[-1] if abar_full else 1.0))
    use = [k * big_t // steps for k in range(steps)]
    abar = [abar_full[u] for u in use]
    prev = [1.0] + abar[:-1]
    rp = int(math.floor(share * steps + 0.5))
    plan = ["pmr"] * rp + [("ap", "sp")[i % 2] for i in range(steps - rp)]
    gen = torch.Generator().manual_seed(seed)
    x = torch.randn((*COND.shape[:-1], K), generator=gen).double()
    ap = lambda x, t: 0.5 * torch.tanh(x) + 0.1  # noqa: E731
    sp = lambda x, t: 0.9 * x - 0.2 * (t / 1000)  # noqa: E731
    for step, k in zip(plan, reversed(range(steps))):
        t = use[k]
        x0 = torch.where(MASK, ap(x, t), sp(x, t)) if step == "pmr" else (ap if step == "ap" else sp)(x, t)
        beta = 1 - abar[k] / prev[k]
        if kind is SamplerKind.ddim:
            eps = (x - math.sqrt(abar[k]) * x0) / math.sqrt(1 - abar[k])
            x = math.sqrt(prev[k]) * x0 + math.sqrt(1 - prev[k]) * eps
            continue
        mean = beta * math.sqrt(prev[k]) / (1 - abar[k]) * x0 + (1 - prev[k]) * math.sqrt(1 - beta) / (1 - abar[k]) * x
        if k == 0:
            x = mean
        else:
            sigma = math.sqrt(beta * (1 - prev[k]) / (1 - abar[k]))
            x = mean + sigma * torch.randn(x.shape, generator=gen).double()
    return x


@pytest.mark.parametrize("kind", list(SamplerKind))
def test_pinned_output_is_an_independent_loop(kind):
    ap = lambda x, t, c: 0.5 * torch.tanh(x) + 0.1  # noqa: E731
    sp = lambda x, t, c: 0.9 * x - 0.2 * (t[:, None, None] / 1000)  # noqa: E731
    got = composite_sample({"ap": ap, "sp": sp}, COND, SCHEDULE, SamplerConfig(steps=8, kind=kind),
                           torch.Generator().manual_seed(42), motion_dim=K, upper_mask=MASK)
    want = independent_loop(kind)
    assert torch.allclose(got.double(), want, atol=1e-5), (got.double() - want).abs().max()
    pinned = PINNED_ANCESTRAL_SUM if kind is SamplerKind.ancestral else PINNED_DDIM_SUM
    assert float(want.sum()) == pytest.approx(pinned, abs=1e-4)  # the pinned numbers are these


PINNED_ANCESTRAL_SUM = 6.027703285217285
PINNED_ANCESTRAL_ROW = [-0.10974305868148804, 0.18886683881282806, 0.38385194540023804,
                        0.08753125369548798, -0.05534862354397774, 0.1643446683883667]
PINNED_DDIM_SUM = 4.444026947021484


def test_pmr_needs_the_mask():
    with pytest.raises(ValueError, match="upper_mask"):
        composite_sample({"ap": lambda *a: a[0], "sp": lambda *a: a[0]}, COND, SCHEDULE, SamplerConfig(),
                         torch.Generator(), motion_dim=K)


@pytest.mark.parametrize("enum", [PhasePlan, StepKind, SamplerKind, ScheduleKind])
def test_choice_enums_are_str_with_names_equal_to_values(enum: type[Enum]):
    for member in enum:
        assert isinstance(member, str) and member.name == member.value


def test_diffusion_imports_nothing_else_from_the_package():
    root = Path(__import__("had_lightning.diffusion", fromlist=["x"]).__file__).parent
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                assert node.level <= 1, (path.name, node.module)  # relative: only inside diffusion
                assert node.level == 1 or not (node.module or "").startswith("had_lightning"), path.name
            elif isinstance(node, ast.Import):
                assert not any(a.name.startswith("had_lightning") for a in node.names), path.name
