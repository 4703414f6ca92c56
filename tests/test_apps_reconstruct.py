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
        assert z["poses"].shape == (360, 156) and z["trans"].shape == (360, 3) and float(z["mocap_framerate"]) == 60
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
    from had_lightning.inference import NoiseMode, predictor

    fixed = predictor(module, "had", noise=NoiseMode.fixed)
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
    elif kind == "one frame":
        table = table[:1]  # one pose needs two frames (the first has no velocity)
    elif kind == "short":
        table = table[:WINDOW // 2]  # less than one window: padded at the front
    elif kind == "non-unit":
        q = slice(names.index("head_qx"), names.index("head_qw") + 1)
        table[:, q] *= 1.05
    np.savetxt(path, table, delimiter=",", header=",".join(names), comments="", fmt="%.6f")
    return path


@pytest.mark.parametrize("kind,message", [
    ("missing column", "missing column(s) right_hand_qz"),
    ("nan", "right_hand is lost in 30 frame(s)"),
    ("time backwards", "time goes backwards at frame 50"),
    ("one frame", "1 frame(s) at 60 fps: a reconstruction needs at least 2"),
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


def test_a_take_shorter_than_one_window_is_padded_as_the_protocol_pads_it(run_dir, tmp_path, capsys):
    from had_lightning.apps.tracking_io import load_tracking
    from had_lightning.evaluation.loop import make_windows

    path = _bad_csv(tmp_path, "short")
    out = tmp_path / "short.npz"
    assert cli_main(["reconstruct", "--run", str(run_dir), "--input", str(path), "--output", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning:") and "shorter than one window" in err[0], err
    recon = load_npz(out)
    assert recon.num_frames == WINDOW // 2 - 1
    # The poses are the protocol's: one window front-padded with the first input row.
    module = load_tiny(run_dir)
    tracking = load_tracking(path)
    [window] = make_windows(tracking.num_frames - 1, WINDOW)
    assert window.start == -(WINDOW - (WINDOW // 2 - 1))
    rot6d = predict_sequences(module.predictor("had"), [type("S", (), {"sparse": tracking.sparse().float()})],
                              window=WINDOW)[0]
    from had_lightning.apps.model import pose_from_rot6d

    _, _, positions = pose_from_rot6d(rot6d.double(), module.offsets.double(), tracking.positions[1:, 0])
    assert torch.allclose(recon.positions, positions.float().double(), atol=1e-5)


def _cached_take(module, prepared_cache):
    """The first test take's trackers and truth exactly as the protocol's cache computes them."""
    from had_lightning.apps.online_eval import split_takes
    from had_lightning.apps.reconstruct import Truth
    from had_lightning.apps.tracking_io import Tracking
    from had_lightning.geometry import rot6d_to_matrix

    take = split_takes(MotionCache(prepared_cache), "test")[0]
    frames = take.positions.shape[0]
    tracking = Tracking(time=torch.arange(frames, dtype=torch.float64) / 60, positions=take.positions,
                        rotations=take.rotations, source=take.name)
    truth = Truth(local_rotations=rot6d_to_matrix(take.features.rot6d.double().unflatten(-1, (22, 6))),
                  positions=take.features.positions.double())
    return take, tracking, truth


def test_reconstruct_is_evaluate_on_the_same_take_and_seed(run_dir, prepared_cache):
    from had_lightning.evaluation import evaluate, head_aligned_positions
    from had_lightning.metrics import protocol_metrics

    module = load_tiny(run_dir)
    take, tracking, truth = _cached_take(module, prepared_cache)
    features, offsets = take.features, MotionCache(prepared_cache).offsets.double()
    # Chunks of 3 windows: the take goes through many chunks, as a long one does. overlap=0: the
    # protocol's back-to-back windows (the apps' default crossfades overlapping ones: test_apps_seamless).
    recon = reconstruct(module, tracking, "had", truth=truth, batch_size=3, overlap=0)
    assert torch.equal(tracking.sparse().float(), features.sparse)  # the same input bytes, so the same seeds
    # evaluate's own steps: its windows, its per-window seeds, FK, the body on the true head.
    rot6d = predict_sequences(module.predictor("had"), [features], window=WINDOW)[0]
    protocol = head_aligned_positions(rot6d.double().unflatten(-1, (22, 6)), offsets, features.positions.double()[:, Joint.head])
    assert recon.positions.shape == protocol.shape
    # Equal up to float32 sums over other batch shapes (~1e-6 m); another seed or window would be centimetres.
    assert float((recon.positions - protocol).abs().max()) < 1e-5
    # ... and evaluate's numbers from reconstruct's positions (MPJRE reads the raw 6D, which a body does not keep).
    result = evaluate(module.predictor("had"), [features], offsets, window=WINDOW).mean
    from had_lightning.geometry import matrix_to_rot6d

    ours = protocol_metrics(recon.positions, features.positions.double(), matrix_to_rot6d(recon.local_rotations),
                            features.rot6d.double())
    for key in ("mpjpe", "hand_pe", "upper_pe", "lower_pe", "root_pe", "mpjve", "jitter"):
        assert abs(ours[key] - result[key]) < 1e-4 * max(1.0, abs(result[key])), key


def test_online_reconstruction_is_causal(run_dir, prepared_cache):
    from had_lightning.apps.online import online_predictions, stream_sparse
    from had_lightning.inference import NoiseMode, predictor
    from had_lightning.apps.tracking_io import Tracking

    module = load_tiny(run_dir)
    _, tracking, _ = _cached_take(module, prepared_cache)
    keep = 130
    short = Tracking(tracking.time[:keep], tracking.positions[:keep].clone(), tracking.rotations[:keep], source="take")
    first = reconstruct(module, short, "had", online=True, batch_size=16)
    # The causal reconstructor's own numbers (what `stream` pushes), computed at once.
    rows = stream_sparse(short.positions, short.rotations)
    rot6d = online_predictions(predictor(module, "had", noise=NoiseMode.fixed), rows, WINDOW, 16)[1:]
    from had_lightning.apps.model import pose_from_rot6d

    _, _, joints = pose_from_rot6d(rot6d, module.offsets.double(), short.positions[1:, 0])
    assert float((first.positions - joints).abs().max()) < 1e-5  # float32 batch shapes apart
    k = 70  # perturb every tracking frame after k: poses up to frame k must not move
    short.positions[k + 1 :] += torch.tensor([0.3, -0.2, 0.1], dtype=torch.float64)
    second = reconstruct(module, short, "had", online=True, batch_size=16)
    assert torch.equal(first.positions[:k], second.positions[:k])  # pose i is tracking frame i + 1
    assert not torch.allclose(first.positions[k + 5], second.positions[k + 5], atol=1e-3)


def test_unit_flag_reads_the_mocap_in_that_unit(run_dir, tmp_path, mocap_root):
    lines = (mocap_root / "cmu" / "bvh" / "daz" / "salsa" / "05.bvh").read_text().split("\n")
    first = next(k for k, line in enumerate(lines) if line.startswith("Frame Time")) + 1
    frames = next(k for k, line in enumerate(lines) if line.startswith("Frames"))
    lines[frames] = "Frames: 120"
    short = tmp_path / "short.bvh"
    short.write_text("\n".join(lines[: first + 120]) + "\n")  # the Daz export is in centimetres
    for unit in ("auto", "cm"):
        assert cli_main(["reconstruct", "--run", str(run_dir), "--from-mocap", str(short), "--unit", unit,
                         "--output", str(tmp_path / f"{unit}.npz")]) == 0
    auto, cm = load_npz(tmp_path / "auto.npz"), load_npz(tmp_path / "cm.npz")
    assert torch.equal(auto.truth.positions, cm.truth.positions)
    height = float(cm.truth.positions[0, Joint.head, 2] - cm.truth.positions[0, :, 2].min())
    assert 1.2 < height < 2.0  # a person, in metres


def test_asf_flag_gives_an_amc_its_skeleton(run_dir, tmp_path, mocap_root, capsys):
    import shutil

    subject = mocap_root / "cmu" / "asfamc" / "01"
    lines = (subject / "01_01.amc").read_text().split("\n")
    end = lines.index("241")  # the first 240 frames (120 fps: 2 s)
    alone = tmp_path / "alone"
    alone.mkdir()
    (alone / "take_01.amc").write_text("\n".join(lines[:end]) + "\n")
    beside = tmp_path / "beside"
    beside.mkdir()
    shutil.copyfile(alone / "take_01.amc", beside / "take_01.amc")
    shutil.copyfile(subject / "01.asf", beside / "take.asf")  # where the reader looks by itself
    assert cli_main(["reconstruct", "--run", str(run_dir), "--from-mocap", str(alone / "take_01.amc"),
                     "--asf", str(subject / "01.asf"), "--output", str(tmp_path / "flag.npz")]) == 0
    assert cli_main(["reconstruct", "--run", str(run_dir), "--from-mocap", str(beside / "take_01.amc"),
                     "--output", str(tmp_path / "beside.npz")]) == 0
    flag, found = load_npz(tmp_path / "flag.npz"), load_npz(tmp_path / "beside.npz")
    assert flag.num_frames == 119 and torch.equal(flag.truth.positions, found.truth.positions)
    assert sorted(p.name for p in alone.iterdir()) == ["take_01.amc"]  # nothing left beside the user's file
