"""Cooldown branches: a new fit that goes on from a step checkpoint of another.

``train.branch_from=…/step_NNNNNN.ckpt`` starts a fit in its own run folder from that
checkpoint's weights, optimiser state and place in the data, then follows this config's
schedule to ``train.max_steps`` (a linear cooldown: ``schedule.py``; the ``cooldown``
command builds such a config from the checkpoint alone). The branch must be the same fit
but for its schedule, length and bookkeeping (``BRANCH_FREE``): a checkpoint of another
network, data or optimiser is refused in one line, before anything is written.
"""

from __future__ import annotations

from pathlib import Path

from ..config import ConfigError, ExperimentConfig, from_container, to_container
from .resume import ResumePoint


#: Config keys a cooldown branch may change from the fit it branches (the rest is that fit).
BRANCH_FREE = {("run_dir",), ("name",), ("trainer",), ("eval",), ("logger",), ("train", "max_steps"),
               ("train", "max_epochs"), ("train", "branch_from"), ("train", "keep_every_n_steps"),
               ("train", "checkpoint_every_n_steps"), ("train", "optim", "warmup_steps"),
               ("train", "optim", "cooldown_steps")}


def _without(tree: dict, paths: set[tuple[str, ...]]) -> dict:
    import copy

    tree = copy.deepcopy(tree)
    for path in paths:
        node = tree
        for name in path[:-1]:
            node = node.get(name, {})
        node.pop(path[-1], None)
    return tree


def check_branch(cfg: ExperimentConfig, ckpt: dict) -> ResumePoint:
    """Where ``train.branch_from`` (read as ``ckpt``) stands, after checking it is a full
    checkpoint of a fit of this config (up to BRANCH_FREE) that ends before
    ``train.max_steps``; else one ConfigError."""
    path = Path(cfg.train.branch_from)
    if not ckpt.get("optimizer_states"):
        raise ConfigError(f"config error at 'train.branch_from': {path} holds weights only (no optimiser state to "
                          "go on from): branch from a step checkpoint of a fit with train.keep_every_n_steps")
    theirs = _without(to_container(from_container(ckpt["hyper_parameters"]["config"])), BRANCH_FREE)
    ours = _without(to_container(cfg), BRANCH_FREE)
    if theirs != ours:
        changed = sorted(".".join(k) for k in _differences(theirs, ours))
        raise ConfigError(f"config error at 'train.branch_from': {path} is a fit of another config (differs in: "
                          f"{', '.join(changed[:6])}); a branch changes only its schedule and length")
    point = ResumePoint(epoch=int(ckpt["epoch"]), global_step=int(ckpt["global_step"]))
    if point.global_step >= cfg.train.max_steps:
        raise ConfigError(f"config error at 'train.max_steps': {cfg.train.max_steps}, but {path} is already at step "
                          f"{point.global_step}")
    return point


def _differences(a: dict, b: dict, prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    keys = set(a) | set(b)
    out = []
    for k in sorted(keys):
        x, y = a.get(k), b.get(k)
        if isinstance(x, dict) and isinstance(y, dict):
            out += _differences(x, y, prefix + (k,))
        elif x != y:
            out.append(prefix + (k,))
    return out
