"""Which join makes a seamless offline take, at what cost? ``apps.blend`` against ``apps.inpaint``.

Both joins run through ``apps.reconstruct`` (the shipped ``had_default``, its windows of
N = 196 rows sharing the default 49) on the bundled ``examples/tracking_salsa.csv`` and
on a test-split bandai2 clip (with its mocap truth), the takes of ``tests/test_apps_seamless.py``.
Per take and join:

* the seam metric of that test: the largest joint's jump from one frame to the next at
  every window boundary (a window's first or last row inside the take), the worst of
  them, against the take's own 99th percentile of such jumps (cm): a ratio above 1 is a seam;
* the right wrist's jump from frame 195 to 196 (cm), where the protocol's back-to-back
  windows leave 18 cm on the salsa take (had_default);
* the MPJPE against the truth (cm), where the take has one;
* seconds per frame, the two joins timed interleaved in the same rounds on one thread
  (``tools.timing``), so their ratio holds on a busy machine where the seconds do not.

``python -m had_lightning bench --joins`` runs this alone and prints the table.
"""

from __future__ import annotations

import tempfile
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path

import torch

from ...geometry import Joint
from ...roots import RESOURCE_ROOT
from ...threads import torch_threads
from ..tools.timing import interleaved

SALSA = RESOURCE_ROOT / "examples" / "tracking_salsa.csv"
#: bandai2's member of ``<mocap root>/bandai2/data.zip`` the seam test reads (869 frames).
BANDAI2_CLIP = "data/dataset-2_walk_elderly_016.bvh"
#: The frame whose arrival the protocol's first seam falls on (N = 196): the wrist's jump into it.
SEAM_FRAME = 196


@dataclass
class JoinSeams:
    """One join on one take (cm, s)."""

    worst_boundary_cm: float  # the largest joint's largest frame-to-frame jump at a window boundary
    p99_cm: float  # the take's 99th percentile of the largest joint's frame-to-frame jump
    boundary_over_p99: float  # worst_boundary_cm / p99_cm: above 1, a seam stands out
    wrist_jump_196_cm: float  # right wrist, frame 195 -> 196
    mpjpe_cm: float | None  # against the take's truth (None without one)
    s_per_frame: float  # median over the rounds, one thread
    windows: int


def window_boundaries(starts: list[int], window: int) -> list[int]:
    """The frames where a window starts or ends inside the take (the jump into frame b is jumps[b - 1])."""
    return sorted(set(starts[1:] + [s + window for s in starts[:-1]]))


def frame_jumps_cm(positions: torch.Tensor) -> torch.Tensor:
    """(T, 22, 3) m -> (T - 1, 22) cm each joint moves from frame i to i + 1."""
    return (positions[1:] - positions[:-1]).norm(dim=-1) * 100.0


def seam_metric(positions: torch.Tensor, boundaries: list[int]) -> tuple[float, float]:
    """(T, 22, 3) m -> (worst boundary jump, 99th percentile of the per-frame jumps), cm, of the
    largest joint's jump from one frame to the next."""
    jumps = frame_jumps_cm(positions).max(dim=-1).values  # (T - 1,)
    return max(float(jumps[b - 1]) for b in boundaries), float(torch.quantile(jumps, 0.99))


def _bandai2(mocap_root: Path, folder: Path) -> Path | None:
    archive = mocap_root / "bandai2" / "data.zip"
    if not archive.is_file():
        return None
    with zipfile.ZipFile(archive) as z:
        return Path(z.extract(BANDAI2_CLIP, folder))


def join_study(run: str = "had_default", rounds: int = 3, mocap_root: str | Path | None = None) -> dict:
    """{take: {join: asdict(JoinSeams)}, take + "_inpaint_vs_blend_cost": s/frame ratio} for the
    salsa example and the bandai2 clip (skipped, with a note, where the mocap data is missing)."""
    from ...apps.blend import Join, check_overlap
    from ...apps.inpaint import JOIN_STARTS
    from ...apps.model import load_pretrained
    from ...apps.reconstruct import reconstruct, tracking_from_mocap
    from ...apps.tracking_io import load_tracking
    from ...data.config import default_mocap_root as default_root

    module = load_pretrained(run)
    window = int(module.cfg.data.window)
    overlap = check_overlap(None, window)
    result: dict = {"run": run, "window": window, "overlap": overlap, "threads": 1, "rounds": rounds}
    with tempfile.TemporaryDirectory(prefix="had_joins_") as tmp, torch_threads(1):
        takes = {"salsa": (load_tracking(SALSA), None)}
        clip = _bandai2(Path(mocap_root or default_root()), Path(tmp))
        if clip is None:
            result["bandai2_skipped"] = "no bandai2/data.zip under the mocap root"
        else:
            takes["bandai2"] = tracking_from_mocap(clip, module.offsets.double())
        for name, (tracking, truth) in takes.items():
            recon = {join: reconstruct(module, tracking, truth=truth, join=join) for join in Join}
            timings = interleaved({join.value: (lambda j=join: reconstruct(module, tracking, join=j)) for join in Join},
                                  rounds=rounds)
            entry = {}
            for join, body in recon.items():
                starts = JOIN_STARTS[join](body.num_frames, window, overlap)
                worst, p99 = seam_metric(body.positions, window_boundaries(starts, window))
                entry[join.value] = asdict(JoinSeams(
                    worst_boundary_cm=worst, p99_cm=p99, boundary_over_p99=worst / p99,
                    wrist_jump_196_cm=float(frame_jumps_cm(body.positions)[SEAM_FRAME - 1, Joint.r_wrist]),
                    mpjpe_cm=None if truth is None else float(body.errors_cm().mean()),
                    s_per_frame=timings[join.value].median / body.num_frames, windows=len(starts)))
            entry["frames"] = recon[Join.blend].num_frames
            entry["inpaint_vs_blend_cost"] = entry["inpaint"]["s_per_frame"] / entry["blend"]["s_per_frame"]
            result[name] = entry
    return result


def render_joins(result: dict) -> str:
    """The study as a markdown table, one row per take and join."""
    lines = [f"Joins of overlapping offline windows ({result['run']}, N = {result['window']}, overlap "
             f"{result['overlap']}, 1 thread, medians of {result['rounds']} interleaved rounds):", "",
             "| take | join | windows | worst boundary jump / p99 (cm) | ratio | r. wrist 195->196 (cm) "
             "| MPJPE (cm) | s / frame | cost vs blend |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for take in ("salsa", "bandai2"):
        if take not in result:
            continue
        entry = result[take]
        for join in ("blend", "inpaint"):
            j = entry[join]
            mpjpe = "–" if j["mpjpe_cm"] is None else f"{j['mpjpe_cm']:.2f}"
            cost = j["s_per_frame"] / entry["blend"]["s_per_frame"]
            lines.append(f"| {take} ({entry['frames']} frames) | {join} | {j['windows']} | {j['worst_boundary_cm']:.2f} / "
                         f"{j['p99_cm']:.2f} | {j['boundary_over_p99']:.2f} | {j['wrist_jump_196_cm']:.2f} | {mpjpe} "
                         f"| {j['s_per_frame'] * 1e3:.2f} ms | {cost:.2f}x |")
    if "bandai2_skipped" in result:
        lines.append(f"\nbandai2: skipped ({result['bandai2_skipped']})")
    return "\n".join(lines)
