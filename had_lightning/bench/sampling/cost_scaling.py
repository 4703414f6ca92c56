"""How does the cost per pose follow the batch and HAN's size? HAD and AGRoL at several
windows per call, and HAD at smaller HANs against AGRoL (``inference.predictor``, random weights).
"""

from __future__ import annotations

from dataclasses import replace

from ...config import ExperimentConfig
from ...inference import predictor
from ..tools.flops import count_flops
from ..tools.subjects import build_modules, random_sparse
from ..tools.timing import interleaved
from .offline_cost import parameters


def batch_scaling(cfg: ExperimentConfig, batches: tuple[int, ...], rounds: int, fast: str) -> dict[str, dict[str, float]]:
    """ms per pose of HAD and AGRoL (``fast`` precision) at each batch size: {str(batch): {model: ms}}."""
    modules = build_modules(cfg)
    frames = cfg.data.window
    calls = {name: predictor(modules[name], name, precision=fast) for name in ("had", "agrol")}
    out = {}
    for batch in batches:
        sparse = random_sparse(batch, frames)
        t = interleaved({n: (lambda f=f: f(sparse)) for n, f in calls.items()}, rounds=rounds)
        out[str(batch)] = {n: t[n].median / (batch * frames) * 1e3 for n in calls}
    return out


#: HAN sizes (latent_dim, ife_blocks, hmr_dim, tfp_scales) for the size study: the default,
#: then smaller ones down to a toy, to show where HAD's cost stops following HAN's size.
HAN_SIZES = ((192, 2, 96, (2, 4, 8)), (128, 1, 64, (2, 4, 8)), (64, 1, 32, (4, 8)), (32, 1, 16, (2, 4, 8)))


def han_size_study(cfg: ExperimentConfig, sizes, batch: int, rounds: int, fast: str) -> list[dict]:
    """HAD at each HAN size of ``sizes`` against AGRoL at ``cfg``'s size, interleaved in pairs:
    [{"latent_dim", "ife_blocks", "hmr_dim", "tfp_scales", "params", "gflop_per_pose",
    "ms_per_pose", "had_vs_agrol"}] (``fast`` precision)."""
    agrol = build_modules(cfg)["agrol"]
    sparse = random_sparse(batch, cfg.data.window)
    agrol_predict = predictor(agrol, "agrol", precision=fast)
    out = []
    for latent, ife, hmr, scales in sizes:
        han = replace(cfg.han, latent_dim=latent, ife_blocks=ife, hmr_dim=hmr, tfp_scales=tuple(scales))
        module = build_modules(replace(cfg, han=han))["had"]
        had = predictor(module, "had", precision=fast)
        t = interleaved({"had": lambda: had(sparse), "agrol": lambda: agrol_predict(sparse)}, rounds=rounds)
        out.append({
            "latent_dim": latent, "ife_blocks": ife, "hmr_dim": hmr, "tfp_scales": list(scales),
            "params": parameters(module, "had"),
            "gflop_per_pose": count_flops(lambda: predictor(module, "had")(sparse[:1])) / cfg.data.window / 1e9,
            "ms_per_pose": t["had"].median / (batch * cfg.data.window) * 1e3,
            "had_vs_agrol": t["had"].median / t["agrol"].median,
        })
    return out
