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
from had_lightning.geometry import JOINT_NAMES, forward_kinematics

BLENDER = shutil.which("blender")
FRAMES = (0, 37, 119)  # 0-based take frames compared

#: Run inside Blender: import with the defaults the README gives (scale 1, forward -Z, up Y),
#: then print each joint's world position (its bone's head) at the asked frames as JSON.
SCRIPT = """
import builtins, bpy, json, sys
import io_anim_bvh.import_bvh as importer
# Debian's Blender 3.4 runs its importer on Python 3.11, where open(..., 'rU') is gone: drop the 'U'.
importer.open = lambda file, mode='r', *a, **k: builtins.open(file, mode.replace('U', ''), *a, **k)
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_anim.bvh(filepath=sys.argv[-2], global_scale=1.0, axis_forward='-Z', axis_up='Y',
                        frame_start=1, use_fps_scale=False, update_scene_fps=True, rotate_mode='NATIVE')
arm = next(o for o in bpy.context.scene.objects if o.type == 'ARMATURE')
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

    run = subprocess.run([BLENDER, "-b", "--factory-startup", "--python-expr", SCRIPT, "--", str(path),
                          json.dumps(list(FRAMES))], capture_output=True, text=True, timeout=300)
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
