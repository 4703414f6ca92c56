"""``bench --quick`` end to end (tiny networks), and the bench's measuring tools. No timing
assertions: only the schema, signs, and that the ratios are the ratios of the numbers."""

from __future__ import annotations

import json

import pytest
import torch
from torch import nn

from had_lightning.bench.tools.flops import count_flops
from had_lightning.bench.tools.subjects import MODELS
from had_lightning.bench.tools.timing import Timing, interleaved
from had_lightning.cli import main as cli_main


@pytest.fixture(scope="module")
def quick(tmp_path_factory) -> tuple[dict, str]:
    out = tmp_path_factory.mktemp("bench") / "bench.json"
    threads = torch.get_num_threads()
    import contextlib
    import io

    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        assert cli_main(["bench", "--quick", "--out", str(out)]) == 0
    assert torch.get_num_threads() == threads  # the bench restores it
    return json.loads(out.read_text()), printed.getvalue()


def test_bench_json_has_every_model_with_consistent_numbers(quick):
    result, _ = quick
    size = result["size"]
    entry = result[size]
    peak = result["peak_gflops"]
    assert peak > 0 and result["peak_gflops_by_dtype"]["fp32"] > 0 and result["peak_gflops_by_dtype"]["bf16"] > 0
    for name in MODELS:
        cost = entry[name]
        for key in ("ms_per_pose", "gflops", "gflop_per_pose", "fp32_ms_per_pose", "fp32_gflops", "peak_fraction",
                    "fp32_peak_fraction"):
            assert cost[key] > 0, (name, key, cost[key])
        assert cost["params"] > 0 and cost["network_calls"] >= 1
        # achieved rate = counted FLOPs / measured time
        assert cost["gflops"] == pytest.approx(cost["gflop_per_pose"] / (cost["ms_per_pose"] / 1e3), rel=1e-6)
        assert cost["peak_fraction"] == pytest.approx(cost["gflops"] / peak, rel=1e-6)
        assert cost["fp32_peak_fraction"] == pytest.approx(cost["fp32_gflops"] / result["peak_gflops_by_dtype"]["fp32"],
                                                           rel=1e-6)
    assert entry["had"]["network_calls"] == 10 and entry["agrol"]["network_calls"] == 5
    assert entry["han_sp"]["network_calls"] == 8
    assert result["had_vs_agrol"] == pytest.approx(entry["had"]["ms_per_pose"] / entry["agrol"]["ms_per_pose"], rel=1e-6)
    assert result["had_peak_fraction"] == pytest.approx(entry["had"]["gflops"] / peak, rel=1e-6)
    # HAD runs both HANs: twice the parameters of HAN-SP alone, and more FLOPs per pose
    assert entry["had"]["params"] == 2 * entry["han_sp"]["params"]
    assert entry["had"]["gflop_per_pose"] > entry["han_sp"]["gflop_per_pose"] > 0
    # the kernel swaps: each speed-up is the ratio of its own two timings
    kernels = result["kernels"]
    for tag in ("fp32", "bf16"):
        up = kernels[f"tfp_up_{tag}"]
        assert up["speedup"] == pytest.approx(up["interpolate_first_ms"] / up["linear_first_ms"], rel=1e-9)
        assert up["train_speedup"] == pytest.approx(up["train_interpolate_first_ms"] / up["train_linear_first_ms"],
                                                    rel=1e-9)
    han = kernels["han_tfp_up"]
    assert han["train_speedup"] == pytest.approx(han["train_before_ms"] / han["train_after_ms"], rel=1e-9)


