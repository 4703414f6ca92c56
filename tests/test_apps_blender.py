"""Our BVH in Blender: imported by Blender's own importer (background mode), the joints where ours are.

Skipped where ``blender`` is not on PATH (Debian: ``apt-get install -y blender``).
"""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
import torch

from apps_support import EXAMPLE_CSV, one_thread
from had_lightning.apps.reconstruct import write_outputs
from had_lightning.apps.tracking_io import read_tracking
from had_lightning.apps.blender import blender_script
from had_lightning.cli import main as cli_main
from had_lightning.geometry import JOINT_NAMES, forward_kinematics

BLENDER = shutil.which("blender")
FRAMES = (0, 37, 119)  # 0-based take frames compared

#: Run inside Blender: import with the script we ship (``apps/blender_import.py``: the README's
#: axes and the fix Debian's Blender 3.4 needs, no patch of the test's own), then print each
#: joint's world position (its bone's head) at the asked frames as JSON.
SCRIPT = """
import bpy, json, sys
sys.path.insert(0, sys.argv[-3])
import blender_import
bpy.ops.wm.read_factory_settings(use_empty=True)
arm = blender_import.import_bvh(sys.argv[-2])
out = {"fps": bpy.context.scene.render.fps, "frames": {}}
for f in json.loads(sys.argv[-1]):
    bpy.context.scene.frame_set(f + 1)
    out["frames"][f] = {b.name: list(arm.matrix_world @ b.head) for b in arm.pose.bones}
print("JOINTS " + json.dumps(out))
"""


@pytest.mark.skipif(BLENDER is None, reason="blender is not installed (apt-get install -y blender)")
def test_blender_imports_our_bvh_with_the_joints_where_ours_are(tmp_path):
    import had_lightning

    raw = read_tracking(EXAMPLE_CSV)
    with one_thread():
        recon = had_lightning.reconstruct(raw.time[:121], raw.positions[:121], raw.quaternions[:121],
                                          model="had_default")
    [path] = write_outputs(recon, [tmp_path / "take.bvh"])
    ours = recon.positions  # (T, 22, 3) Z-up metres: what the .npz holds
    fk = forward_kinematics(recon.local_rotations, recon.offsets, recon.root_translation).positions
    assert float((fk - ours).abs().max()) < 1e-9  # the BVH's channels make exactly these joints

    run = subprocess.run([BLENDER, "-b", "--factory-startup", "--python-expr", SCRIPT, "--", str(blender_script().parent),
                          str(path), json.dumps(list(FRAMES))], capture_output=True, text=True, timeout=300)
    line = next((l for l in run.stdout.splitlines() if l.startswith("JOINTS ")), None)
    assert line is not None, run.stdout[-2000:] + run.stderr[-2000:]
    result = json.loads(line[len("JOINTS "):])
    assert result["fps"] == 60
    for f in FRAMES:
        theirs = result["frames"][str(f)]
        assert set(JOINT_NAMES) <= set(theirs)
        got = torch.tensor([theirs[name] for name in JOINT_NAMES], dtype=torch.float64)
        assert float((got - ours[f]).norm(dim=-1).max()) < 1e-3, f  # < 1 mm, every joint
    # The frames differ (the motion is imported, not just the rest pose).
    assert float((ours[FRAMES[0]] - ours[FRAMES[-1]]).norm(dim=-1).max()) > 0.05


@pytest.mark.skipif(BLENDER is None, reason="blender is not installed (apt-get install -y blender)")
def test_the_blender_command_saves_a_blend_that_blender_opens(tmp_path, capsys):
    """``blender TAKE.bvh --out TAKE.blend``: Blender run for the user, a .blend with the armature."""
    import had_lightning

    raw = read_tracking(EXAMPLE_CSV)
    with one_thread():
        recon = had_lightning.reconstruct(raw.time[:61], raw.positions[:61], raw.quaternions[:61], model="had_default")
    [bvh] = write_outputs(recon, [tmp_path / "take.bvh"])
    blend = tmp_path / "take.blend"
    assert cli_main(["blender", str(bvh), "--out", str(blend)]) == 0
    assert blend.is_file() and "wrote" in capsys.readouterr().out
    check = ("import bpy; arm = [o for o in bpy.data.objects if o.type == 'ARMATURE'][0]; "
             "print('BONES', len(arm.pose.bones), bpy.context.scene.frame_end)")
    run = subprocess.run([BLENDER, "-b", str(blend), "--python-expr", check], capture_output=True, text=True,
                         timeout=300)
    line = next(l for l in run.stdout.splitlines() if l.startswith("BONES"))
    assert line.split()[1] == str(len(JOINT_NAMES)) and int(line.split()[2]) >= 60, line
    assert cli_main(["blender", str(tmp_path / "missing.bvh")]) == 2
    assert cli_main(["blender", str(bvh), "--out", str(tmp_path / "x.fbx")]) == 2
