"""ONNX export: the unrolled sampler is the composite sampler, onnxruntime reproduces PyTorch to 1e-4,
and the JSON recipe run step by step over the denoiser files gives the same motion."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import torch

from apps_support import WINDOW, load_tiny, one_thread, tiny_overrides, tiny_run
from had_lightning.cli import main as cli_main
from had_lightning.diffusion import SamplerKind, composite_sample
from had_lightning.geometry import MOTION_DIM, SPARSE_DIM
from had_lightning.inference import sampler_denoisers, window_generators
from had_lightning.inference.onnx_export import TOLERANCE, export, unrolled_sampler

ort = pytest.importorskip("onnxruntime")


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, prepared_cache):
    return tiny_run(tmp_path_factory, prepared_cache)


@pytest.fixture(scope="module")
def module(run_dir):
    return load_tiny(run_dir)


@pytest.fixture(autouse=True)
def _one_thread():
    with one_thread():
        yield


def same_noise(generators: list[torch.Generator], draws: int) -> torch.Tensor:
    """(draws, B, N, 132): what composite_sample draws from each window's generator, in order
    (x_T, then one per noisy step), drawn from copies of the generators."""
    copies = [torch.Generator().set_state(g.get_state()) for g in generators]
    return torch.stack([torch.stack([torch.randn(WINDOW, MOTION_DIM, generator=g) for _ in range(draws)]) for g in copies], 1)


@pytest.mark.parametrize("method", ["had", "han_sp", "pmr_only", "amr_only"])
def test_unrolled_sampler_is_the_composite_sampler(module, method):
    cond = torch.randn(3, WINDOW, SPARSE_DIM)
    generators = window_generators(cond, module.cfg.eval.seed)
    sampler = unrolled_sampler(module, method)
    noise = same_noise(generators, len(sampler.steps))
    want = module.predictor(method)(cond)  # draws from the original generators
    with torch.no_grad():
        got = sampler(cond, noise)
    assert torch.allclose(got, want, atol=1e-5)


def test_unrolled_ddim_is_the_composite_ddim(module):
    denoisers, config = sampler_denoisers(module, "had")
    config = replace(config, kind=SamplerKind.ddim, eta=0.5)
    cond = torch.randn(2, WINDOW, SPARSE_DIM)
    generators = window_generators(cond, 7)
    noise = same_noise(generators, config.steps)
    with torch.no_grad():
        want = composite_sample(denoisers, cond, module.schedule, config, generators, motion_dim=MOTION_DIM,
                                upper_mask=module.upper_mask) * module.std + module.mean
        from had_lightning.inference.onnx_export import UnrolledSampler, X0Denoiser, sampler_steps

        nets = {"ap": X0Denoiser(module.networks["han_ap"]), "sp": X0Denoiser(module.networks["han_sp"])}
        got = UnrolledSampler(nets, sampler_steps(module.schedule, config), module.upper_mask, module.mean, module.std)(cond, noise)
    assert torch.allclose(got, want, atol=1e-5)


@pytest.fixture(scope="module")
def exported(module, tmp_path_factory):
    return export(module, tmp_path_factory.mktemp("onnx"))


def test_onnxruntime_reproduces_pytorch(exported, module):
    names = {p.name for p in exported.files}
    assert {"han_sp_denoiser.onnx", "han_ap_denoiser.onnx", "had_sampler_R8.onnx", "had_sampler.json", "fixed_noise.npy"} <= names
    assert set(exported.max_abs_diff) == {"han_sp_denoiser.onnx", "han_ap_denoiser.onnx", "had_sampler_R8.onnx"}
    assert max(exported.max_abs_diff.values()) < TOLERANCE
    # Batch is dynamic: one window through the unrolled sampler, against the module's own predictor.
    session = ort.InferenceSession(str(exported.folder / "had_sampler_R8.onnx"), providers=["CPUExecutionProvider"])
    cond = torch.randn(1, WINDOW, SPARSE_DIM)
    generators = window_generators(cond, module.cfg.eval.seed)
    noise = same_noise(generators, 8)
    got = session.run(None, {"cond": cond.numpy(), "noise": noise.numpy()})[0]
    want = module.predictor("had")(cond).numpy()
    assert np.abs(got - want).max() < TOLERANCE


def test_fixed_noise_file_is_the_online_noise(exported, module):
    from had_lightning.inference import NoiseMode, predictor

    noise = np.load(exported.folder / "fixed_noise.npy")
    assert noise.shape == (8, 1, WINDOW, MOTION_DIM)
    session = ort.InferenceSession(str(exported.folder / "had_sampler_R8.onnx"), providers=["CPUExecutionProvider"])
    cond = torch.randn(1, WINDOW, SPARSE_DIM)
    got = session.run(None, {"cond": cond.numpy(), "noise": noise})[0]
    want = predictor(module, "had", noise=NoiseMode.fixed)(cond).numpy()
    assert np.abs(got - want).max() < TOLERANCE


def test_the_json_recipe_step_by_step_gives_the_same_motion(exported, module):
    recipe = json.loads((exported.folder / "had_sampler.json").read_text())
    assert recipe["window"] == WINDOW and len(recipe["steps"]) == 8
    assert [s["kind"] for s in recipe["steps"]] == ["pmr", "pmr", "ap", "sp", "ap", "sp", "ap", "sp"]
    sessions = {k: ort.InferenceSession(str(exported.folder / f), providers=["CPUExecutionProvider"])
                for k, f in recipe["denoisers"].items()}
    upper = np.zeros(MOTION_DIM, dtype=bool)
    upper[recipe["pmr_upper_features"]] = True
    cond = np.random.default_rng(0).standard_normal((2, WINDOW, SPARSE_DIM)).astype(np.float32)
    noise = np.random.default_rng(1).standard_normal((8, 2, WINDOW, MOTION_DIM)).astype(np.float32)

    def denoise(kind: str, x, t):
        return sessions[kind].run(None, {"x_t": x, "t": np.full(x.shape[0], t, dtype=np.int64), "cond": cond})[0]

    x = noise[0]
    for s, step in enumerate(recipe["steps"]):
        if step["kind"] == "pmr":
            x0 = np.where(upper, denoise("ap", x, step["t"]), denoise("sp", x, step["t"]))
        else:
            x0 = denoise(step["kind"], x, step["t"])
        x = step["coef_x0"] * x0 + step["coef_xt"] * x
        if step["coef_noise"]:
            x = x + step["coef_noise"] * noise[s + 1]
    motion = x * np.asarray(recipe["std"]) + np.asarray(recipe["mean"])
    with torch.no_grad():
        want = unrolled_sampler(module, "had")(torch.from_numpy(cond), torch.from_numpy(noise)).numpy()
    assert np.abs(motion - want).max() < TOLERANCE


def test_agrol_denoiser_exports_too(tmp_path, prepared_cache):
    from had_lightning.config import load_config, to_container
    from had_lightning.training.module import MotionModule

    cfg = load_config([], tiny_overrides(prepared_cache, tmp_path, "method=agrol"))
    module = MotionModule(to_container(cfg)).eval()  # untrained weights are weights all the same
    report = export(module, tmp_path / "agrol")
    assert {p.name for p in report.files} >= {"agrol_denoiser.onnx", "agrol_sampler_R5.onnx", "agrol_sampler.json"}
    assert max(report.max_abs_diff.values()) < TOLERANCE
    steps = json.loads((tmp_path / "agrol" / "agrol_sampler.json").read_text())["steps"]
    assert [s["t"] for s in steps] == [800, 600, 400, 200, 0]  # AGRoL's 5 respaced test steps


def test_export_command_with_fewer_steps(run_dir, tmp_path, capsys):
    # R = 2 (the fewest network calls to export: the dynamo exporter takes seconds per call)
    assert cli_main(["export", "--run", str(run_dir), "--steps", "2", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "had_sampler_R2.onnx  (onnxruntime vs PyTorch: max abs diff" in out
    assert "[torch.onnx]" not in out  # the exporter's own progress lines stay quiet
    recipe = json.loads((tmp_path / "out" / "had_sampler.json").read_text())
    assert [s["kind"] for s in recipe["steps"]] == ["pmr", "ap"]  # Rp = floor(0.25 * 2 + 0.5) = 1 of 2


def test_export_files_are_the_dynamo_exporters(exported):
    """Written by torch.export + torchlib: opset 18 with LayerNorm as one LayerNormalization node
    (the TorchScript exporter wrote opset 15 here, LayerNorm spelt out in plain ops)."""
    import onnx

    for name in ("han_sp_denoiser.onnx", "had_sampler_R8.onnx"):
        model = onnx.load(exported.folder / name)
        assert {i.domain: i.version for i in model.opset_import}[""] == 18
        assert "LayerNormalization" in {n.op_type for n in model.graph.node}


def test_export_without_its_extra_stops_in_one_line(run_dir, tmp_path, capsys, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "onnxscript" else real(name, *a))
    assert cli_main(["export", "--run", str(run_dir), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.strip().splitlines() == ["error: export needs onnxscript: pip install 'had_lightning[export]'"]
    assert not (tmp_path / "out").exists()


def test_onnxruntime_backend_samples_what_pytorch_samples(module):
    """``stream --backend onnxruntime``: the same sampler loop with each HAN run by ONNX
    Runtime gives PyTorch's poses (fixed and per-window noise alike)."""
    from had_lightning.inference import Backend, NoiseMode, predictor, resolve

    assert resolve("auto") is Backend.onnxruntime  # the [export] extra is installed in the test env
    sparse = torch.randn(2, WINDOW, SPARSE_DIM, generator=torch.Generator().manual_seed(3))
    for noise in NoiseMode:
        eager = predictor(module, "had", noise=noise, backend="eager")(sparse)
        ort = predictor(module, "had", noise=noise, backend="onnxruntime")(sparse)
        assert (ort - eager).abs().max().item() < TOLERANCE, noise
    assert (predictor(module, "had", noise=NoiseMode.fixed)(sparse)
            - predictor(module, "had", noise=NoiseMode.per_window)(sparse)).abs().max() > 1e-3  # noise matters