def test_bench_json_online_training_and_table(quick):
    result, printed = quick
    online = result["online"]
    assert online["threads"] == 1
    for name in MODELS:
        for precision in ("fp32", "bf16"):
            p50, p99 = online[name][precision]["p50_ms"], online[name][precision]["p99_ms"]
            assert 0 < p50 <= p99
    t = result["training"]
    assert t["lightning_step_ms"] > 0 and t["bare_step_ms"] > 0
    assert t["overhead_ratio"] == pytest.approx(t["lightning_step_ms"] / t["bare_step_ms"], rel=1e-6)
    assert 0 <= t["data_wait_share"] <= 1
    for v in result["pmr_pair"].values():
        assert all(ms > 0 for ms in v.values())
    assert "skipped" in result["bf16_metrics"]
    assert "had_vs_agrol" in printed and "| HAD (R=8, 25 % PMR) |" in printed
    for name, c in result["training_throughput"].items():
        assert c["ratio"] == pytest.approx(c["compiled_steps_per_s"] / c["eager_steps_per_s"], rel=1e-6)
        # compiling must not change what is learnt: the same loss after the same steps, to rounding
        assert c["loss_rel_diff"] < 1e-2, (name, c)
        assert c["loss_eager"] > 0 and c["compile_s"] > 0
    assert "Training steps/s" in printed
    points = result["operating_points"]
    agrol = next(r for r in points if r["method"] == "agrol")
    assert agrol["vs_agrol"] == 1.0 and agrol["network_calls"] == 5
    for row in points:
        assert row["vs_agrol"] == pytest.approx(row["ms_per_pose"] / agrol["ms_per_pose"], rel=1e-6)
    had2 = next(r for r in points if r["method"] == "had" and r["steps"] == 2)
    assert had2["network_calls"] == 2 * 1 + 1  # R = 2 at 25 % PMR: Rp = 1 (2 calls), Ra = 1
    assert result["had_vs_agrol_at"]["2"] == had2["vs_agrol"]
    amr2 = next(r for r in points if r["method"] == "amr_only")
    assert amr2["steps"] == 2 and amr2["network_calls"] == 2  # no PMR: one call a step
    frontier = result["online_frontier"]
    assert {r["backend"] for r in frontier} == {"eager", "onnxruntime"}
    for row in frontier:
        assert 0 < row["p50_ms"] <= row["p99_ms"]
        assert row["gflops"] == pytest.approx(row["gflop_per_frame"] / (row["p50_ms"] / 1e3), rel=1e-6)
        assert row["network_calls"] == 2 * row["pmr_steps"] + (row["steps"] - row["pmr_steps"])  # 2 Rp + Ra
    assert "Online, one new frame, 1 thread, by run" in printed


def test_bench_draws_its_roofline_beside_an_explicit_out(quick, tmp_path):
    from had_lightning.bench.sampling.roofline import roofline_points, write_roofline

    result, _ = quick
    points = roofline_points(result)
    labels = {p["label"] for p in points}
    assert "had one network call" in labels and any(label.startswith("online") for label in labels)
    had = next(p for p in points if p["label"] == "had offline bf16")
    call = next(p for p in points if p["label"] == "had one network call")
    assert call["gflop_per_call"] == pytest.approx(had["gflop_per_call"] / result[result["size"]]["had"]["network_calls"])
    path = write_roofline(result, tmp_path / "roof.png")
    assert path.stat().st_size > 10_000


def test_quick_bench_never_writes_the_shipped_bench_json(tmp_path, monkeypatch):
    """--quick without --out prints and writes nothing (it used to replace bench.json)."""
    monkeypatch.chdir(tmp_path)
    import had_lightning.bench.suite as suite

    monkeypatch.setattr(suite, "run_bench", lambda options, command: {"seconds": 0.0, "_options": options})
    monkeypatch.setattr("had_lightning.bench.report.render", lambda result: "table")
    assert cli_main(["bench", "--quick"]) == 0
    assert not (tmp_path / "bench.json").exists()
    assert cli_main(["bench", "--quick", "--threads", "-2"]) == 2


def test_interleaved_rotates_the_order_and_times_every_round():
    order = []
    candidates = {name: (lambda name=name: order.append(name)) for name in "abc"}
    timings = interleaved(candidates, rounds=3, warmup=1)
    assert order[:3] == list("abc")  # warm-up
    assert order[3:] == list("abc") + list("bca") + list("cab")
    assert all(len(t.samples) == 3 and t.median >= 0 for t in timings.values())


def test_timing_percentiles():
    t = Timing([4.0, 1.0, 3.0, 2.0, 5.0])
    assert t.median == 3.0 and t.percentile(0) == 1.0 and t.percentile(100) == 5.0
    assert t.percentile(50) == 3.0 and t.percentile(25) == 2.0


