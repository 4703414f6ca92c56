"""``ship``: a trained run folder -> a small, portable folder under ``pretrained/`` to commit.

What a shipped run holds: ``checkpoints/best.ckpt`` with the weights, buffers and
hyper-parameters only (no optimiser state: a shipped run is for ``test``/``stream``/
``reconstruct``, not for resuming), its config in the portable form (``config.yaml`` and
the checkpoint's hyper-parameters alike: paths relative to the project or ``${mocap:}``),
the run's validation history, and ``DATA.md``: which data it saw and the licence terms
that come with it (CMU's acknowledgement; Bandai-Namco's CC BY-NC 4.0, non-commercial,
when bandai2 was among its training takes). ``sampler.*``/``eval.*`` may be set on the way
(an evaluation setting, e.g. the online run's R): recorded in DATA.md.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import torch
from omegaconf import OmegaConf

from ..config import PATH_KEYS, ConfigError, from_container, portable, to_container
from ..inference.checkpoints import find_checkpoint, read_checkpoint
from .run import RUN_TABLES, with_eval_overrides

CMU_CREDIT = ("The data used in this project was obtained from mocap.cs.cmu.edu. "
              "The database was created with funding from NSF EIA-0196217.")
BANDAI_TERM = ("Trained on Bandai-Namco-Research-Motiondataset-2 (Bandai Namco Research Inc., CC BY-NC 4.0): "
               "these weights are for research and other non-commercial use only. Cite Kobayashi et al., "
               "*Motion Capture Dataset for Practical Use of AI-based Motion Editing and Stylization*, "
               "arXiv:2306.08861, 2023.")


def _sources_seen(cfg, run_dir: Path) -> set[str]:
    """The sources ("cmu", "bandai2", ...) of the run's training takes, from its cache's manifest
    when it is here, else from its config's sources and split names."""
    manifest = Path(cfg.data.cache_dir) / "manifest.json"
    if manifest.exists():
        takes = json.loads(manifest.read_text()).get("takes", [])
        return {t["take"].split("/", 1)[0] for t in takes if t.get("split") == "train" and t.get("file")}
    text = " ".join(cfg.data.sources) + " " + Path(cfg.data.split).name
    return {name for name in ("cmu", "bandai2") if name in text} or {"cmu"}


def data_note(cfg, sources: set[str], overrides: list[str]) -> str:
    lines = ["# The data this run saw, and its terms", "",
             f"- split: `{portable(cfg.data.split)}`; sources: {', '.join(f'`{portable(s)}`' for s in cfg.data.sources)}",
             f"- training takes from: {', '.join(sorted(sources))}", ""]
    if "cmu" in sources:
        lines += [f"> {CMU_CREDIT}", ""]
    if "bandai2" in sources:
        lines += [f"**Non-commercial.** {BANDAI_TERM}", ""]
    if overrides:
        lines += ["Evaluation settings changed when shipped (no retraining): " + ", ".join(f"`{o}`" for o in overrides), ""]
    return "\n".join(lines)


def absolute_paths(tree: dict) -> list[tuple[str, str]]:
    """(key, path) for every PATH_KEYS value of a stored config that is absolute."""
    found: list[tuple[str, str]] = []
    for key in PATH_KEYS:
        node = tree
        for name in key.split("."):
            node = node.get(name) if isinstance(node, dict) else None
        values = node if isinstance(node, (list, tuple)) else [node]
        found += [(key, str(v)) for v in values if v is not None and os.path.isabs(str(v))]
    return found


def shipped_config(cfg) -> dict:
    """``cfg`` as a shipped run stores it: every path portable (a ConfigError line if one cannot be).

    A cache folder outside the project becomes ``cache/<its name>``: a cache is made again from
    the sources and the split wherever the run goes. ``run_dir`` is the shipped folder itself
    (relative when it is inside the project). Any other path outside the project and the mocap
    root (the user's own data) would name the shipping machine's disk: refused.
    """
    tree = to_container(cfg)
    data = tree["data"]
    if os.path.isabs(data["cache_dir"]):
        data["cache_dir"] = f"cache/{Path(data['cache_dir']).name}"
    foreign = [(k, v) for k, v in absolute_paths(tree) if k != "run_dir"]
    if foreign:
        key, value = foreign[0]
        raise ConfigError(f"config error at '{key}': {value} is outside the project and the mocap root, so a shipped "
                          "run cannot name it portably (move it under one of them, or ship from a run that does)")
    return tree


#: What ``ship`` and the scoring of a shipped folder (``test --out``, ``cmu_test/``) write there.
#: (RUN_TABLES: the run's tables a shipped folder carries, those the run has.)
SHIPMENT = (*RUN_TABLES, "checkpoints/best.ckpt", "config.yaml", "DATA.md", "metrics.json", "metrics.md",
            "metrics_by_source.json", "per_take.json", "scored_on.json", "cmu_test")


def _remove_shipment(out: Path) -> None:
    """``--force``: the files of an earlier shipment in ``out`` (nothing else there is touched)."""
    for name in SHIPMENT:
        path = out / name
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)


def ship(run: str | Path, out: str | Path, overrides: list[str] = (), force: bool = False) -> Path:
    """Copy ``run``'s best checkpoint and tables into ``out`` as described above; returns ``out``."""
    run, out = Path(run), Path(out)
    ckpt = find_checkpoint(run)
    if out.exists() and any(out.iterdir()) and not force:
        raise ConfigError(f"config error: {out} is not empty (pass --force to replace what is there)")
    raw = read_checkpoint(ckpt)
    if force:  # what an earlier shipment and its scoring wrote goes: none of it describes this run
        _remove_shipment(out)
    cfg = from_container(raw["hyper_parameters"]["config"])
    cfg = with_eval_overrides(cfg, list(overrides)) if overrides else cfg
    sources = _sources_seen(cfg, run)
    cfg.run_dir = str(out.resolve())
    stored = shipped_config(cfg)
    slim = {key: raw[key] for key in ("state_dict", "pytorch-lightning_version", "epoch", "global_step") if key in raw}
    slim["hyper_parameters"] = {"config": stored}
    (out / "checkpoints").mkdir(parents=True, exist_ok=True)
    torch.save(slim, out / "checkpoints" / "best.ckpt")
    (out / "config.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(stored)))
    for name in RUN_TABLES:
        if (run / name).exists():
            shutil.copyfile(run / name, out / name)
    (out / "DATA.md").write_text(data_note(cfg, sources, list(overrides)))
    return out
