"""The networks at small sizes: Table 2's configurations, gradients, wiring, and paper-size counts."""

from __future__ import annotations

from dataclasses import replace
from enum import Enum

import pytest
import torch

from had_lightning.geometry.skeleton import (
    ARMS,
    LEGS,
    LOWER_BODY,
    MOTION_DIM,
    SPARSE_DIM,
    TORSO,
    UPPER_BODY,
    joint_feature_index,
)
from had_lightning.models import (
    HAN,
    AGRoLConfig,
    AvatarPoserConfig,
    BasicBlock,
    HANConfig,
    HANOutput,
    HeadKind,
    HMRPartition,
    ModelKind,
    TFPUpsample,
    TimestepEmbedder,
    build_model,
    parameter_table,
    table2_variants,
    upper_body_feature_mask,
)
from had_lightning.models.han import HierarchicalMotionRefinement, TemporalFeaturePyramid

B, N = 2, 10  # N = 10 is divisible by neither 4 nor 8: TFP's ceil pooling is exercised
SMALL = HANConfig(frames=N, latent_dim=16, ife_blocks=2, tfp_scales=(2, 4, 8), hmr_dim=8)


def inputs(seed: int = 0, batch: int = B, frames: int = N):
    g = torch.Generator().manual_seed(seed)
    x = torch.randn(batch, frames, MOTION_DIM, generator=g)
    t = torch.randint(0, 1000, (batch,), generator=g)
    c = torch.randn(batch, frames, SPARSE_DIM, generator=g)
    return x, t, c


def small(**overrides) -> HAN:
    torch.manual_seed(0)
    return HAN(replace(SMALL, **overrides))


@pytest.mark.parametrize("name", list(table2_variants()))
def test_table2_variant_forward_backward_reaches_every_parameter(name):
    model = small(**table2_variants()[name])
    out = model(*inputs())
    assert isinstance(out, HANOutput)
    assert out.coarse.shape == out.final.shape == (B, N, MOTION_DIM)
    (out.coarse.square().mean() + out.final.square().mean()).backward()  # Eq. (16)'s two terms
    for pname, p in model.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, pname


@pytest.mark.parametrize("name", list(table2_variants()))
def test_disabled_components_have_no_parameters(name):
    cfg = replace(SMALL, **table2_variants()[name])
    model = HAN(cfg)
    prefixes = {p.split(".")[0] for p, _ in model.named_parameters()}
    for component, enabled in (("ife", cfg.ife), ("tfp", cfg.tfp), ("hmr", cfg.hmr)):
        assert (component in prefixes) == enabled, component
        assert (getattr(model, component) is not None) == enabled
    out = model(*inputs())
    if not cfg.hmr:
        assert torch.equal(out.coarse, out.final)


def test_table2_has_the_papers_seven_rows():
    rows = table2_variants()
    assert len(rows) == 7
    assert rows["han_sp"]["head"] is HeadKind.sp and rows["han_ap"]["head"] is HeadKind.ap
    assert all(HANConfig(**o) for o in rows.values())


def _perturb(module: torch.nn.Module) -> None:
    with torch.no_grad():
        for p in module.parameters():
            p.add_(torch.randn_like(p))


def test_ap_takes_upper_body_from_f_i_and_lower_from_f_t():
    """Changing TFP changes f_T only: AP's upper features must not move, its lower ones must."""
    upper, lower = joint_feature_index(UPPER_BODY), joint_feature_index(LOWER_BODY)
    for head, upper_moves in ((HeadKind.ap, False), (HeadKind.sp, True)):
        model = small(head=head, hmr=False)
        x, t, c = inputs()
        before = model(x, t, c).coarse
        _perturb(model.tfp)
        after = model(x, t, c).coarse
        assert torch.allclose(before[..., upper], after[..., upper]) != upper_moves, head
        assert not torch.allclose(before[..., lower], after[..., lower])


def test_upper_body_feature_mask_matches_the_ap_split():
    mask = upper_body_feature_mask()
    assert mask.shape == (MOTION_DIM,) and mask.dtype == torch.bool
    assert mask.nonzero().flatten().tolist() == sorted(joint_feature_index(UPPER_BODY))
    assert (~mask).sum() == len(joint_feature_index(LOWER_BODY))


