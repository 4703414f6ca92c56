"""The fidelity switches of issue 13 that live in training: Eq. (3)'s loss and per-network clipping."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from had_lightning.config import load_config, to_container
from had_lightning.models.losses import DiffusionLoss, diffusion_loss, per_joint_l2, squared_l2
from had_lightning.training.module import MotionModule

TINY = ["han.latent_dim=16", "han.ife_blocks=1", "han.hmr_dim=8", "data.window=12", "train.compile=false"]


def test_losses_against_a_hand_computed_value():
    pred = torch.zeros(1, 2, 132)
    target = torch.zeros(1, 2, 132)
    target[0, 0, :6] = torch.tensor([3.0, 4.0, 0, 0, 0, 0])  # joint 0, frame 0: |e| = 5
    target[0, 1, 6:12] = torch.tensor([0, 0, 1.0, 0, 0, 0])  # joint 1, frame 1: |e| = 1
    # 44 joint-frames: sum of norms 6, sum of squared norms 26
    assert per_joint_l2(pred, target).item() == pytest.approx(6 / 44)
    assert squared_l2(pred, target).item() == pytest.approx(26 / 44)
    assert diffusion_loss(DiffusionLoss.squared_l2, pred, target).item() == pytest.approx(26 / 44)
    assert diffusion_loss("per_joint_l2", pred, target).item() == pytest.approx(6 / 44)


def test_loss_switch_reaches_the_training_loss():
    losses = {}
    for kind in DiffusionLoss:
        torch.manual_seed(0)
        module = MotionModule(to_container(load_config([], TINY + [f"train.loss={kind.value}", "train.position_loss.hand_weight=0"])))
        g = torch.Generator().manual_seed(1)
        batch = {"motion": torch.randn(2, 12, 132, generator=g), "sparse": torch.randn(2, 12, 54, generator=g),
                 "noise_seed": torch.tensor([3, 4])}
        losses[kind] = module._diffusion_losses(batch)["han_sp/final"]
    # a randomly initialised network is far off (|e| per joint > 1): the square is the larger
    assert losses[DiffusionLoss.squared_l2] > 1.5 * losses[DiffusionLoss.per_joint_l2]


def _set_grads(module: MotionModule, scale: dict[str, float]) -> None:
    for name, net in module.networks.items():
        for p in net.parameters():
            p.grad = torch.full_like(p, scale[name])


def _norm(net: torch.nn.Module) -> float:
    return torch.linalg.vector_norm(torch.stack([p.grad.norm() for p in net.parameters()])).item()


def test_each_han_is_clipped_on_its_own():
    """A huge gradient in HAN-AP must not shrink HAN-SP's step (the old joint clip did)."""
    module = MotionModule(to_container(load_config([], TINY)))
    _set_grads(module, {"han_sp": 1e-4, "han_ap": 10.0})
    sp_before = _norm(module.networks["han_sp"])
    assert sp_before < 1.0 < _norm(module.networks["han_ap"])
    module.configure_gradient_clipping(None, 1.0, "norm")
    assert _norm(module.networks["han_sp"]) == pytest.approx(sp_before, rel=1e-6)  # untouched
    assert _norm(module.networks["han_ap"]) == pytest.approx(1.0, rel=1e-4)  # clipped to the bound


def test_agrol_recipe_has_no_gradient_clip():
    assert load_config([], ["experiment=agrol"]).train.optim.grad_clip == 0


def test_roughness_of_known_signals():
    """White noise: |Δ³| / |Δ¹| = sqrt(20 / 2) (Gaussian mean-absolute ratio); a sinusoid of
    period P: (2π / P)²; a quadratic: 0 (its third difference vanishes)."""
    from had_lightning.evaluation.roughness import roughness

    g = torch.Generator().manual_seed(0)
    assert roughness(torch.randn(20000, 4, generator=g)) == pytest.approx(10 ** 0.5, rel=0.02)
    frames = torch.arange(2000.0)
    assert roughness(torch.sin(frames * 2 * torch.pi / 100)[:, None]) == pytest.approx((2 * torch.pi / 100) ** 2, rel=0.01)
    assert roughness((frames[:50] ** 2)[:, None].double()) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("run", ["had_cmu", "had_default"])
def test_coarse_roughness_on_the_shipped_pairs(run, prepared_cache):
    """A shipped pair denoising pure noise (k = 999) on two CMU val takes. had_cmu (TFP's dense
    map over time, ``time_mlp``): both coarse outputs are rougher than the truth, SP's less so.
    had_default (``interp_mlp``, the default): SP's coarse output is smoother than the truth
    and AP's stays rough (measured 0.89 / 1.87 / 2.71): the paper's smooth/accurate split."""
    from had_lightning.data.dataset import MotionCache
    from had_lightning.evaluation.roughness import coarse_roughness
    from had_lightning.training.run import load_module

    module = load_module(Path(__file__).resolve().parents[1] / "pretrained" / run / "checkpoints" / "best.ckpt")
    rows = coarse_roughness(module, MotionCache(prepared_cache).split_features("val")[:2], steps=(999,))
    by = {r.network: r for r in rows}
    assert set(by) == {"han_sp", "han_ap"}
    sp, ap = by["han_sp"], by["han_ap"]
    assert sp.truth == ap.truth
    if run == "had_cmu":
        assert ap.coarse > sp.coarse > sp.truth
    else:
        assert sp.coarse < sp.truth < ap.coarse and ap.coarse > 2 * sp.coarse


def test_a_config_stored_before_a_default_changed_means_the_former_default():
    """had_cmu's checkpoint (the former had_default) predates han.tfp_upsample and per-network clipping: it must
    build the time_mlp TFP it was trained with (its weights would not fit otherwise) and
    record the joint clip it was trained with, while new configs take the new defaults."""
    from had_lightning.config import from_container
    from had_lightning.models import TFPUpsample
    from had_lightning.inference.checkpoints import read_checkpoint

    ckpt = Path(__file__).resolve().parents[1] / "pretrained" / "had_cmu" / "checkpoints" / "best.ckpt"
    stored = read_checkpoint(ckpt)["hyper_parameters"]["config"]
    assert "tfp_upsample" not in stored["han"] and "clip_per_network" not in stored["train"]["optim"]
    old = from_container(stored)
    assert old.han.tfp_upsample is TFPUpsample.time_mlp and old.train.optim.clip_per_network is False
    new = load_config()
    assert new.han.tfp_upsample is TFPUpsample.interp_mlp and new.train.optim.clip_per_network is True
    assert from_container(to_container(new)).han.tfp_upsample is TFPUpsample.interp_mlp  # stored with the key


def test_a_run_stored_before_the_wrists_term_resumes_and_branches_without_it():
    """A run made before train.position_loss existed trained the 6D loss alone: its stored
    config must read as the term off (a cooldown branched from it, or its resume, would
    otherwise train with today's default, the wrists' term), while new configs keep the term."""
    from had_lightning.config import from_container
    from had_lightning.inference.checkpoints import read_checkpoint

    ckpt = Path(__file__).resolve().parents[1] / "pretrained" / "avatarposer" / "checkpoints" / "best.ckpt"
    stored = read_checkpoint(ckpt)["hyper_parameters"]["config"]
    assert "position_loss" not in stored["train"]
    assert not from_container(stored).train.position_loss.enabled
    new = load_config()
    assert from_container(to_container(new)).train.position_loss.hand_weight == 10.0  # stored with the key
