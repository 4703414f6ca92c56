"""Shared pieces of the ``test_apps_*`` files: one tiny trained HAD run per session, one thread."""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

import torch

REPO = Path(__file__).resolve().parents[1]
EXAMPLE_CSV = REPO / "examples" / "tracking_salsa.csv"
WINDOW = 48  # the tiny model's N


@contextmanager
def one_thread() -> Iterator[None]:
    """The model runs on one thread: two threads on this 2-core machine beside a training job
    make every call ~100x slower (OpenMP waiting), and latency is defined on one thread."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def tiny_overrides(cache: Path, run_dir: Path, *extra: str) -> list[str]:
    """The training tests' shrunk config (tests/test_training.py ``tiny``), for a seconds-long fit."""
    return [
        f"data.cache_dir={cache}", f"run_dir={run_dir}", "data.auto_prepare=false",
        f"data.window={WINDOW}", "data.batch_size=16", "data.samples_per_epoch=64",
        "han.latent_dim=32", "han.ife_blocks=1", "han.hmr_dim=16", "han.tfp_scales=[2,4]",
        "agrol.latent_dim=32", "agrol.num_blocks=2",
        "train.max_epochs=1", "eval.every_n_epochs=1", "eval.max_sequences=1", "eval.batch_windows=32",
        "trainer.enable_progress_bar=false", "trainer.log_every_n_steps=1", "train.compile=false", *extra,
    ]


def tiny_run(tmp_path_factory, cache: Path, method: str = "had") -> Path:
    """A trained tiny run folder, trained once per session whichever test file asks first."""
    from had_lightning.config import load_config
    from had_lightning.training.run import fit

    run_dir = tmp_path_factory.getbasetemp() / f"apps_tiny_{method}"
    if not (run_dir / "checkpoints" / "best.ckpt").exists():
        extra = [] if method == "had" else [f"experiment={method}", "train.optim.decay_every=0"]
        with one_thread():
            fit(load_config([], tiny_overrides(cache, run_dir, *extra)))
    return run_dir


def load_tiny(run_dir: Path):
    from had_lightning.apps.reconstruct import load_trained

    return load_trained(run_dir)