def test_hmr_is_hierarchical():
    """Eqs. (9)-(11): torso reads torso; arms read torso, arms; legs read all three."""
    torch.manual_seed(0)
    hmr = HierarchicalMotionRefinement(SMALL)
    coarse, emb = torch.randn(B, N, MOTION_DIM), torch.randn(B, SMALL.latent_dim)
    idx = {name: joint_feature_index(p) for name, p in (("torso", TORSO), ("arms", ARMS), ("legs", LEGS))}
    base = hmr(coarse, emb)
    for encoder, unchanged, changed in (
        ("legs_encoder", ["torso", "arms"], ["legs"]),
        ("arms_encoder", ["torso"], ["arms", "legs"]),
        ("torso_encoder", [], ["torso", "arms", "legs"]),
    ):
        probe = HierarchicalMotionRefinement(SMALL)
        probe.load_state_dict(hmr.state_dict())
        _perturb(getattr(probe, encoder))
        out = probe(coarse, emb)
        for part in unchanged:
            assert torch.allclose(out[..., idx[part]], base[..., idx[part]]), (encoder, part)
        for part in changed:
            assert not torch.allclose(out[..., idx[part]], base[..., idx[part]]), (encoder, part)


def test_hmr_residual_and_direct():
    torch.manual_seed(0)
    coarse, emb = torch.randn(B, N, MOTION_DIM), torch.randn(B, SMALL.latent_dim)
    res = HierarchicalMotionRefinement(SMALL)
    direct = HierarchicalMotionRefinement(replace(SMALL, hmr_residual=False))
    direct.load_state_dict(res.state_dict())
    assert torch.allclose(res(coarse, emb), coarse + direct(coarse, emb), atol=1e-6)


def test_tfp_handles_frames_not_divisible_by_the_scale():
    tfp = TemporalFeaturePyramid(SMALL)
    assert [b.frames for b in tfp.blocks] == [5, 3, 2]  # ceil(10 / s)
    f = torch.randn(B, N, SMALL.latent_dim)
    assert tfp(f, torch.randn(B, SMALL.latent_dim)).shape == f.shape


def test_tfp_interp_upsampling_is_linear_interpolation_then_a_per_frame_mlp():
    """interp_mlp: a constant low-rate feature stays constant over time after Up (a per-frame
    map of a linear interpolation), and a frame's output depends only on its neighbours."""
    torch.manual_seed(0)
    tfp = TemporalFeaturePyramid(replace(SMALL, tfp_upsample=TFPUpsample.interp_mlp))
    up = tfp.upsample[0]
    assert up[0].in_features == SMALL.latent_dim  # over features, not over frames
    const = torch.ones(B, 5, SMALL.latent_dim) * torch.randn(1, 1, SMALL.latent_dim)
    high = tfp._up(up, const)  # (B, N, D)
    assert high.shape == (B, N, SMALL.latent_dim)
    assert torch.allclose(high, high[:, :1].expand_as(high), atol=1e-6)
    ramp = torch.linspace(0, 1, 5)[None, :, None].expand(B, 5, SMALL.latent_dim)
    expected = torch.nn.functional.interpolate(ramp.transpose(1, 2), size=N, mode="linear").transpose(1, 2)
    assert torch.allclose(tfp._up(up, ramp), up(expected), atol=1e-6)
    # Up runs its first Linear before the interpolation (they commute): the same map on any input
    noisy = torch.randn(B, 5, SMALL.latent_dim)
    expected = torch.nn.functional.interpolate(noisy.transpose(1, 2), size=N, mode="linear").transpose(1, 2)
    assert torch.allclose(tfp._up(up, noisy), up(expected), atol=1e-5)
    with torch.autocast("cpu", torch.bfloat16):  # under bf16 it stays that map to bf16 rounding
        assert torch.allclose(tfp._up(up, noisy).float(), up(expected).float(), atol=0.05)
    # time_mlp mixes every low-rate frame into every output frame; interp_mlp only neighbours
    probe = ramp.clone()
    probe[:, 0] += 1.0
    changed = (tfp._up(up, probe) - tfp._up(up, ramp)).abs().amax(dim=(0, 2)) > 1e-7
    assert changed[:3].all() and not changed[-3:].any()


