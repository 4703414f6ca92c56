"""``han.dropout``, ``agrol.dropout`` and ``train.optim.weight_decay`` (issue 22 §3's
regularisers for new motion): each switch reaches the networks or the optimiser that train.

Checked on real crops of the bundled data: dropout 0 builds the blocks exactly as before
(no module, the same parameters and outputs), p > 0 drops in training and is the identity in
evaluation (a checkpoint loads either way), every block of HAN-SP, HAN-AP, AGRoL and
AGRoL-MLP gets it, it changes a training step's loss; weight decay changes the update by
exactly the decoupled decay AdamW applies.
"""

from __future__ import annotations

import pytest
import torch
from torch import nn

from had_lightning.config import load_config, to_container
from had_lightning.models.blocks import BasicBlock
from had_lightning.training.module import MotionModule

TINY = ["han.latent_dim=16", "han.ife_blocks=1", "han.hmr_dim=8", "data.window=12", "train.compile=false",
        "agrol.latent_dim=16", "agrol.num_blocks=2"]


def _module(cache, *overrides: str) -> MotionModule:
    cfg = load_config([], [*TINY, *overrides])
    torch.manual_seed(0)
    return MotionModule(to_container(cfg), cache.normalizer.mean, cache.normalizer.std, cache.offsets)


def test_a_block_drops_in_training_only_and_loads_the_same_weights():
    torch.manual_seed(0)
    plain, dropped = BasicBlock(8, 5, emb_dim=4), BasicBlock(8, 5, emb_dim=4, dropout=0.5)
    assert not any(isinstance(m, nn.Dropout) for m in plain.modules())
    assert plain.state_dict().keys() == dropped.state_dict().keys()
    dropped.load_state_dict(plain.state_dict())
    x, emb = torch.randn(3, 5, 8), torch.randn(3, 4)
    dropped.train()
    torch.manual_seed(1)
    first = dropped(x, emb)
    assert not torch.allclose(first, dropped(x, emb))  # another draw, another output
    assert not torch.allclose(first, plain(x, emb))
    dropped.eval()
    torch.testing.assert_close(dropped(x, emb), plain(x, emb))  # the identity in evaluation
    with pytest.raises(ValueError, match=r"\[0, 1\)"):
        BasicBlock(8, 5, dropout=1.0)


@pytest.mark.parametrize("method, networks, key", [
    ("had", ("han_sp", "han_ap"), "han.dropout"),
    ("agrol", ("agrol",), "agrol.dropout"),
    ("agrol_mlp", ("agrol_mlp",), "agrol.dropout"),
])
def test_every_block_of_the_method_gets_the_dropout_and_it_changes_the_loss(motion_cache, crop_batch, method, networks, key):
    off = _module(motion_cache, f"method={method}")
    on = _module(motion_cache, f"method={method}", f"{key}=0.3")
    for name in networks:
        blocks = [m for m in on.networks[name].modules() if isinstance(m, BasicBlock)]
        assert blocks and all(isinstance(b.drop, nn.Dropout) and b.drop.p == 0.3 for b in blocks)
        assert not any(isinstance(m, nn.Dropout) for m in off.networks[name].modules())
        torch.testing.assert_close(on.networks[name].state_dict(), off.networks[name].state_dict())
    on.train(), off.train()
    torch.manual_seed(2)
    loss_off = float(off.training_step(crop_batch, 0))
    torch.manual_seed(2)
    loss_on = float(on.training_step(crop_batch, 0))
    assert abs(loss_on - loss_off) > 1e-4 * abs(loss_off)


def _first_step(cache, batch, *overrides: str) -> tuple[dict, dict, dict, float]:
    """One optimiser step of AGRoL from the same weights and draws: (before, grads, after, lr)."""
    module = _module(cache, "method=agrol", *overrides)
    optimizer = module.configure_optimizers()
    optimizer = optimizer["optimizer"] if isinstance(optimizer, dict) else optimizer
    before = {n: p.detach().clone() for n, p in module.named_parameters()}
    torch.manual_seed(3)
    module.training_step(batch, 0).backward()
    grads = {n: p.grad.detach().clone() for n, p in module.named_parameters() if p.grad is not None}
    optimizer.step()
    after = {n: p.detach().clone() for n, p in module.named_parameters()}
    return before, grads, after, optimizer.param_groups[0]["lr"]


@pytest.mark.parametrize("optimizer", ["adam", "adamw"])
def test_weight_decay_reaches_the_optimiser_as_the_optimiser_applies_it(motion_cache, crop_batch, optimizer):
    """A first Adam step is p - lr * g / (|g| + eps): with decay lambda, Adam's L2 adds
    lambda * p to g, AdamW first shrinks p by lr * lambda (the paper's Adam; AGRoL's AdamW)."""
    decay, eps = 0.1, 1e-8
    before, grads, plain, lr = _first_step(motion_cache, crop_batch, f"train.optim.optimizer={optimizer}")
    _, grads_again, decayed, _ = _first_step(motion_cache, crop_batch, f"train.optim.optimizer={optimizer}",
                                             f"train.optim.weight_decay={decay}")
    moved = 0
    for name, g in grads.items():
        torch.testing.assert_close(grads_again[name], g)  # the same loss gradient: only the optimiser differs
        p0 = before[name]
        if optimizer == "adam":
            coupled = g + decay * p0
            expected = p0 - lr * coupled / (coupled.abs() + eps)
        else:
            expected = p0 * (1 - lr * decay) - lr * g / (g.abs() + eps)
        torch.testing.assert_close(decayed[name], expected, rtol=1e-4, atol=1e-7)
        moved += int(not torch.allclose(decayed[name], plain[name]))
    assert moved > 0  # the switch changed the update
