"""``reconstruct``, ``render``, ``export`` and ``stream``: the user-facing commands.

Each prints one ``error: ...`` line and exits 2 on bad input; repairs it made to the
input are printed as ``warning: ...`` lines. Heavy imports happen inside the commands.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

#: ``render --dpi`` above this would draw frames of tens of megapixels.
MAX_DPI = 1000
#: What ``stream`` runs without --run/--ckpt: the shipped online run (48-frame window, R = 4;
#: README "Online").
DEFAULT_STREAM_RUN = Path(__file__).resolve().parents[2] / "pretrained" / "had_online"


def _faults() -> tuple[type, ...]:
    """The faults a command turns into one error line."""
    from ..config import ConfigError
    from ..data.motion import MocapError
    from .device import TrackingError

    return (TrackingError, MocapError, ConfigError, OSError, ValueError, KeyError)


def _fail(err: BaseException) -> int:
    text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    print(f"error: {text}", file=sys.stderr)
    return 2


def _check_numbers(args: argparse.Namespace) -> None:
    """Every number option in range, before anything loads (a ValueError line otherwise)."""
    at_least = {"threads": 1, "steps": 1, "dpi": 1, "stride": 1, "max_frames": 1, "start": 0, "tpose_frame": 0,
                "latency_frames": 0, "max_takes": 0, "overlap": 0}
    for name, low in at_least.items():
        value = getattr(args, name, None)
        if value is not None and value < low:
            raise ValueError(f"--{name.replace('_', '-')} must be at least {low}, got {value}")
    for name in ("fps", "error_max"):
        value = getattr(args, name, None)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ValueError(f"--{name.replace('_', '-')} must be a positive number, got {value}")
    if getattr(args, "dpi", None) is not None and args.dpi > MAX_DPI:
        raise ValueError(f"--dpi {args.dpi} is beyond {MAX_DPI}")
    if getattr(args, "unit", None) is not None:
        from ..data.units import check_unit

        check_unit(args.unit)


def _threads(args: argparse.Namespace, default: int | None = None) -> None:
    count = getattr(args, "threads", None) or default
    if count:
        import torch

        torch.set_num_threads(count)


def _add_model(parser: argparse.ArgumentParser, required: bool = True) -> None:
    where = parser.add_mutually_exclusive_group(required=required)
    where.add_argument("--run", help="run folder (uses checkpoints/best.ckpt, else last.ckpt) or a shipped run's "
                       "name (had_default, agrol, ...: pretrained/)")
    where.add_argument("--ckpt", help="checkpoint file")
    parser.add_argument("--method", help="which of the run's methods (default: had, or the run's only network)")
    parser.add_argument("--threads", type=int, help="torch threads, at least 1 (default: torch's choice)")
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
    parser.add_argument("--asf", help="ASF skeleton of an .amc --from-mocap file (default: the one beside it)")
    parser.add_argument("--unit", help="length unit of a --from-mocap BVH (auto, m, cm, mm, in, cmu; default auto) "
                        "or of an --input file's positions (m, cm, mm, in; default m)")
    parser.add_argument("--quat-order", default="xyzw", choices=["xyzw", "wxyz"],
                        help="order of each quaternion's numbers in --input (default xyzw)")
    parser.add_argument("--fps", type=float, help="override the --from-mocap file's frame rate")
    parser.add_argument("--overlap", type=int, help="frames neighbouring offline windows share and are joined over, "
                        "so the take has no seam (default: a quarter of the window, 49 of 196; 0: the protocol's "
                        "back-to-back windows)")
    parser.add_argument("--join", choices=["blend", "inpaint"], help="how overlapping offline windows are joined: "
                        "blend = crossfade them, inpaint = sample each window conditioned on the previous one's last "
                        "--overlap frames (diffusion methods only; one window at a time). Default: blend")
    parser.add_argument("--arm-ik", action="store_true", help="put each wrist on its hand tracker (arm IK): the "
                        "network's hands miss the controllers by centimetres; the rest of the body is unchanged")


def _inputs(args: argparse.Namespace) -> list[str]:
    """Every file a command reads: no output may be one of them."""
    names = ("input", "from_mocap", "calibration", "smplh", "asf", "ckpt", "reconstruction")
    files = [getattr(args, n, None) for n in names] + list(getattr(args, "mapping", None) or [])
    if getattr(args, "run", None):
        from ..inference.checkpoints import resolve_run

        files += [str(p) for p in (resolve_run(args.run) / "checkpoints").glob("*.ckpt")]
    return [f for f in files if f]


def _reader_options(args: argparse.Namespace):
    from ..data.cache import ReaderOptions

    extra = {}
    if args.unit is not None:
        if "unit" not in getattr(ReaderOptions, "__dataclass_fields__", {}):
            raise ValueError("--unit needs a data package whose ReaderOptions has a unit")
        extra["unit"] = args.unit
    return ReaderOptions(fps=args.fps, smplh_model=args.smplh, mappings=args.mapping or [], **extra)


def _tracking(args: argparse.Namespace, module, stream: bool = False):
    """The take to reconstruct (and its truth, from mocap); warnings printed. The file's numbers go
    through the Python API's own path (``api.tracking_from_arrays``); with ``stream`` a CSV is
    read block by block instead (``tracking_stream``: the same checks and numbers, memory that
    does not grow with the take)."""
    from .api import tracking_from_arrays
    from .reconstruct import tracking_from_mocap
    from .tracking_io import read_tracking

    truth = None
    if args.from_mocap:
        if args.quat_order != "xyzw":
            raise ValueError("--quat-order is for an --input tracking file; a mocap file has no quaternions")
        tracking, truth = tracking_from_mocap(args.from_mocap, module.offsets.detach().double(), _reader_options(args),
                                              asf=args.asf)
    else:
        for flag in ("asf", "smplh", "fps"):
            if getattr(args, flag) is not None:
                raise ValueError(f"--{flag} is for --from-mocap; a tracking file is stamped in seconds")
        if stream and Path(args.input).suffix.lower() == ".csv" and Path(args.input).is_file():
            from .device import load_calibration
            from .tracking_stream import StreamedTracking, csv_blocks

            calibration = load_calibration(args.calibration) if args.calibration else None
            tracking = StreamedTracking(csv_blocks(args.input, args.unit, args.quat_order), str(args.input),
                                        args.convention, args.fill_gaps, calibration, args.tpose_frame,
                                        quat_order=args.quat_order, unit=args.unit)
            return _warned(tracking, module), truth
        raw = read_tracking(args.input)
        tracking = tracking_from_arrays(raw.time, raw.positions, raw.quaternions, args.convention, args.fill_gaps,
                                        args.calibration, args.tpose_frame, source=raw.source, unit=args.unit,
                                        quat_order=args.quat_order)
    return _warned(tracking, module), truth


def _overlap(args: argparse.Namespace, module) -> int:
    """``--overlap`` checked against the model's window, before the input is read."""
    from .blend import check_overlap

    if args.online and args.overlap is not None:
        raise ValueError("--overlap is for the offline windows; --online gives each frame the window ending at it")
    return check_overlap(args.overlap, int(module.cfg.data.window))