def test_a_han_with_the_linear_first_up_is_the_han_with_interpolate_first():
    """The speed swap in TFP's Up (bench.sampling.kernel_swaps) changes no number: the whole network's
    output and its gradients equal the interpolate-first Up's, fp32, same weights."""
    import copy
    import types

    from had_lightning.bench.sampling.kernel_swaps import _interpolate_first_up

    torch.manual_seed(0)
    cfg = replace(SMALL, tfp_upsample=TFPUpsample.interp_mlp, frames=30)
    fast = HAN(cfg)
    slow = copy.deepcopy(fast)
    slow.tfp._up = types.MethodType(_interpolate_first_up, slow.tfp)
    x, c = torch.randn(B, 30, MOTION_DIM), torch.randn(B, 30, SPARSE_DIM)
    t = torch.randint(0, 1000, (B,))
    outs = []
    for net in (fast, slow):
        out = net(x, t, c)
        (out.final.square().mean() + out.coarse.square().mean()).backward()
        outs.append((out.final.detach(), [p.grad.clone() for p in net.parameters()]))
    assert torch.allclose(outs[0][0], outs[1][0], atol=1e-5)
    for a, b in zip(outs[0][1], outs[1][1]):
        assert torch.allclose(a, b, atol=1e-5, rtol=1e-4)


def test_hmr_without_partition_refines_the_whole_body_at_once():
    torch.manual_seed(0)
    hmr = HierarchicalMotionRefinement(replace(SMALL, hmr_partition=HMRPartition.none))
    assert hmr.parts == ("body",) and hmr.body_fc.out_features == MOTION_DIM
    coarse, emb = torch.randn(B, N, MOTION_DIM), torch.randn(B, SMALL.latent_dim)
    base = hmr(coarse, emb)
    probe = torch.tensor(joint_feature_index(LEGS))
    moved = coarse.clone()
    moved[..., probe] += 1.0  # a leg change reaches the torso: no hierarchy
    idx = joint_feature_index(TORSO)
    assert not torch.allclose(hmr(moved, emb)[..., idx], base[..., idx])


def test_time_conv_fixes_the_frame_count():
    model = small()
    with pytest.raises(ValueError, match="frames"):
        model(*inputs(frames=N + 1))


def test_basic_block_without_embedding_and_input_projection():
    block = BasicBlock(8, frames=4, in_dim=16)
    assert block(torch.randn(3, 4, 16)).shape == (3, 4, 8)
    with pytest.raises(ValueError):
        block(torch.randn(3, 4, 16), torch.randn(3, 8))
    assert BasicBlock(8, 4, emb_dim=5)(torch.randn(3, 4, 8), torch.randn(3, 5)).shape == (3, 4, 8)


def test_timestep_embedding_distinguishes_steps():
    emb = TimestepEmbedder(16)(torch.tensor([0, 1, 999]))
    assert emb.shape == (3, 16)
    assert torch.allclose(emb[0, :8], torch.ones(8)) and torch.allclose(emb[0, 8:], torch.zeros(8))
    assert not torch.allclose(emb[1], emb[2])
    assert sum(p.numel() for p in TimestepEmbedder(16, mlp=True).parameters()) == 2 * (16 * 16 + 16)


def test_build_model_every_kind_runs_small():
    x, t, c = inputs()
    agrol_cfg = AGRoLConfig(frames=N, latent_dim=16, num_blocks=2)
    assert build_model(ModelKind.agrol, agrol_cfg)(x, t, c).shape == (B, N, MOTION_DIM)
    assert build_model("agrol_mlp", agrol_cfg)(c).shape == (B, N, MOTION_DIM)
    ap_cfg = AvatarPoserConfig(embed_dim=16, num_heads=2, ffn_dim=32, window=4, head_hidden=16)
    assert build_model(ModelKind.avatarposer, ap_cfg)(c).shape == (B, N, MOTION_DIM)
    assert build_model(ModelKind.han, SMALL)(x, t, c).final.shape == (B, N, MOTION_DIM)
    with pytest.raises(TypeError):
        build_model(ModelKind.han, agrol_cfg)


def test_agrol_gradients_reach_every_parameter():
    model = build_model(ModelKind.agrol, AGRoLConfig(frames=N, latent_dim=16, num_blocks=3))
    model(*inputs()).square().mean().backward()
    for pname, p in model.named_parameters():
        assert p.grad is not None and p.grad.abs().sum() > 0, pname


