"""``train.position_loss`` (configs/remedy/positions.yaml): an FK position term beside the 6D
loss, placed as evaluation places the body (issue 22 §4).

Checked where it acts, on real crops of the bundled data: the term of the ground truth is
zero, the term of a wrong pose is exactly the protocol's head-aligned MPJPE / Hand PE of
that pose (in metres, times the weight), the terms join every network's loss of HAD, AGRoL
and AGRoL-MLP, and they change the update. A loss that ignored the switch, posed the body
from the wrong skeleton, skipped the head alignment or averaged the wrong joints fails here.
"""

from __future__ import annotations

import pytest
import torch

from had_lightning.config import load_config, to_container
from had_lightning.evaluation.loop import head_aligned_positions
from had_lightning.geometry import Joint, matrix_to_rot6d, rot6d_to_matrix
from had_lightning.metrics import functional as F
from had_lightning.training.module import MotionModule

TINY = ["han.latent_dim=16", "han.ife_blocks=1", "han.hmr_dim=8", "data.window=12", "train.compile=false",
        "agrol.latent_dim=16", "agrol.num_blocks=1"]
ON = ["configs/remedy/positions.yaml"]
OFF = "train.position_loss.hand_weight=0"  # the default has the wrists' term


def _module(cache, *overrides: str, files: list[str] = ()) -> MotionModule:
    cfg = load_config(files, [*TINY, *overrides])
    torch.manual_seed(0)
    return MotionModule(to_container(cfg), cache.normalizer.mean, cache.normalizer.std, cache.offsets)


def _bent_elbows(motion: torch.Tensor) -> torch.Tensor:
    """(B, N, 132) real 6D with both elbows turned 40 degrees more about their z axis (the
    forearms lie along x in the rest pose: a turn about x would not move the wrists)."""
    rot = rot6d_to_matrix(motion.unflatten(-1, (22, 6)).double())
    angle = torch.tensor(0.7, dtype=torch.float64)
    c, s = torch.cos(angle), torch.sin(angle)
    turn = torch.tensor([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=torch.float64)
    for joint in (Joint.l_elbow, Joint.r_elbow):
        rot[..., joint, :, :] = rot[..., joint, :, :] @ turn
    return matrix_to_rot6d(rot).flatten(-2).float()


def test_the_default_is_the_wrists_term_and_the_papers_reading_has_none():
    def terms(*overrides: str) -> tuple[float, float]:
        p = load_config([], list(overrides)).train.position_loss
        return p.weight, p.hand_weight

    assert terms() == (0.0, 10.0)  # the shipped recipe: the wrists alone
    assert load_config(["configs/remedy/hands.yaml"], []).train.position_loss == load_config([], []).train.position_loss
    assert terms("experiment=paper_literal") == (0.0, 0.0)  # Eq. (16): the rotations alone
    assert terms("experiment=agrol_mlp") == (0.0, 0.0)  # measured to cost it 5 cm (RESULTS.md)
    assert terms("experiment=agrol") == (0.0, 10.0)
    assert not load_config([], ["train.position_loss.hand_weight=0"]).train.position_loss.enabled
    cfg = load_config(["configs/remedy/positions.yaml"], [])
    assert (cfg.train.position_loss.weight, cfg.train.position_loss.hand_weight) == (10.0, 10.0)


def test_the_terms_are_the_protocols_head_aligned_errors_of_the_pose(motion_cache, crop_batch):
    module = _module(motion_cache, files=ON)
    truth = module._position_terms("net", crop_batch["motion"], crop_batch)
    assert float(truth["net/position"]) < 1e-4 and float(truth["net/hand"]) < 1e-4  # the crop's own pose
    bent = _bent_elbows(crop_batch["motion"])
    terms = module._position_terms("net", bent, crop_batch)
    # What evaluation computes for that pose: FK through the canonical skeleton, head on the tracked head.
    pred = head_aligned_positions(bent.unflatten(-1, (22, 6)).double(), motion_cache.offsets,
                                  crop_batch["positions"][..., Joint.head, :].double())
    gt = crop_batch["positions"].double()
    hand_cm = float(F.hand_pe(pred, gt).mean())
    assert hand_cm > 10  # 40 degrees at both elbows moves the wrists by a forearm's chord
    assert float(terms["net/hand"]) == pytest.approx(10.0 * hand_cm / 100, rel=1e-4)
    assert float(terms["net/position"]) == pytest.approx(10.0 * float(F.mpjpe(pred, gt).mean()) / 100, rel=1e-4)
    # Only the arms below the elbow moved: the mean over 22 joints is 4 of them (wrists, hands) in 22.
    assert float(terms["net/position"]) < float(terms["net/hand"])


@pytest.mark.parametrize("method, names", [("had", ("han_sp", "han_ap")), ("agrol", ("agrol",)),
                                           ("agrol_mlp", ("agrol_mlp",))])
def test_every_network_of_the_method_gets_both_terms(motion_cache, crop_batch, method, names):
    off = _module(motion_cache, f"method={method}", OFF)
    on = _module(motion_cache, f"method={method}", files=ON)
    losses_off = off._diffusion_losses(crop_batch) if off.is_diffusion else off._regression_losses(crop_batch)
    losses_on = on._diffusion_losses(crop_batch) if on.is_diffusion else on._regression_losses(crop_batch)
    assert not any(k.endswith(("/position", "/hand")) for k in losses_off)
    added = {k for k in losses_on if k not in losses_off}
    assert added == {f"{n}/{t}" for n in names for t in ("position", "hand")}
    for key in losses_off:  # the same weights and draws: the 6D terms are untouched
        assert torch.allclose(losses_on[key], losses_off[key])
    assert all(float(losses_on[k].detach()) > 0 for k in added)


def test_the_terms_change_the_update(motion_cache, crop_batch):
    grads = {}
    for name, (files, overrides) in {"off": ([], [OFF]), "on": (ON, [])}.items():
        module = _module(motion_cache, *overrides, files=files)
        total = torch.stack(list(module._diffusion_losses(crop_batch).values())).sum()
        total.backward()
        grads[name] = torch.cat([p.grad.flatten() for p in module.networks["han_ap"].parameters() if p.grad is not None])
    assert not torch.allclose(grads["on"], grads["off"])
    assert float((grads["on"] - grads["off"]).norm()) > 1e-3 * float(grads["off"].norm())


def test_compiled_terms_equal_the_eager_ones(motion_cache, crop_batch):
    """With ``train.compile`` (the default) the FK runs compiled beside the networks: same values."""
    bent = _bent_elbows(crop_batch["motion"])
    eager = _module(motion_cache, files=ON)._position_terms("net", bent, crop_batch)
    compiled = _module(motion_cache, "train.compile=true", files=ON)._position_terms("net", bent, crop_batch)
    for key in eager:
        assert float(compiled[key]) == pytest.approx(float(eager[key]), rel=1e-5)
