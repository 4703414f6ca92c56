"""The apps' faults: each one ``error: ...`` line naming the file or option, exit 2, nothing written.

One parametrised test over every case (``CASES``), and the all-or-nothing write of two outputs.
The model is the shipped ``pretrained/had_default``; most cases stop before it is loaded.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from apps_support import EXAMPLE_CSV, REPO, one_thread
from had_lightning.apps.tracking_io import read_tracking, write_tracking
from had_lightning.cli import main as cli_main

RUN = str(REPO / "pretrained" / "had_default")


def read_only_folder(tmp: Path) -> Path:
    """A folder no file can be made in: chmod 555, or (as root, whom modes do not stop) sysfs."""
    if os.geteuid() == 0:
        return Path("/sys/kernel")
    folder = tmp / "read_only"
    folder.mkdir()
    folder.chmod(0o555)
    return folder


def tracking_npz(tmp: Path, edit=None, name: str = "take.npz", frames: int = 240) -> Path:
    """The example take's first ``frames`` (more than one window of the default model) as an ``.npz``."""
    raw = read_tracking(EXAMPLE_CSV)
    arrays = {"time": raw.time[:frames], "positions": raw.positions[:frames], "quaternions": raw.quaternions[:frames]}
    if edit:
        edit(arrays)
    path = tmp / name
    np.savez(path, **arrays)
    return path


def _far(a):
    a["positions"][10, 1, 0] = 1e300


def _text(a):
    a["positions"] = np.full(a["positions"].shape, "x")


def _npy_as_npz(tmp: Path) -> Path:
    path = tmp / "array.npz"
    with open(path, "wb") as f:
        np.save(f, np.zeros((60, 3, 3)))
    return path


def _zero_calibration(tmp: Path) -> Path:
    path = tmp / "calibration.json"
    path.write_text(json.dumps({"left_hand": {"rotation": [0, 0, 0, 0]}}))
    return path


def _foreign(tmp: Path) -> Path:
    path = tmp / "mine.npz"
    np.savez(path, data=np.arange(3))
    return path


def _amc_alone(tmp: Path, mocap_root: Path) -> Path:
    amc = next((mocap_root / "cmu" / "asfamc").rglob("*.amc"))
    path = tmp / "alone_01.amc"
    shutil.copyfile(amc, path)
    return path


# (id, argv builder (tmp, mocap_root) -> (argv, files that must be left as they were / not made), message)
def _cases():
    rec = ["reconstruct", "--run", RUN, "--input", str(EXAMPLE_CSV)]
    ren = ["render", "--run", RUN, "--input", str(EXAMPLE_CSV)]
    exp = ["export", "--run", RUN]
    stream = ["stream", "--run", RUN, "--input", str(EXAMPLE_CSV)]
    return [
        ("reconstruct read-only folder", lambda t, m: (rec + ["--output", str(read_only_folder(t) / "x.npz")], []),
         "cannot write the output into"),
        ("render read-only folder", lambda t, m: (ren + ["--output", str(read_only_folder(t) / "x.gif")], []),
         "cannot write the output into"),
        ("export read-only folder", lambda t, m: (exp + ["--out", str(read_only_folder(t) / "onnx")], []),
         "cannot write the ONNX files into"),
        ("stream read-only folder", lambda t, m: (stream + ["--out", str(read_only_folder(t) / "s.json")], []),
         "cannot write the report into"),
        ("export --out onto a file", lambda t, m: (exp + ["--out", str(EXAMPLE_CSV)], [EXAMPLE_CSV]),
         "--out is a file"),
        ("reconstruct --threads -2", lambda t, m: (rec + ["--threads", "-2", "--output", str(t / "x.npz")], [t / "x.npz"]),
         "--threads must be at least 1, got -2"),
        *[(f"render {option} {value}", _render_with(ren, option, value), f"{option} must be at least 1, got {value}")
          for option, value in (("--threads", "-2"), ("--dpi", "0"), ("--stride", "0"), ("--max-frames", "0"))],
        ("export --threads -2", lambda t, m: (exp + ["--threads", "-2", "--out", str(t / "onnx")], [t / "onnx"]),
         "--threads must be at least 1, got -2"),
        ("stream --threads -2", lambda t, m: (stream + ["--threads", "-2"], []), "--threads must be at least 1, got -2"),
        ("render .avi", lambda t, m: (ren + ["--output", str(t / "x.avi")], [t / "x.avi"]), "use .mp4 or .gif"),
        ("an .npy renamed .npz", lambda t, m: (["reconstruct", "--run", RUN, "--input", str(_npy_as_npz(t)),
                                                 "--output", str(t / "x.bvh")], [t / "x.bvh"]),
         "is a single .npy array, not an .npz archive"),
        ("render an .npy renamed .npz", lambda t, m: (["render", "--reconstruction", str(_npy_as_npz(t)),
                                                        "--output", str(t / "x.gif")], [t / "x.gif"]),
         "is a single .npy array, not an .npz archive"),
        ("non-numeric tracking npz", lambda t, m: (["reconstruct", "--run", RUN, "--input", str(tracking_npz(t, _text)),
                                                     "--output", str(t / "x.bvh")], [t / "x.bvh"]),
         "array 'positions' holds <U1 values, not numbers"),
        ("tracker at 1e300 m", lambda t, m: (["reconstruct", "--run", RUN, "--input", str(tracking_npz(t, _far)),
                                               "--output", str(t / "x.bvh")], [t / "x.bvh"]),
         "frame 10: left_hand position 1e+300 is beyond +-1000 m"),
        ("stream a tracker at 1e300 m", lambda t, m: (["stream", "--run", RUN, "--input", str(tracking_npz(t, _far))], []),
         "frame 10: left_hand position 1e+300 is beyond +-1000 m"),
        ("calibration with a zero quaternion", lambda t, m: (rec + ["--calibration", str(_zero_calibration(t)),
                                                                     "--output", str(t / "x.bvh")], [t / "x.bvh"]),
         "left_hand: rotation [0.0, 0.0, 0.0, 0.0] has length 0"),
        ("output is the --input", lambda t, m: (["reconstruct", "--run", RUN, "--input", str(tracking_npz(t)),
                                                  "--output", str(t / "take.npz")], [t / "take.npz"]),
         "the output is an input"),
        ("output is the --from-mocap file", lambda t, m: (
            ["reconstruct", "--run", RUN, "--from-mocap", str(_copy_bvh(t, m)), "--output", str(t / "take.bvh")],
            [t / "take.bvh"]), "the output is an input"),
        ("output is not ours", lambda t, m: (rec + ["--output", str(_foreign(t))], [t / "mine.npz"]),
         "exists and was not written by had_lightning; pass --force"),
        ("output is a folder", lambda t, m: (rec + ["--output", str(_folder(t, "out.npz"))], []), "is a folder, not a file"),
        ("an .amc without its .asf", lambda t, m: (["reconstruct", "--run", RUN, "--from-mocap", str(_amc_alone(t, m)),
                                                     "--output", str(t / "x.bvh")], [t / "x.bvh"]),
         "pass --asf FILE.asf"),
        ("--unit that does not exist", lambda t, m: (["reconstruct", "--run", RUN, "--from-mocap", str(_copy_bvh(t, m)),
                                                       "--unit", "furlong", "--output", str(t / "x.bvh")], [t / "x.bvh"]),
         "unknown unit 'furlong'"),
        ("--from-mocap BVH with a value of 1e308", lambda t, m: (
            ["reconstruct", "--run", RUN, "--from-mocap", str(_huge_bvh(t, m)), "--output", str(t / "x.npz")],
            [t / "x.npz"]), "1e+308"),
        ("--unit that contradicts the body", lambda t, m: (
            ["reconstruct", "--run", RUN, "--from-mocap", str(_copy_bvh(t, m)), "--unit", "m", "--output", str(t / "x.npz")],
            [t / "x.npz"]), "assumed metres (--unit m): the body comes out 157 m tall"),
        # --unit now reads a tracking file in that unit (issue #24): a metre file read as cm is no person.
        ("--unit on a metre tracking file", lambda t, m: (rec + ["--unit", "cm", "--output", str(t / "x.bvh")],
                                                          [t / "x.bvh"]), "the positions look like metres: pass --unit m"),
        ("--quat-order on a mocap file", lambda t, m: (["reconstruct", "--run", RUN, "--from-mocap", str(_copy_bvh(t, m)),
                                                        "--quat-order", "wxyz", "--output", str(t / "x.bvh")], [t / "x.bvh"]),
         "--quat-order is for an --input tracking file"),
    ]


