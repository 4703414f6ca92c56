"""``reconstruct``: the example CSV to BVH and .npz, the mocap path against the protocol, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from apps_support import EXAMPLE_CSV, WINDOW, load_tiny, one_thread, tiny_run
from had_lightning.apps.reconstruct import load_npz, reconstruct, tracking_from_mocap
from had_lightning.apps.tracking_io import write_tracking
from had_lightning.cli import main as cli_main
from had_lightning.data.bvh import read_bvh
from had_lightning.data.dataset import MotionCache
from had_lightning.evaluation.loop import predict_sequences
from had_lightning.geometry import Joint


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, prepared_cache):
    return tiny_run(tmp_path_factory, prepared_cache)


@pytest.fixture(autouse=True)
def _one_thread():
    with one_thread():
        yield


def test_example_csv_to_bvh_and_npz(run_dir, tmp_path, capsys):
    bvh, npz = tmp_path / "salsa.bvh", tmp_path / "salsa.npz"
    assert cli_main(["reconstruct", "--run", str(run_dir), "--input", str(EXAMPLE_CSV), "--output", str(bvh),
                     "--output", str(npz)]) == 0
    assert "360 frames (6.00 s) by had" in capsys.readouterr().out
    source = read_bvh(bvh)
    assert source.num_frames == 360 and source.fps == 60.0
    recon = load_npz(npz)
    assert recon.positions.shape == (360, 22, 3) and recon.local_rotations.shape == (360, 22, 3, 3)
    with np.load(npz) as z:
        assert z["poses"].shape == (360, 66) and z["trans"].shape == (360, 3) and float(z["mocap_framerate"]) == 60
    # The head sits on the tracked head (the root translation is placed so).
    assert torch.allclose(recon.positions[:, Joint.head], recon.tracker_positions[:, 0], atol=1e-5)


def test_from_mocap_is_the_protocol_prediction(run_dir, prepared_cache):
    module = load_tiny(run_dir)
    cache = MotionCache(prepared_cache)
    entry = cache.takes("test")[0]
    tracking, truth = tracking_from_mocap(entry["source_file"], module.offsets.double())
    recon = reconstruct(module, tracking, truth=truth)
    features = cache.features(entry)
    assert recon.num_frames == features.num_frames
    assert torch.allclose(truth.positions, features.positions.double(), atol=1e-4)
    # The same input as the protocol's cached take, up to the cache's float32 rounding ...
    assert torch.allclose(tracking.sparse().float(), features.sparse, atol=1e-5)
    # ... so the same output wherever the sampler's noise does not hang on the input's last bit
    # (the protocol seeds each window's noise by its bytes; fixed noise shows the rest agrees).
    from had_lightning.apps.online import NoiseMode, sampler_predictor

    fixed = sampler_predictor(module, "had", NoiseMode.fixed)
    ours = predict_sequences(fixed, [type("S", (), {"sparse": tracking.sparse().float()})], window=WINDOW)[0]
    theirs = predict_sequences(fixed, [features], window=WINDOW)[0]
    assert torch.allclose(ours, theirs, atol=1e-3)
    assert torch.isfinite(recon.positions).all() and recon.errors_cm() is not None


def test_online_flag_reconstructs_causally(run_dir, tmp_path, capsys):
    out = tmp_path / "online.npz"
    assert cli_main(["reconstruct", "--run", str(run_dir), "--input", str(EXAMPLE_CSV), "--online", "--output", str(out)]) == 0
    assert load_npz(out).num_frames == 360


def _bad_csv(tmp_path, kind: str):
    tracking = np.genfromtxt(EXAMPLE_CSV, delimiter=",", names=True)
    names = tracking.dtype.names
    table = np.stack([tracking[n] for n in names], 1)  # (T, 22)
    path = tmp_path / f"{kind}.csv"
    if kind == "missing column":
        keep = [k for k, n in enumerate(names) if n != "right_hand_qz"]
        header = ",".join(names[k] for k in keep)
        np.savetxt(path, table[:, keep], delimiter=",", header=header, comments="", fmt="%.6f")
        return path
    if kind == "nan":
        table[100:130, names.index("right_hand_px")] = np.nan
    elif kind == "time backwards":
        table[50, 0] = table[48, 0]
    elif kind == "too short":
        table = table[:WINDOW]  # one window needs N + 1 frames
    elif kind == "non-unit":
        q = slice(names.index("head_qx"), names.index("head_qw") + 1)
        table[:, q] *= 1.05
    np.savetxt(path, table, delimiter=",", header=",".join(names), comments="", fmt="%.6f")
    return path


@pytest.mark.parametrize("kind,message", [
    ("missing column", "missing column(s) right_hand_qz"),
    ("nan", "right_hand is lost in 30 frame(s)"),
    ("time backwards", "time goes backwards at frame 50"),
    ("too short", f"is shorter than one window: this model needs at least {WINDOW + 1}"),
])
def test_bad_input_gives_one_error_line(run_dir, tmp_path, capsys, kind, message):
    path = _bad_csv(tmp_path, kind)
    assert cli_main(["reconstruct", "--run", str(run_dir), "--input", str(path), "--output", str(tmp_path / "x.bvh")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:") and message in err[0], err


def test_repairs_are_warnings(run_dir, tmp_path, capsys):
    path = _bad_csv(tmp_path, "non-unit")
    assert cli_main(["reconstruct", "--run", str(run_dir), "--input", str(path), "--output", str(tmp_path / "x.npz")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning: renormalised 361 quaternion(s)")
    gaps = _bad_csv(tmp_path, "nan")
    assert cli_main(["reconstruct", "--run", str(run_dir), "--input", str(gaps), "--fill-gaps",
                     "--output", str(tmp_path / "y.npz")]) == 0
    assert "held the last valid pose over 30 lost frame(s)" in capsys.readouterr().err


def test_unity_input_gives_the_same_body(run_dir, tmp_path):
    from had_lightning.apps.device import to_unity
    from had_lightning.apps.tracking_io import load_tracking

    module = load_tiny(run_dir)
    amass = load_tracking(EXAMPLE_CSV)
    pos, quat = to_unity(amass.positions, amass.rotations)
    path = tmp_path / "unity.json"
    write_tracking(path, amass.time.numpy(), pos.numpy(), quat.numpy())
    unity = load_tracking(path, convention="unity")
    assert torch.allclose(unity.positions, amass.positions, atol=1e-5)
    # Fixed noise (online): the body is a smooth function of the input, so ~1e-6 in is ~1e-6 out.
    a, u = reconstruct(module, amass, online=True), reconstruct(module, unity, online=True)
    assert float((a.positions - u.positions).abs().max()) < 1e-3
