"""The BVH writer: Euler decomposition, and a written take read back by the package's own reader."""

from __future__ import annotations

import numpy as np
import torch

from had_lightning.apps.bvh_writer import JOINT_CHANNELS, matrix_to_euler_zxy, write_bvh
from had_lightning.data.bvh import guess_unit_scale, read_bvh
from had_lightning.data.cache import ReaderOptions, convert_file
from had_lightning.data.dataset import MotionCache
from had_lightning.data.infer_mapping import detect_mapping
from had_lightning.geometry import JOINT_NAMES, axis_angle_to_matrix, euler_to_matrix, forward_kinematics, rot6d_to_matrix


def test_euler_zxy_inverts_euler_to_matrix():
    gen = torch.Generator().manual_seed(0)
    rotations = axis_angle_to_matrix(torch.randn(2000, 3, generator=gen, dtype=torch.float64) * 2)
    assert JOINT_CHANNELS == "Zrotation Xrotation Yrotation"
    back = euler_to_matrix(matrix_to_euler_zxy(rotations), "ZXY")
    assert torch.allclose(back, rotations, atol=1e-10)
    # Gimbal lock (x = +-90 deg): only z +- y is defined, the matrix still comes back.
    locked = euler_to_matrix(torch.tensor([[30.0, 90.0, 20.0], [-50.0, -90.0, 75.0]], dtype=torch.float64), "ZXY")
    assert torch.allclose(euler_to_matrix(matrix_to_euler_zxy(locked), "ZXY"), locked, atol=1e-10)


def test_written_bvh_reads_back_to_the_same_joint_positions(prepared_cache, tmp_path):
    cache = MotionCache(prepared_cache)
    entry = cache.takes("test")[0]
    with np.load(prepared_cache / entry["file"]) as z:
        rotations = rot6d_to_matrix(torch.from_numpy(z["local_rot6d"]).double())[:240]
        translation = torch.from_numpy(z["root_translation"]).double()[:240]
    offsets = cache.offsets
    path = write_bvh(tmp_path / "take.bvh", rotations, translation, offsets)

    source = read_bvh(path)
    assert source.fps == 60.0 and source.num_frames == 240 and source.up_axis == "y"
    assert guess_unit_scale(source.skeleton.offsets, source.skeleton.parents) == 1.0  # metres, at Blender's scale 1
    assert detect_mapping(source).name == "amass"  # the identity on JOINT_NAMES: `data prepare` reads it as is
    assert sorted(n for n in source.skeleton.names if not n.endswith("_end")) == sorted(JOINT_NAMES)

    motion = convert_file(path, ReaderOptions())  # the converter's whole path: retarget, 60 fps
    assert motion.num_frames == 240
    want = forward_kinematics(rotations, offsets, translation).positions
    got = forward_kinematics(torch.from_numpy(motion.local_rotations), torch.from_numpy(motion.offsets),
                             torch.from_numpy(motion.root_translation)).positions
    assert float((want - got).norm(dim=-1).max()) < 1e-3  # < 1 mm everywhere
    assert torch.allclose(torch.from_numpy(motion.offsets)[1:], offsets[1:], atol=1e-6)
