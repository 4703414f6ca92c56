"""Tests for the mutations that survived the issue-24 reading of the suite, one each.

Each test here fails on its mutation (the table is in the issue's report):
- test takes added to ``MotionCache.takes``' training side;
- intermediate supervision weighted 0;
- the ONNX parity tolerance raised, or the ``export`` command's parity exit check removed;
- ``TrackerStream.last_pos`` not updated after frame 1;
- ``mpjve``'s ``fps`` ignored; the sampler's ``steps`` or DDIM's ``eta`` ignored.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from had_lightning.config import load_config, to_container
from had_lightning.geometry import MOTION_DIM, TRACKERS

REPO = Path(__file__).resolve().parents[1]
BUNDLED_SPLIT = REPO / "configs" / "data" / "splits" / "bundled.yaml"
TINY = ["data.window=48", "han.latent_dim=32", "han.ife_blocks=1", "han.hmr_dim=16", "han.tfp_scales=[2,4]",
        "train.compile=false"]


pytestmark = pytest.mark.usefixtures("one_thread")  # conftest.py


# ---- what the loader trains on ----------------------------------------------------------
def test_the_datamodule_trains_on_the_split_files_training_takes_only(prepared_cache):
    """The take ids the training crops are drawn from, against the split file read on its own."""
    from had_lightning.data.config import DataConfig
    from had_lightning.training.datamodule import MotionDataModule
    from had_lightning.data.splits import load_split

    dm = MotionDataModule(DataConfig(cache_dir=str(prepared_cache), split=str(BUNDLED_SPLIT), auto_prepare=False,
                                     window=48))
    dm.setup("fit")
    trained = {s.name for s in dm.train_set.sequences}
    spec = load_split(BUNDLED_SPLIT)
    converted = [e["take"] for e in json.loads((prepared_cache / "manifest.json").read_text())["takes"] if e.get("file")]
    held_out = {t for t in converted if spec.side(t) in ("val", "test")}
    assert held_out and trained and not trained & held_out, sorted(trained & held_out)
    assert trained == {t for t in converted if spec.side(t) == "train"}


# ---- intermediate supervision -----------------------------------------------------------
def _module_and_batch(prepared_cache, *overrides: str):
    from torch.utils.data import default_collate

    from had_lightning.data.dataset import CropDataset, MotionCache
    from had_lightning.training.module import MotionModule

    cache = MotionCache(prepared_cache)
    cfg = load_config([], [*TINY, f"data.cache_dir={prepared_cache}", *overrides])
    module = MotionModule(to_container(cfg), cache.normalizer.mean, cache.normalizer.std, cache.offsets).eval()
    crops = CropDataset(cache.split_features("train"), 48, 4, seed=0)
    return module, default_collate([crops[i] for i in range(4)])


def _grads(module, loss) -> dict[str, torch.Tensor]:
    module.zero_grad(set_to_none=True)
    loss.backward()
    return {n: p.grad.clone() for n, p in module.named_parameters() if ".head." in n and p.grad is not None}


@pytest.mark.filterwarnings("ignore:You are trying to")
def test_the_coarse_term_is_in_the_loss_and_reaches_the_coarse_heads_gradients(prepared_cache):
    from had_lightning.models.losses import per_joint_l2

    off = "train.position_loss.hand_weight=0"  # Eq. (16) alone: the wrists' term has tests of its own
    module, batch = _module_and_batch(prepared_cache, off)
    x0 = (batch["motion"] - module.mean) / module.std
    t, noise = module._step_and_noise(batch["noise_seed"], x0.shape)
    x_t = module.schedule.q_sample(x0, t, noise)
    outs = {name: net(x_t, t, batch["sparse"]) for name, net in module.networks.items()}
    final = sum(per_joint_l2(o.final, x0) for o in outs.values())
    coarse = sum(per_joint_l2(o.coarse, x0) for o in outs.values())  # Eq. (16): L = L_final + L_coarse
    total = module.training_step(batch, 0)
    assert float(total) == pytest.approx(float(final + coarse), rel=1e-6)
    assert float(coarse) > 0.05 * float(final)  # a term of its own size, not a rounding
    g_total = _grads(module, total)
    g_final = _grads(module, sum(per_joint_l2(net(x_t, t, batch["sparse"]).final, x0)
                                 for net in module.networks.values()))
    g_coarse = _grads(module, sum(per_joint_l2(net(x_t, t, batch["sparse"]).coarse, x0)
                                  for net in module.networks.values()))
    assert g_total and {n.split(".")[1] for n in g_total} == {"han_sp", "han_ap"}
    for name in g_total:
        assert torch.allclose(g_total[name], g_final[name] + g_coarse[name], rtol=1e-4, atol=1e-7), name
    assert sum(float(g.norm()) for g in g_coarse.values()) > 1e-3  # the coarse term moves the head
    # and "w/o IS" (Table 2) trains on L_final alone
    without, _ = _module_and_batch(prepared_cache, off, "train.intermediate_supervision=false")
    without.load_state_dict(module.state_dict())
    assert float(without.training_step(batch, 0)) == pytest.approx(float(final), rel=1e-6)


# ---- the export command's parity check ------------------------------------------------
@pytest.mark.parametrize(("diff", "code"), [(5e-5, 0), (2e-4, 2), (0.5, 2)])
def test_export_exits_2_when_onnxruntime_differs_by_more_than_1e_4(diff, code, tmp_path, capsys, monkeypatch):
    """The failure path of ``export``, with the tolerance written here (1e-4), not imported."""
    import had_lightning.apps.model as model_mod
    import had_lightning.inference.onnx_export as onnx_export
    from had_lightning.cli import main as cli_main

    out = tmp_path / "onnx"
    monkeypatch.setattr(model_mod, "load_trained", lambda *a, **k: object())
    monkeypatch.setattr(onnx_export, "export", lambda module, folder, method=None, check=True: onnx_export.ExportReport(
        folder=Path(folder), files=[Path(folder) / "han_sp_denoiser.onnx"],
        max_abs_diff={"han_sp_denoiser.onnx": diff} if check else {}))
    assert cli_main(["export", "--run", str(REPO / "pretrained" / "had_cmu"), "--out", str(out)]) == code
    err = capsys.readouterr().err.strip().splitlines()
    if code:
        assert err == [f"error: onnxruntime differs from PyTorch by {diff:.2e} > 0.0001"]
    else:
        assert not [line for line in err if line.startswith("error:")]
    assert onnx_export.TOLERANCE == 1e-4  # the documented parity (module doc: "to 1e-4")


# ---- the tracker stream -------------------------------------------------------------------
def test_tracker_stream_rows_against_velocities_from_the_raw_samples(prepared_cache):
    """Frame by frame through TrackerStream, a real take's trackers with the left hand lost for
    10 frames; every row against positions, velocities and rotation velocities computed here
    with numpy from the raw samples (held while lost, zero velocity on the frame it returns)."""
    from had_lightning.apps.online import TrackerStream
    from had_lightning.data.features import SPARSE_POSITION as POSITION
    from had_lightning.data.features import SPARSE_ROTATION_VELOCITY as ROTATION_VELOCITY
    from had_lightning.data.features import SPARSE_VELOCITY as VELOCITY
    from had_lightning.data.dataset import MotionCache
    from had_lightning.geometry import rot6d_to_matrix

    cache = MotionCache(prepared_cache)
    seq = cache.split_features("test")[0]
    frames = 90
    pos = seq.positions[:frames, list(TRACKERS)].double()  # (T, 3, 3) head, left hand, right hand
    rot = rot6d_to_matrix(seq.sparse[:frames, :18].double().reshape(frames, 3, 6))  # (T, 3, 3, 3)
    valid = torch.ones(frames, 3, dtype=torch.bool)
    valid[40:50, 1] = False
    stream = TrackerStream(cache.offsets)
    rows = torch.stack([stream.push(p, r, v)[0] for p, r, v in zip(pos, rot, valid)]).numpy()  # (T, 54)

    p, r, ok = pos.numpy(), rot.numpy(), valid.numpy()
    held_p, held_r = p.copy(), r.copy()
    for t in range(1, frames):
        held_p[t][~ok[t]], held_r[t][~ok[t]] = held_p[t - 1][~ok[t]], held_r[t - 1][~ok[t]]
    for t in range(frames):
        np.testing.assert_allclose(rows[t, POSITION], held_p[t].reshape(-1), atol=1e-6, err_msg=f"frame {t}")
        for k in range(3):
            moving = t > 0 and ok[t, k] and ok[t - 1, k]
            want_v = held_p[t, k] - held_p[t - 1, k] if moving else np.zeros(3)
            np.testing.assert_allclose(rows[t, VELOCITY][3 * k:3 * k + 3], want_v, atol=1e-6,
                                       err_msg=f"frame {t} tracker {k}")
            turn = held_r[t - 1, k].T @ held_r[t, k] if moving else np.eye(3)
            want_r = np.concatenate([turn[:, 0], turn[:, 1]])
            np.testing.assert_allclose(rows[t, ROTATION_VELOCITY][6 * k:6 * k + 6], want_r, atol=1e-5,
                                       err_msg=f"frame {t} tracker {k}")
    assert np.abs(rows[2:, VELOCITY]).max() > 1e-3  # the take moves: zero velocities would prove nothing


# ---- MPJVE at another frame rate --------------------------------------------------------
def test_mpjve_uses_its_frame_rate(prepared_cache):
    """A real take against itself drifting 1 mm per frame: the velocity error is 1 mm x fps."""
    from had_lightning.data.dataset import MotionCache
    from had_lightning.geometry import matrix_to_rot6d
    from had_lightning.metrics.functional import mpjve, protocol_metric_tensors

    gt = MotionCache(prepared_cache).split_features("test")[0].positions[:60].double()  # (T, 22, 3) m
    drift = torch.arange(60, dtype=torch.float64)[:, None, None] * torch.tensor([0.001, 0.0, 0.0], dtype=torch.float64)
    pred = gt + drift
    for fps in (30.0, 60.0, 120.0):
        assert float(mpjve(pred, gt, fps=fps)) == pytest.approx(0.1 * fps, rel=1e-9)  # cm/s
    rot = matrix_to_rot6d(torch.eye(3, dtype=torch.float64).expand(60, 22, 3, 3))
    assert float(protocol_metric_tensors(pred, gt, rot, rot, fps=30.0)["mpjve"]) == pytest.approx(3.0, rel=1e-9)


# ---- the sampler's steps and DDIM's eta --------------------------------------------------
def _reference_ddim(denoiser, cond, abar: list[float], eta: float, gen: torch.Generator) -> torch.Tensor:
    """DDIM (Song et al. 2021, Eq. 12) written out here: ᾱ of the kept steps, newest last."""
    x = torch.randn((*cond.shape[:-1], MOTION_DIM), generator=gen).double()  # drawn in float32, as the sampler
    for k in reversed(range(len(abar))):
        a, a_prev = abar[k], (abar[k - 1] if k else 1.0)
        x0 = denoiser(x)
        eps = (x - math.sqrt(a) * x0) / math.sqrt(1 - a)
        sigma = eta * math.sqrt((1 - a_prev) / (1 - a)) * math.sqrt(1 - a / a_prev)
        x = math.sqrt(a_prev) * x0 + math.sqrt(1 - a_prev - sigma**2) * eps
        if k and sigma:
            x = x + sigma * torch.randn(x.shape, generator=gen).double()
    return x


@pytest.mark.parametrize(("steps", "eta"), [(3, 0.0), (3, 0.7), (5, 1.0)])
def test_composite_ddim_runs_its_steps_and_eta(steps, eta):
    from had_lightning.diffusion import NoiseSchedule, PhasePlan, SamplerConfig, SamplerKind, composite_sample
    from had_lightning.diffusion.schedule import cosine_betas

    schedule = NoiseSchedule(cosine_betas(1000))
    seen: list[int] = []

    def denoiser(x_t, t, cond):
        seen.append(int(t[0]))
        return 0.8 * x_t + 0.1 * cond[..., :1]

    cond = torch.linspace(-1, 1, 2 * 4 * 54, dtype=torch.float64).reshape(2, 4, 54)
    config = SamplerConfig(steps=steps, phases=PhasePlan.single, kind=SamplerKind.ddim, eta=eta)
    got = composite_sample({"m": denoiser}, cond, schedule, config, torch.Generator().manual_seed(7),
                           motion_dim=MOTION_DIM)
    kept = [k * 1000 // steps for k in range(steps)]  # t_k = floor(k T / R)
    assert seen == kept[::-1]  # R calls, at the respaced training steps, from the noisiest
    abar = [float(schedule.alphas_cumprod[t]) for t in kept]
    want = _reference_ddim(lambda x: 0.8 * x + 0.1 * cond[..., :1], cond, abar, eta, torch.Generator().manual_seed(7))
    torch.testing.assert_close(got, want, rtol=1e-10, atol=1e-10)


def test_the_modules_predictor_samples_with_the_configs_steps():
    """``sampler.steps`` reaches the networks: R calls for one HAN, 2 Rp + Ra for HAD."""
    from had_lightning.training.module import MotionModule

    for steps, method, calls in ((3, "han_sp", 3), (4, "had", 2 * 1 + 3), (6, "han_ap", 6)):
        module = MotionModule(to_container(load_config([], [*TINY, f"sampler.steps={steps}"]))).eval()
        count = [0]
        for net in module.networks.values():
            net.register_forward_hook(lambda *a: count.__setitem__(0, count[0] + 1))
        module.predictor(method)(torch.zeros(1, 48, 54))
        assert count[0] == calls, (steps, method, count[0])
