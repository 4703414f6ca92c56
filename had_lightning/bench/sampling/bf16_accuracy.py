"""What bf16 inference costs in the protocol's metrics, on a trained checkpoint's val takes.

The same checkpoint, the same takes and the same sampler noise (the per-window seeds of
``inference.predictor``), sampled in fp32, in bf16 (autocast but for the last step,
the fast path) and in bf16 at every step (``bf16_all``: what the fp32 last step buys).
"""

from __future__ import annotations

from pathlib import Path

import torch

from ...evaluation import evaluate
from ...inference import predictor

#: The metrics the bench reports the change of (units: cm, cm, 10² m/s³, deg, cm/s).
KEYS = ("mpjpe", "lower_pe", "jitter", "mpjre", "mpjve")


def precision_effect(checkpoint: str | Path, cache_dir: str | Path | None, split: str = "val",
                     methods: tuple[str, ...] = ("had", "han_sp"), max_sequences: int = 0) -> dict:
    """{"checkpoint", "epoch", "split", "takes", "<method>": {"fp32": {...}, "bf16": {...},
    "bf16_all": {...}, "delta": bf16 - fp32, "delta_all": bf16_all - fp32}}; {"skipped": reason}
    when the checkpoint or the cache is missing."""
    from ...inference.model import load_model, run_cache

    checkpoint = Path(checkpoint)
    if not checkpoint.exists():
        return {"skipped": f"no checkpoint at {checkpoint}"}
    module = load_model(checkpoint)
    cache_dir = Path(cache_dir or module.cfg.data.cache_dir)  # default: the run's own data
    if not (cache_dir / "manifest.json").exists():
        return {"skipped": f"no prepared cache at {cache_dir}"}
    cache = run_cache(module, cache_dir)  # the run's own skeleton and normalisation
    sequences = cache.split_features(split)
    if max_sequences:
        sequences = sequences[:max_sequences]
    if not sequences:
        return {"skipped": f"{cache_dir} has no {split!r} takes"}
    epoch = torch.load(checkpoint, map_location="cpu", weights_only=False).get("epoch")
    out: dict = {"checkpoint": str(checkpoint), "epoch": epoch, "split": split, "takes": len(sequences)}
    for method in methods:
        if method not in module.method_names():
            continue
        row = {}
        for precision in ("fp32", "bf16", "bf16_all"):
            result = evaluate(predictor(module, method, precision=precision), sequences, cache.offsets,
                              window=module.cfg.data.window, batch_size=module.cfg.eval.batch_windows, method=method)
            row[precision] = {k: result.mean[k] for k in KEYS}
        row["delta"] = {k: row["bf16"][k] - row["fp32"][k] for k in KEYS}
        row["delta_all"] = {k: row["bf16_all"][k] - row["fp32"][k] for k in KEYS}
        out[method] = row
    return out
