"""``experiment=paper_literal``: each of the paper's words it follows reaches what trains (issue 22 §5).

The experiment sets five switches where this project reads the paper otherwise. Each is
checked where it acts, so an experiment file whose key were ignored (or a switch the code
did not read) fails here: the HANs' HMR and TFP, the loss value of a real batch, the
gradient clip the trainer gets, and the training crops' takes.
"""

from __future__ import annotations

import pytest
import torch
from torch.utils.data import default_collate

from had_lightning.config import load_config, to_container
from had_lightning.data.dataset import CropDataset, MotionCache, ShortTakes
from had_lightning.models.han import TFPUpsample
from had_lightning.models.losses import diffusion_loss
from had_lightning.training.module import MotionModule

TINY = ["han.latent_dim=16", "han.ife_blocks=1", "han.hmr_dim=8", "data.window=12", "train.compile=false"]


@pytest.fixture(scope="module")
def cache(prepared_cache) -> MotionCache:
    return MotionCache(prepared_cache)


def _module(cache, *overrides: str) -> MotionModule:
    cfg = load_config([], [*TINY, *overrides])
    torch.manual_seed(0)
    return MotionModule(to_container(cfg), cache.normalizer.mean, cache.normalizer.std, cache.offsets)


def test_the_experiment_names_the_papers_reading_of_each_switch():
    cfg = load_config([], ["experiment=paper_literal"])
    assert cfg.train.loss.value == "squared_l2"
    assert cfg.han.hmr_residual is False and cfg.han.tfp_upsample is TFPUpsample.time_mlp
    assert cfg.train.optim.grad_clip == 0.0 and cfg.data.short_takes is ShortTakes.drop
    default = load_config([], [])
    assert (default.train.loss.value, default.han.hmr_residual, default.han.tfp_upsample, default.train.optim.grad_clip,
            default.data.short_takes) == ("per_joint_l2", True, TFPUpsample.interp_mlp, 1.0, ShortTakes.pad)
    assert cfg.han.latent_dim == default.han.latent_dim  # the same sizes: it trains beside the default


def test_both_hans_are_built_as_the_paper_reads(cache):
    module = _module(cache, "experiment=paper_literal")
    assert set(module.networks) == {"han_sp", "han_ap"}
    for net in module.networks.values():
        assert net.hmr.residual is False
        assert net.tfp.mode is TFPUpsample.time_mlp
        assert net.tfp.upsample[0][0].in_features == 12 // 2  # a map over time: ceil(N / 2) frames in


def test_the_loss_of_a_real_batch_is_eq_3_squared(cache):
    crops = CropDataset(cache.split_features("train"), 12, 4, seed=0)
    batch = default_collate([crops[i] for i in range(4)])
    losses = {}
    for name, overrides in {"default": [], "literal": ["train.loss=squared_l2"]}.items():
        module = _module(cache, *overrides)
        losses[name] = module._diffusion_losses(batch)["han_sp/final"].detach()
    # Same weights and draws: only the loss differs, and by the squared norm's definition.
    module = _module(cache, "train.loss=squared_l2")
    x0 = (batch["motion"] - module.mean) / module.std
    t, noise = module._step_and_noise(batch["noise_seed"], x0.shape)
    with torch.no_grad():
        out = module.networks["han_sp"](module.schedule.q_sample(x0, t, noise), t, batch["sparse"])
    err = (out.final - x0).unflatten(-1, (22, 6))
    assert torch.allclose(losses["literal"], err.pow(2).sum(-1).mean(), rtol=1e-5)
    assert torch.allclose(losses["default"], err.norm(dim=-1).mean(), rtol=1e-5)
    assert float(diffusion_loss("squared_l2", out.final, x0)) == pytest.approx(float(losses["literal"]), rel=1e-5)


def test_no_clip_reaches_the_trainer_and_short_takes_leave_training(cache, monkeypatch):
    cfg = load_config([], ["experiment=paper_literal"])
    assert (cfg.train.optim.grad_clip or None) is None  # run.py hands Lightning gradient_clip_val=None
    takes = cache.split_features("train")
    short = [t for t in takes if t.num_frames < 196]
    assert short, "the bundled data has takes under the window"
    padded = CropDataset(takes, 196, 8, seed=0)
    dropped = CropDataset(takes, 196, 8, seed=0, short_takes=cfg.data.short_takes)
    assert len(padded.sequences) == len(takes) and padded.num_short == len(short)
    assert len(dropped.sequences) == len(takes) - len(short) and dropped.num_short == 0
    assert all(s.num_frames >= 196 for s in dropped.sequences)
