"""Pictures of a reconstruction: a video, a still, per-joint error and jitter over time.

The video shows the prediction beside the ground truth (when the reconstruction has
one: ``reconstruct --from-mocap``), the prediction's joints coloured by their error from
green (0) to red (``error_max_cm`` and more), as in the HAD paper's Fig. 4, and the three
trackers drawn as coordinate axes (x red, y green, z blue: the SMPL body frame, so y is
up and z forward in a T-pose). MP4 through ffmpeg: the system's if it has one, else the
one the ``imageio-ffmpeg`` package ships (a dependency), so no system ffmpeg is needed;
``.mp4`` asked for is MP4 or an error, never a GIF in its place. ``.gif`` through Pillow.
Matplotlib only, Agg backend: no display is needed.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from ..geometry import HANDS, JOINT_NAMES, PARENTS, TRACKER_NAMES, Joint
from ..metrics.functional import JITTER_SCALE
from .progress import Progress
from .reconstruct import Reconstruction

ERROR_CMAP = "RdYlGn_r"  # green at no error, red at error_max_cm
TRUTH_COLOUR = "#4a6fa5"
PRED_BONE_COLOUR = "#555555"
PRED_COLOUR = "#e4572e"  # the prediction's lines in the plots
AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4")  # a tracker's x, y, z
AXIS_LENGTH = 0.12  # metres
HALF_EXTENT = 0.8  # metres of floor shown around the pelvis
HEIGHT = 1.9  # metres shown above the lowest joint of the take


@dataclass
class RenderResult:
    path: Path
    frames: int
    format: str  # "mp4" or "gif"


VIDEO_SUFFIXES = (".mp4", ".gif")


def ffmpeg_exe() -> str | None:
    """The ffmpeg to write MP4 with: the system's, else imageio-ffmpeg's bundled binary, else None."""
    system = shutil.which("ffmpeg")
    if system:
        return system
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:
        return None


def has_ffmpeg() -> bool:
    return ffmpeg_exe() is not None


def check_video_path(path: str | Path) -> Path:
    """A video output: ``.mp4`` (with an ffmpeg to write it) or ``.gif``; a ValueError line otherwise."""
    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise ValueError(f"{path}: unsupported video format {path.suffix!r} (use .mp4 or .gif)")
    if path.suffix.lower() == ".mp4" and not has_ffmpeg():
        raise ValueError(f"{path}: no ffmpeg to write MP4 (pip install imageio-ffmpeg, or ask for a .gif)")
    return path


def per_frame_jitter(positions: torch.Tensor, fps: float) -> np.ndarray:
    """(T, 22, 3) -> (T - 3,) mean over joints of |third difference| · fps³, in 10² m/s³ (the protocol's unit)."""
    third = positions[3:] - 3 * positions[2:-1] + 3 * positions[1:-2] - positions[:-3]
    return (third.norm(dim=-1).mean(dim=-1) * fps**3 / JITTER_SCALE).numpy()


class _Scene:
    """A figure with one 3D panel (prediction) or two (prediction, truth); ``draw(i)`` poses frame i."""

    def __init__(self, recon: Reconstruction, error_max_cm: float, size: tuple[float, float], dpi: int):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib import cm, colors

        self.recon = recon
        self.errors = recon.errors_cm()  # (T, 22) or None
        self.cmap = plt.get_cmap(ERROR_CMAP)
        self.norm = colors.Normalize(0.0, error_max_cm)
        panels = 2 if recon.truth is not None else 1
        # ``size`` is for two panels; one panel gets a little more than half the width.
        self.fig = plt.figure(figsize=size if panels == 2 else (0.6 * size[0], size[1]), dpi=dpi)
        everything = recon.positions if recon.truth is None else torch.cat([recon.positions, recon.truth.positions])
        self.floor = float(everything[..., 2].min()) - 0.02
        self.panels = []
        titles = [f"prediction ({recon.method})"] + (["ground truth"] if panels == 2 else [])
        for p, title in enumerate(titles):
            ax = self.fig.add_subplot(1, panels, p + 1, projection="3d")
            ax.set_title(title, fontsize=10)
            ax.view_init(elev=12, azim=-70)
            ax.set_box_aspect((1, 1, HEIGHT / (2 * HALF_EXTENT)), zoom=1.2)
            for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
                axis.set_ticklabels([])
                axis.set_pane_color((0.96, 0.96, 0.96, 1.0))
            bones = [ax.plot([], [], [], color=PRED_BONE_COLOUR if p == 0 else TRUTH_COLOUR, lw=2.0)[0]
                     for j in range(1, len(PARENTS))]
            joints = ax.scatter([], [], [], s=22, depthshade=False)
            axes = [[ax.plot([], [], [], color=c, lw=2.5)[0] for c in AXIS_COLOURS] for _ in TRACKER_NAMES]
            self.panels.append((ax, bones, joints, axes))
        if self.errors is not None:
            holder = self.fig.add_axes((0.1, 0.115, 0.3, 0.022))
            bar = self.fig.colorbar(cm.ScalarMappable(norm=self.norm, cmap=self.cmap), cax=holder, orientation="horizontal")
            bar.set_label("joint error (cm)", fontsize=8)
            bar.ax.tick_params(labelsize=7)
        self.text = self.fig.text(0.5, 0.025, "", fontsize=8.5, ha="center", va="center", family="monospace")
        self.fig.subplots_adjust(left=0.0, right=1.0, bottom=0.12, top=0.95, wspace=0.0)

    def draw(self, i: int) -> None:
        recon = self.recon
        centre = (recon.positions if recon.truth is None else recon.truth.positions)[i, Joint.pelvis, :2].numpy()
        bodies = [recon.positions[i].numpy()] + ([recon.truth.positions[i].numpy()] if recon.truth is not None else [])
        for p, ((ax, bones, joints, axes), body) in enumerate(zip(self.panels, bodies)):
            ax.set_xlim(centre[0] - HALF_EXTENT, centre[0] + HALF_EXTENT)
            ax.set_ylim(centre[1] - HALF_EXTENT, centre[1] + HALF_EXTENT)
            ax.set_zlim(self.floor, self.floor + HEIGHT)
            for j, line in zip(range(1, len(PARENTS)), bones):
                seg = body[[PARENTS[j], j]]
                line.set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
            joints._offsets3d = (body[:, 0], body[:, 1], body[:, 2])
            if p == 0 and self.errors is not None:
                joints.set_color(self.cmap(self.norm(self.errors[i].numpy())))
            else:
                joints.set_color(TRUTH_COLOUR if p == 1 else "#333333")
            for k, lines in enumerate(axes):
                origin = recon.tracker_positions[i, k].numpy()
                frame = recon.tracker_rotations[i, k].numpy()
                for c, line in enumerate(lines):
                    tip = origin + AXIS_LENGTH * frame[:, c]
                    line.set_data_3d([origin[0], tip[0]], [origin[1], tip[1]], [origin[2], tip[2]])
        label = f"t = {float(recon.time[i] - recon.time[0]):5.2f} s"
        if self.errors is not None:
            label += f"   MPJPE {float(self.errors[i].mean()):4.1f} cm   hands {float(self.errors[i, list(HANDS)].mean()):4.1f} cm"
        label += "   trackers: x red, y green (up), z blue (forward)"
        self.text.set_text(label)

    def close(self) -> None:
        import matplotlib.pyplot as plt

        plt.close(self.fig)


def frame_indices(recon: Reconstruction, stride: int, start: int = 0, max_frames: int | None = None) -> list[int]:
    """The take frames drawn: every ``stride``-th from ``start``, at most ``max_frames`` (None: all)."""
    if stride < 1 or (max_frames is not None and max_frames < 1):
        raise ValueError(f"stride {stride} and max_frames {max_frames} must be at least 1")
    frames = list(range(max(0, start), recon.num_frames, stride))
    return frames if max_frames is None else frames[:max_frames]


def render_video(recon: Reconstruction, path: str | Path, stride: int = 2, start: int = 0, max_frames: int | None = None,
                 error_max_cm: float = 15.0, dpi: int = 80, size: tuple[float, float] = (9.0, 4.8),
                 progress: bool = False) -> RenderResult:
    """Write the video (``.mp4`` or ``.gif`` by the suffix); ``stride`` frames of the 60 fps take
    per video frame (2: 30 fps video). ``progress``: a bar of frames drawn on stderr."""
    import matplotlib
    from matplotlib import animation

    path = check_video_path(path)
    fmt = path.suffix.lower().lstrip(".")
    fps = recon.fps / stride
    if fmt == "mp4":
        matplotlib.rcParams["animation.ffmpeg_path"] = ffmpeg_exe()
        writer = animation.FFMpegWriter(fps=fps, codec="libx264", extra_args=["-pix_fmt", "yuv420p"])
    else:
        writer = animation.PillowWriter(fps=fps)
    frames = frame_indices(recon, stride, start, max_frames)
    if not frames:
        raise ValueError(f"no frames to render (start {start} of {recon.num_frames})")
    path.parent.mkdir(parents=True, exist_ok=True)
    scene = _Scene(recon, error_max_cm, size, dpi)
    bar = Progress(len(frames), f"render {path.name}", "frame", enabled=progress)
    try:
        with writer.saving(scene.fig, str(path), dpi):
            for i in frames:
                scene.draw(i)
                writer.grab_frame()
                bar.update()
    except BaseException:
        path.unlink(missing_ok=True)  # no half-written video
        raise
    finally:
        scene.close()
        bar.close()
    return RenderResult(path=path, frames=len(frames), format=fmt)


def render_still(recon: Reconstruction, path: str | Path, frame: int | None = None, error_max_cm: float = 15.0,
                 dpi: int = 110, size: tuple[float, float] = (9.0, 4.8)) -> Path:
    """One frame (default: the middle one) as a PNG."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    scene = _Scene(recon, error_max_cm, size, dpi)
    try:
        scene.draw(recon.num_frames // 2 if frame is None else frame)
        scene.fig.savefig(path, dpi=dpi)
    finally:
        scene.close()
    return path


def plot_joint_errors(recon: Reconstruction, path: str | Path, error_max_cm: float = 15.0) -> Path | None:
    """Bar chart of each joint's mean position error (cm); None without a truth."""
    errors = recon.errors_cm()
    if errors is None:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import colors

    mean = errors.mean(dim=0).numpy()  # (22,)
    cmap, norm = plt.get_cmap(ERROR_CMAP), colors.Normalize(0.0, error_max_cm)
    fig, ax = plt.subplots(figsize=(9, 3.6), dpi=100)
    ax.bar(range(len(JOINT_NAMES)), mean, color=cmap(norm(mean)))
    ax.set_xticks(range(len(JOINT_NAMES)), JOINT_NAMES, rotation=60, ha="right", fontsize=8)
    ax.set_ylabel("mean position error (cm)")
    ax.set_title(f"{recon.method}: per-joint error over {recon.num_frames} frames (MPJPE {float(errors.mean()):.2f} cm)",
                 fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def plot_timeline(recon: Reconstruction, path: str | Path) -> Path:
    """Jitter over time (10² m/s³) of the prediction and the truth, and the MPJPE (cm) over time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    errors = recon.errors_cm()
    rows = 2 if errors is not None else 1
    fig, axes = plt.subplots(rows, 1, figsize=(9, 2.6 * rows), dpi=100, sharex=True, squeeze=False)
    seconds = (recon.time - recon.time[0]).numpy()
    jitter_ax = axes[0, 0]
    jitter_ax.plot(seconds[3:], per_frame_jitter(recon.positions, recon.fps), lw=1, color=PRED_COLOUR,
                   label=f"prediction ({recon.method})")
    if recon.truth is not None:
        jitter_ax.plot(seconds[3:], per_frame_jitter(recon.truth.positions, recon.fps), lw=1, color=TRUTH_COLOUR,
                       label="ground truth")
    jitter_ax.set_ylabel("jitter (10² m/s³)")
    jitter_ax.set_yscale("log")
    jitter_ax.legend(fontsize=8)
    jitter_ax.grid(alpha=0.3)
    if errors is not None:
        ax = axes[1, 0]
        ax.plot(seconds, errors.mean(dim=1).numpy(), lw=1, color=PRED_COLOUR, label="MPJPE (all joints)")
        ax.plot(seconds, errors[:, list(HANDS)].mean(dim=1).numpy(), lw=1, color="#7b2cbf", label="hands")
        ax.set_ylabel("position error (cm)")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def render_all(recon: Reconstruction, video: str | Path, plots_dir: str | Path | None = None, still: str | Path | None = None,
               **video_options) -> list[Path]:
    """The video, ``<stem>_joint_errors.png`` (with a truth) and ``<stem>_timeline.png``, and the still if asked."""
    video = Path(video)
    plots = Path(plots_dir) if plots_dir else video.parent
    plots.mkdir(parents=True, exist_ok=True)
    result = render_video(recon, video, **video_options)
    written = [result.path]
    errors = plot_joint_errors(recon, plots / f"{video.stem}_joint_errors.png")
    if errors is not None:
        written.append(errors)
    written.append(plot_timeline(recon, plots / f"{video.stem}_timeline.png"))
    if still:
        written.append(render_still(recon, still))
    return written
