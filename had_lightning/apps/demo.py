"""``python -m had_lightning demo``: the first minute of a new user, on the shipped run and data.

One take, every output: the bundled example's 6 s (``examples/tracking_salsa.csv``: 10 to
16 s of the test-split take ``cmu/bvh/daz/salsa/05.bvh``), its three trackers taken from
that mocap take (``reconstruct --from-mocap``'s path) so the reconstruction is scored
against its ground truth; then a BVH, an AMASS ``.npz``, an MP4 and the timeline and
per-joint error figures in one folder, and the commands to run next. Without the mocap
data (``data.config.default_mocap_root``) the example CSV is reconstructed instead,
unscored.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from ..data.config import RESOURCE_ROOT, default_mocap_root

EXAMPLE_CSV = RESOURCE_ROOT / "examples" / "tracking_salsa.csv"
#: The example's take under the mocap root, and the part of it the example holds
#: (``examples/make_tracking_example.py``).
DEMO_TAKE = Path("cmu") / "bvh" / "daz" / "salsa" / "05.bvh"
START_S, SECONDS = 10.0, 6.0
DEFAULT_RUN = "had_default"
DEFAULT_OUT = Path("runs") / "demo"
STEM = "salsa05"
VIDEO_STRIDE = 2  # 30 fps video of the 60 fps take
VIDEO_DPI = 60  # small frames: the video is the slow part of the minute


def _shown(path: Path) -> str:
    """``path`` as a command line shows it: relative to the working directory when under it."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


@dataclass
class DemoResult:
    """What :func:`run_demo` made: the files, the scores (with a truth) and the seconds it took."""

    files: list[Path]
    source: str
    frames: int
    scores: dict[str, float] = field(default_factory=dict)
    seconds: float = 0.0
    scores_ik: dict[str, float] = field(default_factory=dict)  # the same poses, wrists on the trackers (arm IK)


def _take(module, mocap_root: Path):
    """The demo's tracking and truth: 6 s of the mocap take, or the example CSV (no truth) without it."""
    from .reconstruct import Truth, tracking_from_mocap
    from .tracking_io import Tracking, load_tracking

    path = mocap_root / DEMO_TAKE
    if not path.is_file():
        return load_tracking(EXAMPLE_CSV), None, str(EXAMPLE_CSV)
    whole, truth = tracking_from_mocap(path, module.offsets.detach().double())
    first, count = int(START_S * whole.fps), int(SECONDS * whole.fps) + 1
    frames = slice(first, first + count)
    tracking = Tracking(time=whole.time[frames] - whole.time[first], positions=whole.positions[frames],
                        rotations=whole.rotations[frames], fps=whole.fps, source=f"{path} ({START_S:g}-{START_S + SECONDS:g} s)")
    rows = slice(first, first + count - 1)  # the truth starts at frame 1, as the poses do
    truth = Truth(local_rotations=truth.local_rotations[rows], positions=truth.positions[rows])
    return tracking, truth, tracking.source


def run_demo(out: str | Path = DEFAULT_OUT, run: str | Path = DEFAULT_RUN, mocap_root: str | Path | None = None,
             progress: bool = True) -> DemoResult:
    """Reconstruct the demo take with ``run`` (a folder or a shipped run's name), score it and write
    ``<out>/salsa05.{bvh,npz,mp4}``, ``salsa05_arm_ik.bvh`` (the wrists on the trackers) and the
    video's ``_timeline.png`` / ``_joint_errors.png``."""
    from ..geometry import matrix_to_rot6d
    from .api import protocol_metrics
    from .model import load_trained
    from .outputs import check_output_folder
    from .reconstruct import reconstruct, with_arm_ik, write_outputs
    from .render import render_all

    began = time.perf_counter()
    out = check_output_folder(out, "demo outputs")
    module = load_trained(run)
    tracking, truth, source = _take(module, Path(mocap_root or default_mocap_root()))
    recon = reconstruct(module, tracking, truth=truth)
    hands_on = with_arm_ik(recon)  # the --arm-ik output: wrists on the controllers
    files = write_outputs(recon, [out / f"{STEM}.bvh", out / f"{STEM}.npz"])
    files += write_outputs(hands_on, [out / f"{STEM}_arm_ik.bvh"])
    files += render_all(recon, out / f"{STEM}.mp4", stride=VIDEO_STRIDE, dpi=VIDEO_DPI, progress=progress)
    scores, scores_ik = {}, {}
    if truth is not None:
        score = lambda body: protocol_metrics(body.positions, truth.positions,  # noqa: E731
                                              matrix_to_rot6d(body.local_rotations), matrix_to_rot6d(truth.local_rotations))
        scores, scores_ik = score(recon), score(hands_on)
    return DemoResult(files=files, source=source, frames=recon.num_frames, scores=scores,
                      seconds=time.perf_counter() - began, scores_ik=scores_ik)


def next_steps(result: DemoResult, run: str) -> list[str]:
    """The commands to try next, on the files just written."""
    npz = next(p for p in result.files if p.suffix == ".npz")
    return [
        f"python -m had_lightning reconstruct --run {run} --input {_shown(EXAMPLE_CSV)} --output my.bvh"
        "   # your own tracking file (README: The tracking file)",
        f"python -m had_lightning render --reconstruction {npz} --output again.gif   # redraw what was written",
        f"python -m had_lightning stream --run had_online --input {_shown(EXAMPLE_CSV)}"
        "   # the same take as a live feed",
        f"python -m had_lightning test --run {run}   # the protocol's numbers on the test split (minutes)",
        "make fit   # train your own (the bundled data, CPU)",
    ]
