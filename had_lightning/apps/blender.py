"""``python -m had_lightning blender TAKE.bvh [--out TAKE.blend]``: our BVH in Blender, no patch to apply.

Runs Blender (``--blender`` or ``blender`` on PATH) on ``blender_import.py``, the script that
imports the BVH with our axes and carries the fix Debian's Blender 3.4 importer needs. With
``--out`` Blender runs in the background and saves a ``.blend`` (which any Blender opens);
without it Blender opens with the take loaded. ``blender_script()`` is the script's path, for
running it yourself: ``blender --python SCRIPT -- take.bvh``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).with_name("blender_import.py")


def blender_script() -> Path:
    """The script to give Blender's ``--python`` (it imports a BVH; see its docstring)."""
    return SCRIPT


def blender_command(bvh: str | Path, out: str | Path | None = None, blender: str | None = None) -> list[str]:
    """The command line that opens (or, with ``out``, saves as .blend) ``bvh`` in Blender."""
    exe = blender or shutil.which("blender")
    if exe is None:
        raise FileNotFoundError("no blender on PATH (Debian: apt-get install blender; or pass --blender PATH)")
    background = ["-b", "--factory-startup"] if out is not None else []
    return [exe, *background, "--python", str(SCRIPT), "--", str(bvh), *([str(out)] if out is not None else [])]


def _blender(args: argparse.Namespace) -> int:
    bvh = Path(args.bvh)
    if not bvh.is_file():
        print(f"error: {bvh}: no such BVH file", file=sys.stderr)
        return 2
    if args.out is not None and Path(args.out).suffix != ".blend":
        print(f"error: --out {args.out}: must end in .blend", file=sys.stderr)
        return 2
    try:
        command = blender_command(bvh, args.out, args.blender)
    except FileNotFoundError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.print_command:
        print(" ".join(command))
        return 0
    run = subprocess.run(command, capture_output=args.out is not None, text=True)
    if run.returncode != 0 or (args.out is not None and not Path(args.out).is_file()):
        tail = (run.stderr or "").strip().splitlines()[-3:] if args.out is not None else []
        print(f"error: blender failed on {bvh} (exit {run.returncode}){': ' + ' | '.join(tail) if tail else ''}",
              file=sys.stderr)
        return 1
    if args.out is not None:
        print(f"wrote {args.out}")
    return 0


def register(commands: argparse._SubParsersAction) -> None:
    cmd = commands.add_parser("blender", help="open a BVH of ours in Blender (or save it as .blend), "
                                              "with the fix Debian's Blender 3.4 importer needs")
    cmd.add_argument("bvh", help="a BVH written by reconstruct or render")
    cmd.add_argument("--out", help="save a .blend here instead of opening Blender (runs in the background)")
    cmd.add_argument("--blender", help="the Blender executable (default: blender on PATH)")
    cmd.add_argument("--print-command", action="store_true", help="print the Blender command line and exit")
    cmd.set_defaults(func=_blender)