def _join(args: argparse.Namespace, module):
    """``--join`` checked against the model (inpainting needs a diffusion method), before the input is read."""
    from ..inference import is_diffusion
    from .inpaint import check_join

    if args.online and args.join is not None:
        raise ValueError("--join is for the offline windows; --online gives each frame the window ending at it")
    return check_join(args.join, is_diffusion(module))


def _warned(tracking, module):
    """The take, its notes (repairs, a take shorter than a window) printed as warnings."""
    from .reconstruct import check_take

    for note in tracking.notes + check_take(tracking, int(module.cfg.data.window)):
        print(f"warning: {note}", file=sys.stderr)
    return tracking


def _reconstruct(args: argparse.Namespace) -> int:
    from ..stops import clean_stops

    with clean_stops("no output was written; its partial files are removed"):
        return _reconstruct_stoppable(args)


def _reconstruct_stoppable(args: argparse.Namespace) -> int:
    try:
        from .outputs import check_take_outputs

        _check_numbers(args)
        outputs = check_take_outputs(args.output, _inputs(args), force=args.force)
        _threads(args)
        from .model import load_trained
        from .reconstruct import reconstruct_to_files

        module = load_trained(args.run, args.ckpt, args.steps)
        overlap, join = _overlap(args, module), _join(args, module)
        tracking, truth = _tracking(args, module, stream=True)
        done = reconstruct_to_files(module, tracking, outputs, args.method, online=args.online, truth=truth,
                                    progress=True, overlap=overlap, arm_ik=args.arm_ik, join=join)
    except _faults() as err:
        return _fail(err)
    summary = f"{done.frames} frames ({done.frames / done.fps:.2f} s) by {done.method}"
    if done.mpjpe_cm is not None:
        summary += f", MPJPE {done.mpjpe_cm:.2f} cm against the mocap"
    print(summary + " -> " + ", ".join(str(p) for p in done.files))
    return 0


