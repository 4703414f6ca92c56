"""Arm IK (``geometry.arm_ik``) on real takes: the wrist lands on its tracker, nothing else moves.

The ground-truth pose of real bundled test takes, its arms bent away by random rotations of
the collar, shoulder and elbow (what a network's wrist error looks like), solved back onto
the true wrists.
"""

from __future__ import annotations

import pytest
import torch

from had_lightning.data.dataset import MotionCache
from had_lightning.geometry import Joint, forward_kinematics, geodesic_angle, rot6d_to_matrix
from had_lightning.geometry.arm_ik import ARM_CHAINS, ARM_JOINTS, rotation_about, solve_arms

WRISTS = [Joint.l_wrist, Joint.r_wrist]


@pytest.fixture(scope="module")
def takes(prepared_cache):
    """[(local rotations (T, 22, 3, 3), root translation (T, 3), offsets (22, 3))] of two test takes."""
    cache = MotionCache(prepared_cache)
    out = []
    for seq in cache.split_features("test")[:2]:
        rot = rot6d_to_matrix(seq.rot6d.double().unflatten(-1, (22, 6)))
        trans = seq.positions[:, 0].double() - cache.offsets[0]
        out.append((rot, trans, cache.offsets))
    return out


def _bent(rot: torch.Tensor, degrees: float, seed: int) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    bent = rot.clone()
    for chain in ARM_CHAINS:
        for joint in chain[:3]:  # collar, shoulder, elbow
            axis = torch.nn.functional.normalize(torch.randn(rot.shape[0], 3, generator=g, dtype=rot.dtype), dim=-1)
            angle = torch.deg2rad(torch.full((rot.shape[0],), degrees, dtype=rot.dtype))
            bent[:, joint] = rotation_about(axis, angle) @ bent[:, joint]
    return bent


def test_bent_arms_are_solved_back_onto_the_trackers(takes):
    for i, (rot, trans, offsets) in enumerate(takes):
        truth = forward_kinematics(rot, offsets, trans)
        bent = _bent(rot, 25.0, seed=i)
        before = forward_kinematics(bent, offsets, trans)
        miss = (before.positions[:, WRISTS] - truth.positions[:, WRISTS]).norm(dim=-1)
        assert float(miss.mean()) > 0.05  # the bend moved the wrists by centimetres
        solved = solve_arms(bent, offsets, trans, truth.positions[:, WRISTS], truth.rotations[:, WRISTS])
        after = forward_kinematics(solved, offsets, trans)
        assert float((after.positions[:, WRISTS] - truth.positions[:, WRISTS]).norm(dim=-1).max()) < 1e-6
        assert float(geodesic_angle(after.rotations[:, WRISTS], truth.rotations[:, WRISTS]).max()) < 1e-6
        others = [j for j in range(22) if j not in ARM_JOINTS]
        assert torch.equal(solved[:, others], bent[:, others])  # torso, head, legs: untouched
        assert torch.equal(after.positions[:, Joint.head], before.positions[:, Joint.head])
        # rotations stay rotations
        eye = torch.eye(3, dtype=solved.dtype)
        assert float((solved @ solved.transpose(-1, -2) - eye).abs().max()) < 1e-9


def test_an_arm_already_on_its_tracker_is_left_as_it_is(takes):
    rot, trans, offsets = takes[0]
    truth = forward_kinematics(rot, offsets, trans)
    solved = solve_arms(rot, offsets, trans, truth.positions[:, WRISTS], truth.rotations[:, WRISTS])
    assert float(geodesic_angle(solved, rot).max()) < 1e-5


def test_without_orientations_the_predicted_wrist_rotation_is_kept(takes):
    rot, trans, offsets = takes[1]
    truth = forward_kinematics(rot, offsets, trans)
    bent = _bent(rot, 15.0, seed=5)
    solved = solve_arms(bent, offsets, trans, truth.positions[:, WRISTS])
    after = forward_kinematics(solved, offsets, trans)
    assert float((after.positions[:, WRISTS] - truth.positions[:, WRISTS]).norm(dim=-1).max()) < 1e-6
    before = forward_kinematics(bent, offsets, trans)
    # the wrist's global orientation moves only with the forearm (no tracker orientation given)
    forearm_turn = geodesic_angle(after.rotations[:, Joint.l_elbow], before.rotations[:, Joint.l_elbow])
    wrist_turn = geodesic_angle(after.rotations[:, Joint.l_wrist], before.rotations[:, Joint.l_wrist])
    assert float((forearm_turn - wrist_turn).abs().max()) < 1e-6


def test_a_tracker_out_of_reach_gets_the_arm_pointing_at_it(takes):
    rot, trans, offsets = takes[0]
    truth = forward_kinematics(rot, offsets, trans)
    far = truth.positions[:, WRISTS].clone()
    shoulder = truth.positions[:, [Joint.l_shoulder, Joint.r_shoulder]]
    far = shoulder + 3.0 * (far - shoulder)  # three times as far as the arm is long
    solved = solve_arms(rot, offsets, trans, far)
    after = forward_kinematics(solved, offsets, trans)
    assert torch.isfinite(solved).all()
    for side, (collar, s, e, w) in enumerate(ARM_CHAINS):
        pointing = torch.nn.functional.normalize(after.positions[:, w] - after.positions[:, s], dim=-1)
        wanted = torch.nn.functional.normalize(far[:, side] - after.positions[:, s], dim=-1)
        assert float((pointing * wanted).sum(-1).min()) > 0.999  # straight at it
        length = (after.positions[:, w] - after.positions[:, s]).norm(dim=-1)
        bones = offsets[e].norm() + offsets[w].norm()
        assert float((length / bones).min()) > 0.998  # the elbow straightened


def test_the_apps_switch_puts_the_wrists_on_the_controllers_offline_and_online():
    """``reconstruct --arm-ik`` / ``Stream(arm_ik=True)`` on the example take: each wrist lands
    on its hand tracker; without it they miss by centimetres; the legs are the network's."""
    import had_lightning
    from had_lightning.apps.reconstruct import with_arm_ik
    from had_lightning.apps.tracking_io import read_tracking
    from apps_support import EXAMPLE_CSV, one_thread

    raw = read_tracking(EXAMPLE_CSV)
    cut = slice(0, 150)
    with one_thread():
        model = had_lightning.load_pretrained("had_default", steps=2)
        plain = had_lightning.reconstruct(raw.time[cut], raw.positions[cut], raw.quaternions[cut], model=model)
        fixed = had_lightning.reconstruct(raw.time[cut], raw.positions[cut], raw.quaternions[cut], model=model,
                                          arm_ik=True)
    miss = lambda body: (body.positions[:, WRISTS] - body.tracker_positions[:, 1:]).norm(dim=-1)  # noqa: E731
    assert float(miss(plain).mean()) > 0.03
    assert float(miss(fixed).max()) < 1e-3
    assert torch.allclose(fixed.positions[:, [Joint.l_ankle, Joint.r_ankle]], plain.positions[:, [Joint.l_ankle, Joint.r_ankle]])
    again = with_arm_ik(plain)  # post-hoc: the same as asking for it
    assert torch.allclose(again.local_rotations, fixed.local_rotations, atol=1e-9)
    with one_thread():
        stream = had_lightning.Stream(model, arm_ik=True)
        for t in range(5):
            pose = stream.push(raw.positions[t], raw.quaternions[t])
    hands = stream.trackers.last_pos[1:]
    assert float((pose.positions[WRISTS] - hands).norm(dim=-1).max()) < 1e-3
