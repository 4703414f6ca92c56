"""``reconstruct``, ``render``, ``export`` and ``stream``: the user-facing commands.

Each prints one ``error: ...`` line and exits 2 on bad input; repairs it made to the
input are printed as ``warning: ...`` lines. Heavy imports happen inside the commands.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

def _faults() -> tuple[type, ...]:
    """The faults a command turns into one error line."""
    from ..config import ConfigError
    from ..data.motion import MocapError
    from .device import TrackingError

    return (TrackingError, MocapError, ConfigError, FileNotFoundError, ValueError, KeyError)


def _fail(err: BaseException) -> int:
    text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    print(f"error: {text}", file=sys.stderr)
    return 2


def _threads(args: argparse.Namespace) -> None:
    if getattr(args, "threads", None):
        import torch

        torch.set_num_threads(args.threads)


def _add_model(parser: argparse.ArgumentParser, required: bool = True) -> None:
    where = parser.add_mutually_exclusive_group(required=required)
    where.add_argument("--run", help="run folder (uses checkpoints/best.ckpt, else last.ckpt)")
    where.add_argument("--ckpt", help="checkpoint file")
    parser.add_argument("--method", help="which of the run's methods (default: had, or the run's only network)")
    parser.add_argument("--threads", type=int, help="torch threads (default: torch's choice)")
    parser.add_argument("--steps", type=int, help="diffusion steps R (default: the run's; fewer is faster)")


def _add_input(parser: argparse.ArgumentParser, required: bool = True) -> None:
    source = parser.add_mutually_exclusive_group(required=required)
    source.add_argument("--input", help="tracking file: .csv, .json or .npz (schema in the README)")
    source.add_argument("--from-mocap", help="take the three trackers from a BVH / ASF-AMC (.amc) / AMASS (.npz) file")
    parser.add_argument("--convention", default="amass", choices=["amass", "unity"],
                        help="coordinates of --input: amass = Z-up right-handed, unity = Y-up left-handed (default amass)")
    parser.add_argument("--fill-gaps", action="store_true", help="hold a lost tracker's last valid pose instead of failing")
    parser.add_argument("--tpose-frame", type=int, help="calibrate the orientations from a T-pose at this frame (60 fps)")
    parser.add_argument("--calibration", help="JSON of per-tracker rotation/offset fixes (README)")
    parser.add_argument("--online", action="store_true", help="the causal streaming reconstruction instead of the offline one")
    parser.add_argument("--mapping", action="append", help="skeleton mapping YAML for --from-mocap (repeatable)")
    parser.add_argument("--smplh", help="SMPL-H model .npz, for an AMASS --from-mocap file")
    parser.add_argument("--fps", type=float, help="override the --from-mocap file's frame rate")


def _reconstruction(args: argparse.Namespace):
    """Load the model and the input, run the reconstruction; warnings printed."""
    from .reconstruct import load_trained, reconstruct, tracking_from_mocap
    from .device import Convention, load_calibration
    from .tracking_io import load_tracking

    module = load_trained(args.run, args.ckpt, args.steps)
    truth = None
    if args.from_mocap:
        from ..data.cache import ReaderOptions

        options = ReaderOptions(fps=args.fps, smplh_model=args.smplh, mappings=args.mapping or [])
        tracking, truth = tracking_from_mocap(args.from_mocap, module.offsets.detach().double(), options)
    else:
        calibration = load_calibration(args.calibration) if args.calibration else None
        tracking = load_tracking(args.input, Convention(args.convention), args.fill_gaps, calibration, args.tpose_frame)
    for note in tracking.notes:
        print(f"warning: {note}", file=sys.stderr)
    return reconstruct(module, tracking, args.method, online=args.online, truth=truth)


def _reconstruct(args: argparse.Namespace) -> int:
    _threads(args)
    for out in args.output:
        if Path(out).suffix.lower() not in (".bvh", ".npz"):
            return _fail(ValueError(f"{out}: unsupported output (use .bvh or .npz)"))
    try:
        from .reconstruct import write_outputs

        recon = _reconstruction(args)
        written = write_outputs(recon, args.output)
    except _faults() as err:
        return _fail(err)
    summary = f"{recon.num_frames} frames ({recon.num_frames / recon.fps:.2f} s) by {recon.method}"
    if recon.truth is not None:
        summary += f", MPJPE {float(recon.errors_cm().mean()):.2f} cm against the mocap"
    print(summary + " -> " + ", ".join(str(p) for p in written))
    return 0


def _render(args: argparse.Namespace) -> int:
    _threads(args)
    try:
        from .reconstruct import load_npz
        from .render import render_all

        if args.reconstruction:
            recon = load_npz(args.reconstruction)
        elif (args.run or args.ckpt) and (args.input or args.from_mocap):
            recon = _reconstruction(args)
        else:
            return _fail(ValueError("give --reconstruction FILE.npz, or --run/--ckpt with --input/--from-mocap"))
        written = render_all(recon, args.output, args.plots, args.still, stride=args.stride, start=args.start,
                             max_frames=args.max_frames, error_max_cm=args.error_max, dpi=args.dpi)
    except _faults() as err:
        return _fail(err)
    if Path(args.output).suffix.lower() == ".mp4" and written[0].suffix == ".gif":
        print("warning: no ffmpeg found; wrote an animated GIF instead of MP4", file=sys.stderr)
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _export(args: argparse.Namespace) -> int:
    _threads(args)
    try:
        from .onnx_export import TOLERANCE, export
        from .reconstruct import load_trained

        report = export(load_trained(args.run, args.ckpt, args.steps), args.out, args.method, check=not args.no_check)
    except _faults() as err:
        return _fail(err)
    for path in report.files:
        diff = report.max_abs_diff.get(path.name)
        print(f"{path}" + (f"  (onnxruntime vs PyTorch: max abs diff {diff:.2e})" if diff is not None else ""))
    worst = max(report.max_abs_diff.values(), default=0.0)
    if worst > TOLERANCE:
        return _fail(ValueError(f"onnxruntime differs from PyTorch by {worst:.2e} > {TOLERANCE:g}"))
    return 0


def _stream(args: argparse.Namespace) -> int:
    import torch

    torch.set_num_threads(args.threads or 1)
    try:
        from ..data.dataset import MotionCache
        from .online import NoiseMode
        from .online_eval import online_report
        from .reconstruct import load_trained

        module = load_trained(args.run, args.ckpt, args.steps)
        cache = MotionCache(args.cache or module.cfg.data.cache_dir, module.cfg.data.skeleton)
        report = online_report(module, cache, args.split, args.method, NoiseMode(args.noise),
                               latency_frames=args.latency_frames, threads=args.threads or 1, max_takes=args.max_takes)
    except _faults() as err:
        return _fail(err)
    text = report.to_markdown()
    print(text)
    if args.out:
        from dataclasses import asdict

        out = Path(args.out)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(asdict(report), indent=1))
        out.with_suffix(".md").write_text(text + "\n")
    return 0


def register(commands: argparse._SubParsersAction) -> None:
    rec = commands.add_parser("reconstruct", help="tracking file (or mocap) -> full-body BVH and/or .npz")
    _add_model(rec)
    _add_input(rec)
    rec.add_argument("--output", action="append", required=True, help=".bvh or .npz (repeatable)")
    rec.set_defaults(func=_reconstruct)

    ren = commands.add_parser("render", help="video (MP4, GIF without ffmpeg) and plots of a reconstruction")
    ren.add_argument("--reconstruction", help="a .npz written by reconstruct (else: --run/--ckpt and --input/--from-mocap)")
    _add_model(ren, required=False)
    _add_input(ren, required=False)
    ren.add_argument("--output", required=True, help="video file, .mp4 or .gif")
    ren.add_argument("--plots", help="folder for the PNG plots (default: beside the video)")
    ren.add_argument("--still", help="also write the middle frame as this PNG")
    ren.add_argument("--stride", type=int, default=2, help="take frames per video frame (default 2: 30 fps)")
    ren.add_argument("--start", type=int, default=0, help="first take frame")
    ren.add_argument("--max-frames", type=int, help="at most this many video frames")
    ren.add_argument("--error-max", type=float, default=15.0, help="cm of joint error drawn full red (default 15)")
    ren.add_argument("--dpi", type=int, default=80)
    ren.set_defaults(func=_render)

    exp = commands.add_parser("export", help="ONNX of the denoisers and the unrolled sampler, plus the step recipe")
    _add_model(exp)
    exp.add_argument("--out", required=True, help="output folder")
    exp.add_argument("--no-check", action="store_true", help="skip the onnxruntime-vs-PyTorch check")
    exp.set_defaults(func=_export)

    stream = commands.add_parser("stream", help="online reconstruction measured on a split: accuracy, hand loss, latency")
    _add_model(stream)
    stream.add_argument("--cache", help="prepared dataset folder (default: the run's)")
    stream.add_argument("--split", default="test")
    stream.add_argument("--noise", default="fixed", choices=["fixed", "per_window"])
    stream.add_argument("--latency-frames", type=int, default=600, help="frames pushed for the latency numbers (0: none)")
    stream.add_argument("--max-takes", type=int, default=0, help="only the first takes of the split (0: all)")
    stream.add_argument("--out", help="write the report as JSON here (and .md beside it)")
    stream.set_defaults(func=_stream)