def _render(args: argparse.Namespace) -> int:
    from ..stops import clean_stops

    with clean_stops("the video being drawn is removed"):
        return _render_stoppable(args)


def _render_stoppable(args: argparse.Namespace) -> int:
    try:
        from .outputs import check_output_file, check_output_folder
        from .render import check_video_path

        _check_numbers(args)
        video = check_video_path(args.output)
        sources = {Path(f).resolve() for f in _inputs(args)}
        for path in [video] + ([Path(args.still)] if args.still else []):
            if path.resolve() in sources:
                raise ValueError(f"{path}: the output is an input: writing it would replace what is read")
            check_output_file(path)
        if args.still and Path(args.still).suffix.lower() != ".png":
            raise ValueError(f"{args.still}: --still writes a .png")
        check_output_folder(args.plots or video.parent, "plots")
        _threads(args)
        from .reconstruct import load_npz, reconstruct
        from .render import render_all

        if args.reconstruction:
            recon = load_npz(args.reconstruction)
        elif (args.run or args.ckpt) and (args.input or args.from_mocap):
            from .model import load_trained

            module = load_trained(args.run, args.ckpt, args.steps)
            overlap, join = _overlap(args, module), _join(args, module)
            tracking, truth = _tracking(args, module)
            recon = reconstruct(module, tracking, args.method, online=args.online, truth=truth, overlap=overlap,
                                arm_ik=args.arm_ik, join=join)
        else:
            return _fail(ValueError("give --reconstruction FILE.npz, or --run/--ckpt with --input/--from-mocap"))
        written = render_all(recon, video, args.plots, args.still, stride=args.stride, start=args.start,
                             max_frames=args.max_frames, error_max_cm=args.error_max, dpi=args.dpi, progress=True)
    except _faults() as err:
        return _fail(err)
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def _export(args: argparse.Namespace) -> int:
    try:
        from .outputs import check_output_folder

        _check_numbers(args)
        if Path(args.out).exists() and not Path(args.out).is_dir():
            raise ValueError(f"{args.out}: --out is a file; export writes a folder of .onnx files")
        check_output_folder(args.out, "ONNX files")
        _threads(args)
        from .model import load_trained
        from ..inference.onnx_export import TOLERANCE, export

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
    try:
        from .outputs import check_output_file

        _check_numbers(args)
        if args.out:
            for path in (Path(args.out), Path(args.out).with_suffix(".md")):
                if path.resolve() in {Path(f).resolve() for f in _inputs(args)}:
                    raise ValueError(f"{path}: the output is an input: writing it would replace what is read")
                check_output_file(path, "report")
        _threads(args, default=1)
        from .model import load_trained
        from ..inference import NoiseMode

        run = args.run if (args.run or args.ckpt) else str(DEFAULT_STREAM_RUN)
        module = load_trained(run, args.ckpt, args.steps)
        if args.input:
            from .stream_file import stream_file

            report = stream_file(module, args.input, args.method, NoiseMode(args.noise), args.convention,
                                 args.calibration, progress=True, backend=args.backend, arm_ik=args.arm_ik)
        else:
            if args.arm_ik:
                raise ValueError("--arm-ik: give --input (a split's online accuracy is the network's own)")
            from ..inference.model import run_cache
            from .online_eval import online_report

            # the run's own skeleton and normalisation, never the folder's (any folder can be scored)
            cache = run_cache(module, args.cache or module.cfg.data.cache_dir)
            report = online_report(module, cache, args.split, args.method, NoiseMode(args.noise),
                                   latency_frames=args.latency_frames, threads=args.threads or 1,
                                   max_takes=args.max_takes, progress=True, backend=args.backend)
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


def _demo(args: argparse.Namespace) -> int:
    from ..metrics.functional import METRIC_INFO

    try:
        _check_numbers(args)
        _threads(args, default=1)  # the model's part is small; a second thread beside other work only waits
        from .demo import next_steps, run_demo

        result = run_demo(args.out, args.run, args.mocap_root)
    except _faults() as err:
        return _fail(err)
    print(f"demo: {result.frames} frames of {result.source} in {result.seconds:.0f} s")
    if result.scores:
        print("  against the mocap: " + ", ".join(f"{METRIC_INFO[k].name} {result.scores[k]:.2f} {METRIC_INFO[k].unit}"
                                                 for k in ("mpjpe", "mpjre", "hand_pe", "jitter", "gt_jitter")))
        print("  with --arm-ik (wrists on the trackers): " +
              ", ".join(f"{METRIC_INFO[k].name} {result.scores_ik[k]:.2f} {METRIC_INFO[k].unit}"
                        for k in ("mpjpe", "hand_pe", "jitter")))
    else:
        print("  (no mocap data found: the example CSV was reconstructed, unscored)")
    print("wrote:")
    for path in result.files:
        print(f"  {path}")
    print("next:")
    for line in next_steps(result, args.run):
        print(f"  {line}")
    return 0