def test_avatarposer_is_causal_over_its_window():
    torch.manual_seed(0)
    window = 4
    model = build_model(ModelKind.avatarposer, AvatarPoserConfig(embed_dim=16, num_heads=2, ffn_dim=32,
                                                                 window=window, head_hidden=16)).eval()
    _, _, c = inputs()
    base = model(c)
    j = 5
    c2 = c.clone()
    c2[:, j] += 1.0
    out = model(c2)
    same = torch.isclose(out, base, atol=1e-6).all(dim=-1).all(dim=0)  # (N,)
    assert same[:j].all()  # the past never sees the future
    assert not same[j : j + window].any()  # frames j..j+w-1 have frame j in their window
    assert same[j + window :].all()  # later frames no longer do
    # front padding: the first frame's window is that frame repeated
    first_only = model(c[:, :1].expand(B, window, SPARSE_DIM).contiguous())
    assert torch.allclose(first_only[:, -1], base[:, 0], atol=1e-5)
    # training's newest-K frames are the same poses as the full sequence's last K
    assert torch.allclose(model(c, last=3), base[:, -3:], atol=1e-5)


def test_paper_size_parameter_counts():
    counts = dict(parameter_table())
    assert list(counts) == ["HAN-SP", "HAN-AP", "AGRoL", "AGRoL-MLP", "AvatarPoser"]
    assert abs(counts["AGRoL"] / 7.48e6 - 1) < 0.02  # AGRoL's published 7.48 M
    assert abs(counts["AvatarPoser"] / 4.12e6 - 1) < 0.02  # AvatarPoser's published 4.12 M
    assert counts["AGRoL-MLP"] < counts["AGRoL"]
    # HAN is about AGRoL's size: 7.70 M with the per-frame TFP MLPs (the default, 3 x 2 x D²),
    # 6.28 M with the learned maps over time.
    assert abs(counts["HAN-SP"] / 7.70e6 - 1) < 0.01 and abs(counts["HAN-SP"] / counts["AGRoL"] - 1) < 0.05
    time_mlp = sum(p.numel() for p in HAN(replace(HANConfig(), tfp_upsample=TFPUpsample.time_mlp)).parameters())
    assert abs(time_mlp / 6.28e6 - 1) < 0.01


def test_paper_size_forward_runs():
    x, t, c = inputs(batch=1, frames=196)
    assert build_model(ModelKind.han)(x, t, c).final.shape == (1, 196, MOTION_DIM)


@pytest.mark.parametrize("enum", [ModelKind, HeadKind, TFPUpsample, HMRPartition])
def test_choice_enums_are_str_with_names_equal_to_values(enum: type[Enum]):
    for member in enum:
        assert isinstance(member, str) and member.name == member.value


@pytest.mark.parametrize("head", ["sp", "ap"])
def test_joint_permutation_backward_equals_index_select_backward(head, monkeypatch):
    """permute_joints' own backward (the inverse permutation) gives exactly index_select's
    gradients (an index_add into zeros), through a whole HAN with HMR and both heads."""
    from had_lightning.models import han as han_module

    def run() -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        torch.manual_seed(0)
        net = han_module.HAN(han_module.HANConfig(latent_dim=32, ife_blocks=1, hmr_dim=16, frames=24,
                                                   tfp_scales=(2, 4), head=han_module.HeadKind(head)))
        x = torch.randn(3, 24, 132, requires_grad=True)
        out = net(x, torch.tensor([1, 5, 9]), torch.randn(3, 24, 54))
        (out.final.square().sum() + out.coarse.sum()).backward()
        return out.final.detach(), {"x": x.grad, **{n: p.grad for n, p in net.named_parameters()}}

    final, grads = run()
    calls = []
    original = han_module._JointPermutation.apply
    monkeypatch.setattr(han_module._JointPermutation, "apply", lambda *a: calls.append(1) or original(*a))
    run()
    assert calls, "the custom backward was not used"
    monkeypatch.setattr(han_module, "permute_joints", lambda x, order, inverse: han_module._select_joints(x, order))
    plain_final, plain_grads = run()
    assert torch.equal(final, plain_final)
    assert all(torch.equal(grads[k], plain_grads[k]) for k in grads), [k for k in grads if not torch.equal(grads[k], plain_grads[k])]