def test_count_flops_counts_a_linear_and_attention():
    linear = nn.Linear(8, 4)
    assert count_flops(lambda: linear(torch.randn(3, 8))) == 2 * 3 * 8 * 4
    layer = nn.TransformerEncoderLayer(16, 2, 32, batch_first=True).eval()
    with torch.inference_mode():
        flops = count_flops(lambda: layer(torch.randn(2, 5, 16)))
    projections = 2 * 2 * 5 * (4 * 16 * 16 + 2 * 16 * 32)  # q, k, v, out and the FFN
    assert flops >= projections  # the fused fast path would count 0
    assert torch.backends.mha.get_fastpath_enabled()  # restored


def test_operating_points_time_both_methods_in_each_backend():
    # Every backend gets its own AGRoL row and its HAD rows are ratios to that one; the
    # ONNX Runtime path samples the same poses as eager fp32 (same noise per window).
    from had_lightning.bench.sampling.operating_points import operating_points
    from had_lightning.inference import batch_predictor
    from had_lightning.bench.tools.subjects import build_modules, random_sparse, size_config

    cfg = size_config("tiny")
    rows = operating_points(cfg, (2,), batch=2, rounds=1, fast="bf16", had_checkpoint=None, agrol_checkpoint=None,
                            cache=None, backends=("eager_fp32", "onnxruntime"), extra=(("amr_only", 2),))
    assert [(r["backend"], r["method"]) for r in rows] == [
        ("eager_fp32", "had"), ("eager_fp32", "amr_only"), ("eager_fp32", "agrol"),
        ("onnxruntime", "had"), ("onnxruntime", "amr_only"), ("onnxruntime", "agrol")]
    for had, amr, agrol in (rows[0:3], rows[3:6]):
        assert agrol["vs_agrol"] == 1.0 and had["network_calls"] == 3 and amr["network_calls"] == 2
        for row in (had, amr):
            assert row["vs_agrol"] == pytest.approx(row["ms_per_pose"] / agrol["ms_per_pose"], rel=1e-9)
    with pytest.raises(ValueError, match="unknown backend 'tensorrt'"):
        operating_points(cfg, (2,), 1, 1, "bf16", None, None, None, backends=("tensorrt",))
    had = build_modules(cfg)["had"]
    sparse = random_sparse(3, cfg.data.window)
    eager = batch_predictor(had, "had", 2, "eager")(sparse)
    ort = batch_predictor(had, "had", 2, "onnxruntime")(sparse)
    assert eager.shape == (3, cfg.data.window, 132)
    assert torch.allclose(ort, eager, atol=1e-4), (ort - eager).abs().max()


def test_operating_points_time_a_checkpoint_at_its_own_size(tmp_path_factory, prepared_cache, monkeypatch):
    # A trained run of another size and window than the bench's (here the apps' tiny run,
    # latent 32 and N = 48, against a bench at latent 16 and N = 32) is timed as itself and
    # scored on its own val takes; AGRoL, given no checkpoint, at the bench's size.
    from dataclasses import replace

    import had_lightning.bench.sampling.operating_points as operating
    from had_lightning.bench.tools.subjects import size_config

    from apps_support import WINDOW, tiny_run

    run = tiny_run(tmp_path_factory, prepared_cache)
    tiny = size_config("tiny")
    cfg = replace(tiny, data=replace(tiny.data, window=32), han=replace(tiny.han, latent_dim=16),
                  agrol=replace(tiny.agrol, latent_dim=16))
    seen: dict[str, set] = {}
    timed = operating.batch_predictor

    def recording(module, method, steps, kind, precision):
        predict = timed(module, method, steps, kind, precision)
        latent = (module.cfg.agrol if method == "agrol" else module.cfg.han).latent_dim

        def call(sparse):
            seen.setdefault(method, set()).add((latent, tuple(sparse.shape)))
            return predict(sparse)
        return call

    monkeypatch.setattr(operating, "batch_predictor", recording)
    rows = operating.operating_points(cfg, (2,), batch=2, rounds=1, fast="bf16",
                                      had_checkpoint=run / "checkpoints" / "best.ckpt", agrol_checkpoint=None,
                                      cache=prepared_cache, max_sequences=1, backends=("eager_fp32",))
    assert seen == {"had": {(32, (2, WINDOW, 54))}, "agrol": {(16, (2, 32, 54))}}
    had, agrol = rows
    assert had["val_mpjpe"] > 0 and agrol["val_mpjpe"] is None