def register(commands: argparse._SubParsersAction) -> None:
    demo = commands.add_parser("demo", help="a minute's tour: reconstruct, score and draw the bundled example take")
    demo.add_argument("--run", default="had_default", help="run folder or shipped run's name (default had_default)")
    demo.add_argument("--out", default="runs/demo", help="output folder (default runs/demo)")
    demo.add_argument("--mocap-root", help="the mocap data (default: $HAD_MOCAP_ROOT or ../shared/data/mocap)")
    demo.add_argument("--threads", type=int, help="torch threads, at least 1 (default 1)")
    demo.set_defaults(func=_demo)

    rec = commands.add_parser("reconstruct", help="tracking file (or mocap) -> full-body BVH and/or .npz")
    _add_model(rec)
    _add_input(rec)
    rec.add_argument("--output", action="append", required=True, help=".bvh or .npz (repeatable; all are written or none)")
    rec.add_argument("--force", action="store_true", help="replace an existing output that had_lightning did not write")
    rec.set_defaults(func=_reconstruct)

    ren = commands.add_parser("render", help="video (.mp4 or .gif) and plots of a reconstruction")
    ren.add_argument("--reconstruction", help="a .npz written by reconstruct (else: --run/--ckpt and --input/--from-mocap)")
    _add_model(ren, required=False)
    _add_input(ren, required=False)
    ren.add_argument("--output", required=True, help="video file, .mp4 or .gif")
    ren.add_argument("--plots", help="folder for the PNG plots (default: beside the video)")
    ren.add_argument("--still", help="also write the middle frame as this PNG")
    ren.add_argument("--stride", type=int, default=2, help="take frames per video frame, at least 1 (default 2: 30 fps)")
    ren.add_argument("--start", type=int, default=0, help="first take frame")
    ren.add_argument("--max-frames", type=int, help="at most this many video frames, at least 1 (default: all)")
    ren.add_argument("--error-max", type=float, default=15.0, help="cm of joint error drawn full red (default 15)")
    ren.add_argument("--dpi", type=int, default=80, help=f"dots per inch of the video, 1 to {MAX_DPI} (default 80)")
    ren.set_defaults(func=_render)

    exp = commands.add_parser("export", help="ONNX of the denoisers and the unrolled sampler, plus the step recipe")
    _add_model(exp)
    exp.add_argument("--out", required=True, help="output folder")
    exp.add_argument("--no-check", action="store_true", help="skip the onnxruntime-vs-PyTorch check")
    exp.set_defaults(func=_export)

    stream = commands.add_parser("stream", help="online reconstruction measured on a split (accuracy, hand loss, latency) "
                                 "or replayed from a tracking file (--input)")
    _add_model(stream, required=False)
    stream.add_argument("--backend", default="auto", choices=["auto", "eager", "onnxruntime"],
                        help="what runs the networks live (default auto: ONNX Runtime where installed, else PyTorch)")
    stream.add_argument("--input", help="replay this tracking file (.csv, .json, .npz) frame by frame as a live stream")
    stream.add_argument("--convention", default="amass", choices=["amass", "unity"], help="coordinates of --input")
    stream.add_argument("--calibration", help="JSON of per-tracker rotation/offset fixes for --input")
    stream.add_argument("--arm-ik", action="store_true", help="with --input: put each wrist on its hand tracker")
    stream.add_argument("--cache", help="prepared dataset folder (default: the run's)")
    stream.add_argument("--split", default="test")
    stream.add_argument("--noise", default="fixed", choices=["fixed", "per_window"])
    stream.add_argument("--latency-frames", type=int, default=600, help="frames pushed for the latency numbers (0: none)")
    stream.add_argument("--max-takes", type=int, default=0, help="only the first takes of the split (0: all)")
    stream.add_argument("--out", help="write the report as JSON here (and .md beside it)")
    stream.set_defaults(func=_stream)
