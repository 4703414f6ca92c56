"""``input_frame`` (configs/remedy/floor.yaml): every network may see the trackers on the floor
around the head instead of in the room.

Checked where it acts: the transform on a real take (the head's horizontal position taken from
every tracker's, nothing else touched), and each of the four methods' networks, tiny, on real
bundled windows: with ``floor`` a take moved along the floor gives the same output, with the
protocol's ``world`` it does not, so a network that ignored the switch fails here.
"""

from __future__ import annotations

import pytest
import torch

from had_lightning.config import load_config
from had_lightning.data.dataset import MotionCache
from had_lightning.data.features import HORIZONTAL_AXES, SPARSE_POSITION, shifted
from had_lightning.geometry import TRACKERS
from had_lightning.inference.networks import build_networks
from had_lightning.models.input_frame import InputFrame, floor_relative

pytestmark = pytest.mark.usefixtures("one_thread")  # conftest.py

WINDOW = 12
TINY = [f"data.window={WINDOW}", "han.latent_dim=16", "han.ife_blocks=1", "han.hmr_dim=8", "han.tfp_scales=[2]",
        "agrol.latent_dim=16", "agrol.num_blocks=1", "avatarposer.embed_dim=16", "avatarposer.num_heads=2",
        "avatarposer.ffn_dim=32", "avatarposer.num_layers=1", "avatarposer.window=6", "avatarposer.head_hidden=16"]
FLOOR = ["han.input_frame=floor", "agrol.input_frame=floor", "avatarposer.input_frame=floor"]


def trackers(cond: torch.Tensor) -> torch.Tensor:
    return cond[..., SPARSE_POSITION].unflatten(-1, (len(TRACKERS), 3))  # (..., 3, xyz)


@pytest.fixture(scope="module")
def take(prepared_cache):
    return MotionCache(prepared_cache).split_features("test")[0]


def test_floor_relative_takes_the_heads_floor_position_from_every_tracker(take):
    cond = take.sparse[: 3 * WINDOW]
    before = cond.clone()
    out = floor_relative(cond)
    world, seen = trackers(cond), trackers(out)
    head = world[..., 0:1, HORIZONTAL_AXES]
    assert torch.equal(seen[..., 0, HORIZONTAL_AXES], torch.zeros_like(seen[..., 0, HORIZONTAL_AXES]))
    assert torch.allclose(seen[..., 1:, HORIZONTAL_AXES], world[..., 1:, HORIZONTAL_AXES] - head)
    assert torch.equal(seen[..., 2], world[..., 2])  # heights (Z-up) kept
    others = torch.ones(cond.shape[-1], dtype=torch.bool)
    others[SPARSE_POSITION] = False
    assert torch.equal(out[..., others], cond[..., others])  # orientations and both velocities
    assert world[..., 1:, HORIZONTAL_AXES].abs().max() > 0.1 and torch.equal(cond, before)  # a copy
    # a whole take moved along the floor: the same rows
    assert torch.allclose(floor_relative(shifted(take, 4.0).sparse[: 3 * WINDOW]), out, atol=1e-5)


@pytest.mark.parametrize("method", ["had", "agrol", "agrol_mlp", "avatarposer"])
def test_each_network_sees_a_moved_take_the_same_only_on_the_floor(take, method):
    here = take.sparse[None, :WINDOW]  # (1, N, 54) real rows
    there = shifted(take, 3.0).sparse[None, :WINDOW]
    x_t = torch.randn(1, WINDOW, 132, generator=torch.Generator().manual_seed(0))
    t = torch.tensor([500])
    outputs = {}
    for frame in ("world", "floor"):
        cfg = load_config([], [f"method={method}", *TINY, *(FLOOR if frame == "floor" else [])])
        torch.manual_seed(0)
        nets = build_networks(cfg)
        net = next(iter(nets.values()))
        assert net.config.input_frame is InputFrame(frame)
        net.eval()
        with torch.no_grad():
            call = (lambda c: net(x_t, t, c)) if method in ("had", "agrol") else net
            out = [call(c) for c in (here, there)]
        outputs[frame] = [o.final if hasattr(o, "final") else o for o in out]
    home, away = outputs["floor"]
    assert torch.allclose(home, away, atol=1e-5)  # moved 3 m: the same input, the same answer
    home, away = outputs["world"]
    assert (home - away).abs().max() > 1e-3  # the room's frame: the network sees the move


def test_the_onnx_export_carries_the_floor_frame(take, tmp_path):
    """The switch lives inside the network, so an exported denoiser applies it too."""
    pytest.importorskip("onnxruntime")
    from had_lightning.inference.onnx_export import TOLERANCE, X0Denoiser, _ort_diff, export_denoiser

    cfg = load_config([], ["method=agrol", *TINY, *FLOOR])
    torch.manual_seed(0)
    net = build_networks(cfg)["agrol"].eval()
    path = export_denoiser(net, WINDOW, tmp_path / "agrol.onnx")
    moved = shifted(take, 3.0).sparse[None, :WINDOW]
    feeds = {"x_t": torch.randn(1, WINDOW, 132, generator=torch.Generator().manual_seed(1)), "t": torch.tensor([500]),
             "cond": moved}
    assert _ort_diff(path, X0Denoiser(net).eval(), feeds) < TOLERANCE
    with torch.no_grad():  # and what it runs is the floor's answer, the same as for the unmoved take
        here = net(feeds["x_t"], feeds["t"], take.sparse[None, :WINDOW])
    assert _ort_diff(path, lambda *a: here, feeds) < TOLERANCE
