"""bench.json's dict as the markdown the README quotes."""

from __future__ import annotations

from .sampling.time_by_op import MATMUL_OPS
from .tools.subjects import MODELS

NAMES = {"had": "HAD (R=8, 25 % PMR)", "han_sp": "HAN-SP alone (R=8)", "agrol": "AGRoL (5 steps)",
         "agrol_mlp": "AGRoL-MLP", "avatarposer": "AvatarPoser"}


def _f(value, digits: int = 3) -> str:
    if value is None:
        return "–"
    if isinstance(value, str):
        return value
    return f"{value:.{digits}f}" if abs(value) < 1000 else f"{value:,.0f}"


def render(result: dict) -> str:
    fast = result["precision"]
    m = result["machine"]
    peaks = result["peak_gflops_by_dtype"]
    sizes = [s for s in ("default", "paper", "tiny") if s in result]
    lines = [
        f"`{result['command']}` on {m['cpu']}, {m['threads']} threads (load average at start "
        f"{_f(m['load_average_at_start'][0], 2) if m.get('load_average_at_start') else '–'}), torch {m['torch']}.",
        f"Matmul peak ({result.get('peak_size', 2048)}³ in this run): fp32 {_f(peaks['fp32'], 0)} GFLOP/s, bf16 {_f(peaks['bf16'], 0)} GFLOP/s.",
        "",
        f"| method | size | params | net calls / window | GFLOP / pose | ms / pose fp32 | ms / pose {fast} "
        f"| GFLOP/s ({fast}) | of {fast} peak | of fp32 peak (fp32) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for size in sizes:
        entry = result[size]
        for name in MODELS:
            c = entry[name]
            lines.append(
                f"| {NAMES[name]} | {size} | {c['params'] / 1e6:.2f} M | {c['network_calls']} | {_f(c['gflop_per_pose'], 4)} "
                f"| {_f(c['fp32_ms_per_pose'], 4)} | {_f(c['ms_per_pose'], 4)} | {_f(c['gflops'], 0)} "
                f"| {100 * c['peak_fraction']:.0f} % | {100 * c['fp32_peak_fraction']:.0f} % |")
    lines.append("")
    for size in sizes:
        e = result[size]
        lines.append(
            f"- {size} size ({e['batch_windows']} windows a call): **had_vs_agrol = {e['had_vs_agrol']:.2f}** "
            f"({fast}; fp32 {e['had_vs_agrol_fp32']:.2f}), one HAN call = {e['han_call_vs_agrol_call']:.2f} AGRoL calls, "
            f"**had_peak_fraction = {e['had_peak_fraction']:.2f}** of the {fast} peak "
            f"(fp32: {e['had_peak_fraction_fp32']:.2f} of the fp32 peak).")
    if "time_by_op" in result:
        lines += ["", "Where the time goes (one profiled call, share of CPU time; matmul GFLOP/s = counted FLOPs over "
                  "the matmuls' own time):", "", "| method / precision | matmul share | matmul GFLOP/s | largest other ops |",
                  "|---|---:|---:|---|"]
        for key, v in result["time_by_op"].items():
            name, p = key.split("/")
            others = ", ".join(f"{op} {100 * share:.0f} %" for op, share in v["ops"].items()
                               if f"aten::{op}" not in MATMUL_OPS)
            lines.append(f"| {NAMES[name]} / {p} | {100 * v['matmul_share']:.0f} % | {_f(v['matmul_gflops'], 0)} | {others} |")
    if "han_sizes" in result:
        lines += ["", f"HAD with smaller HANs against AGRoL at the default size ({fast}, untrained: cost only):", "",
                  "| HAN latent / IFE blocks / HMR / TFP scales | params (pair) | GFLOP / pose | ms / pose | had_vs_agrol |",
                  "|---|---:|---:|---:|---:|"]
        for r in result["han_sizes"]:
            lines.append(f"| {r['latent_dim']} / {r['ife_blocks']} / {r['hmr_dim']} / {','.join(map(str, r['tfp_scales']))} "
                         f"| {r['params'] / 1e6:.2f} M | {_f(r['gflop_per_pose'], 4)} | {_f(r['ms_per_pose'], 4)} "
                         f"| {r['had_vs_agrol']:.2f} |")
    if "batch_scaling" in result:
        lines += ["", "ms per pose against windows per call "
                  f"({result['size']} size, {fast}):", "",
                  "| windows | " + " | ".join(result["batch_scaling"]) + " |",
                  "|---|" + "---:|" * len(result["batch_scaling"])]
        for name in ("had", "agrol"):
            lines.append(f"| {NAMES[name]} | " + " | ".join(_f(v[name], 4) for v in result["batch_scaling"].values()) + " |")
    if "pmr_pair" in result:
        lines += ["", "PMR's two HAN calls as one vmapped call, ms per pose of HAD:", "",
                  "| windows | precision | vmapped pair | two calls |", "|---:|---|---:|---:|"]
        for batch, v in result["pmr_pair"].items():
            for p in dict.fromkeys(k.split("/")[0] for k in v):
                lines.append(f"| {batch} | {p} | {_f(v[f'{p}/pair'], 4)} | {_f(v[f'{p}/two_calls'], 4)} |")
    if "online" in result:
        o = result["online"]
        precisions = [p for p in ("fp32", fast) if p in o["had"]]
        lines += ["", f"Online, one new frame (sliding {o['window']}-frame window), 1 thread, {o['frames']} frames, ms:", "",
                  "| method | " + " | ".join(f"{p} p50 | {p} p99" for p in precisions) + " |",
                  "|---|" + "---:|" * (2 * len(precisions))]
        for name in MODELS:
            lines.append(f"| {NAMES[name]} | " + " | ".join(
                f"{_f(o[name][p]['p50_ms'], 2)} | {_f(o[name][p]['p99_ms'], 2)}" for p in precisions) + " |")
    if "training" in result:
        t = result["training"]
        lines += ["", f"Training ({t['method']}, batch {t['batch']} x {t['frames']} frames, {t['precision']}): "
                  f"LightningModule step {_f(t['lightning_step_ms'], 0)} ms against a bare loop's "
                  f"{_f(t['bare_step_ms'], 0)} ms, **overhead ratio {t['overhead_ratio']:.2f}**; with a real DataLoader "
                  f"({t['data_source']}) **{100 * t['data_wait_share']:.1f} %** of the step is waiting for data "
                  f"({_f(t['data_wait_ms'], 1)} ms a batch)."]
    if "training_throughput" in result:
        lines += ["", "Training steps/s, eager (today's path) against `train.compile=true`, same weights and "
                  "batch, steps interleaved (ratio = compiled / eager):", "",
                  "| method | eager steps/s | compiled steps/s | ratio | compile s | loss rel. diff |",
                  "|---|---:|---:|---:|---:|---:|"]
        for name, c in result["training_throughput"].items():
            lines.append(f"| {name} | {_f(c['eager_steps_per_s'], 2)} | {_f(c['compiled_steps_per_s'], 2)} "
                         f"| **{c['ratio']:.2f}** | {_f(c['compile_s'], 0)} | {c['loss_rel_diff']:.1e} |")
    if "operating_points" in result:
        lines += ["", f"Offline operating points ({fast}; accuracy: the checkpoint on its val takes, "
                  "'-' without one):", "",
                  "| method | backend | R | network calls | ms / pose | vs AGRoL | val MPJPE | val jitter |",
                  "|---|---|---:|---:|---:|---:|---:|---:|"]
        for row in result["operating_points"]:
            acc = [_f(row['val_mpjpe'], 2) if row['val_mpjpe'] is not None else "-",
                   _f(row['val_jitter'], 2) if row['val_jitter'] is not None else "-"]
            lines.append(f"| {row['method']} | {row.get('backend', 'eager_' + fast)} | {row['steps']} | {row['network_calls']} | {_f(row['ms_per_pose'], 4)} "
                         f"| **{row['vs_agrol']:.2f}** | {acc[0]} | {acc[1]} |")
    if "online_frontier" in result:
        lines += ["", "Online, one new frame, 1 thread, by run (window N), steps R and backend:", "",
                  "| run | N | R | PMR steps | backend | calls | p50 ms | p99 ms | GFLOP / frame | GFLOP/s |",
                  "|---|---:|---:|---:|---|---:|---:|---:|---:|---:|"]
        for row in result["online_frontier"]:
            lines.append(f"| {row['run']} | {row['window']} | {row['steps']} | {row.get('pmr_steps', '-')} | {row['backend']} "
                         f"| {row['network_calls']} "
                         f"| {_f(row['p50_ms'], 2)} | {_f(row['p99_ms'], 2)} | {_f(row['gflop_per_frame'], 3)} "
                         f"| {_f(row['gflops'], 1)} |")
    if "compile" in result:
        lines += ["", f"torch.compile ({fast}, cold cache):", "",
                  "| method | compile s | eager ms / pose | compiled ms / pose | speed-up | pays off after (windows) |",
                  "|---|---:|---:|---:|---:|---:|"]
        for name, c in result["compile"].items():
            lines.append(f"| {NAMES[name]} | {_f(c['compile_s'], 1)} | {_f(c['eager_ms_per_pose'], 4)} "
                         f"| {_f(c['compiled_ms_per_pose'], 4)} | {_f(c['speedup'], 2)} | {_f(c['break_even_windows'], 0)} |")
    if "kernels" in result:
        k = result["kernels"]
        lines += ["", "Kernel swaps (one block's shapes): " + "; ".join(
            f"time mix {p}: Conv1d {_f(k[f'time_mix_{p}']['conv1d_ms'], 2)} ms -> baddbmm "
            f"{_f(k[f'time_mix_{p}']['baddbmm_ms'], 2)} ms; re-order {p}: feature index "
            f"{_f(k[f'reorder_{p}']['feature_index_ms'], 2)} ms -> joint index_select "
            f"{_f(k[f'reorder_{p}']['joint_index_select_ms'], 2)} ms" for p in ("fp32", "bf16")) + "."]
        if "tfp_up_bf16" in k:
            lines += ["", "TFP's Up, interpolate first -> first Linear first (one scale, s = 2): " + "; ".join(
                f"{p} {_f(k[f'tfp_up_{p}']['speedup'], 2)}x alone, {_f(k[f'tfp_up_{p}']['train_speedup'], 2)}x "
                "forward + backward" for p in ("fp32", "bf16")) + "."]
        if "han_tfp_up" in k:
            h = k["han_tfp_up"]
            lines += [f"A whole HAN with the new Up (bf16): one call {_f(h['call_speedup'], 2)}x, forward + backward "
                      f"{_f(h['train_speedup'], 2)}x as fast as with the old."]
    if "arm_ik" in result:
        a = result["arm_ik"]
        lines += ["", f"Arm IK (`geometry.solve_arms`, 1 thread): {_f(a['us_per_pose_batch196'], 1)} µs per pose over "
                  f"196 frames, {_f(a['ms_single_frame'], 2)} ms for a single frame."]
    acc = result.get("bf16_metrics", {})
    if "skipped" in acc:
        lines += ["", f"bf16 against fp32 metrics: skipped ({acc['skipped']})."]
    else:
        lines += ["", f"bf16 against fp32 on {acc['takes']} {acc['split']} takes, checkpoint epoch {acc['epoch']} "
                  "(same sampler noise; bf16 = autocast but for the last step, bf16_all = every step):", "",
                  "| method | MPJPE fp32 | Δ bf16 | Δ bf16_all | Jitter fp32 | Δ bf16 | Δ bf16_all | MPJRE fp32 | Δ bf16 |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
        for name in MODELS:
            if name in acc:
                r = acc[name]
                lines.append(f"| {NAMES[name]} | {r['fp32']['mpjpe']:.3f} | {r['delta']['mpjpe']:+.3f} "
                             f"| {r['delta_all']['mpjpe']:+.3f} | {r['fp32']['jitter']:.2f} | {r['delta']['jitter']:+.2f} "
                             f"| {r['delta_all']['jitter']:+.2f} | {r['fp32']['mpjre']:.3f} | {r['delta']['mpjre']:+.3f} |")
    lines += ["", f"Whole bench: {result['seconds']:.0f} s."]
    return "\n".join(lines)