def _render_with(render: list[str], option: str, value: str):
    return lambda t, m: (render + [option, value, "--output", str(t / "x.gif")], [t / "x.gif"])


def _copy_bvh(tmp: Path, mocap_root: Path) -> Path:
    path = tmp / "take.bvh"
    shutil.copyfile(mocap_root / "cmu" / "bvh" / "daz" / "salsa" / "05.bvh", path)
    return path


def _huge_bvh(tmp: Path, mocap_root: Path) -> Path:
    lines = _copy_bvh(tmp, mocap_root).read_text().split("\n")
    first = next(k for k, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    row = lines[first + 4].split()
    row[4] = "1e308"
    lines[first + 4] = " ".join(row)
    (tmp / "take.bvh").write_text("\n".join(lines))
    return tmp / "take.bvh"


def _folder(tmp: Path, name: str) -> Path:
    (tmp / name).mkdir()
    return tmp / name


CASES = _cases()


def _snapshot(paths: list[Path]) -> dict[Path, bytes | None]:
    return {p: (p.read_bytes() if p.is_file() else ("dir" if p.is_dir() else None)) for p in paths}


@pytest.mark.parametrize("build,message", [(c[1], c[2]) for c in CASES], ids=[c[0] for c in CASES])
def test_fault_is_one_error_line_and_nothing_written(build, message, tmp_path, mocap_root, capsys):
    argv, untouched = build(tmp_path, mocap_root)
    before = _snapshot(untouched)
    listing = sorted(p.name for p in tmp_path.iterdir())
    with one_thread():
        code = cli_main(argv)
    captured = capsys.readouterr()
    lines = [l for l in captured.err.strip().splitlines() if l]
    assert code == 2, captured
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines
    assert _snapshot(untouched) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == listing  # nothing new, nothing half-written


def test_two_outputs_are_written_both_or_neither(tmp_path, monkeypatch, capsys):
    from had_lightning.apps import outputs

    keep = tmp_path / "old.bvh"
    assert cli_main(["reconstruct", "--run", RUN, "--threads", "1", "--input", str(tracking_npz(tmp_path)),
                     "--output", str(keep)]) == 0
    first = keep.read_bytes()

    def broken(self, temp):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(outputs._NpzWriter, "close", broken)
    capsys.readouterr()
    assert cli_main(["reconstruct", "--run", RUN, "--threads", "1", "--input", str(tracking_npz(tmp_path)),
                     "--output", str(keep), "--output", str(tmp_path / "new.npz")]) == 2
    assert capsys.readouterr().err.strip() == "error: [Errno 28] No space left on device"
    assert keep.read_bytes() == first  # the earlier file is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.bvh", "take.npz"]  # no new.npz, no temporaries
