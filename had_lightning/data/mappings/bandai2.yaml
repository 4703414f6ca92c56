# Bandai-Namco-Research-Motiondataset-2 (../shared/data/mocap/bandai2/data.zip) -> the
# protocol's 22 joints. CC BY-NC 4.0 (non-commercial); cite Kobayashi et al.,
# arXiv:2306.08861, 2023.
#
# The files are in centimetres, Y-up, 30 fps, and every joint has 6 channels (the reader
# folds the all-zero joint_Root away, so Hips is the root). The rig's zero pose is not a
# T-pose: every bone lies along its joint's own +x (-x on the right side), so the joint
# frames are declared below: for each joint, the directions its local x, y, z axes
# point to when the body stands in the T-pose (left, up, forward are SMPL's body frame).
# They were read off the clips' standing frames (each axis within 15-40 deg of one body
# axis, as an axis-aligned rig should be) and are checked by the test suite: with them
# the zero pose becomes the T-pose. A joint not listed (the End Sites) keeps its
# parent's frame.
name: bandai2
unit: cm
joints:
  pelvis: Hips
  l_hip: UpperLeg_L
  r_hip: UpperLeg_R
  spine1: Spine
  l_knee: LowerLeg_L
  r_knee: LowerLeg_R
  spine2: Chest
  l_ankle: Foot_L
  r_ankle: Foot_R
  spine3: {between: [Chest, Neck], at: 0.5}   # no third spine joint: half-way up the chest, rigid on it
  l_foot: Toes_L
  r_foot: Toes_R
  neck: Neck
  l_collar: Shoulder_L
  r_collar: Shoulder_R
  head: Head
  l_shoulder: UpperArm_L
  r_shoulder: UpperArm_R
  l_elbow: LowerArm_L
  r_elbow: LowerArm_R
  l_wrist: Hand_L
  r_wrist: Hand_R
rest_frames:
  Hips: [up, right, forward]
  Spine: [up, forward, left]
  Chest: [up, forward, left]
  Neck: [up, forward, left]
  Head: [up, forward, left]
  Shoulder_L: [left, up, forward]
  UpperArm_L: [left, up, forward]
  LowerArm_L: [left, up, forward]
  Hand_L: [left, up, forward]
  Shoulder_R: [left, down, back]
  UpperArm_R: [left, down, back]
  LowerArm_R: [left, down, back]
  Hand_R: [left, down, back]
  UpperLeg_L: [down, left, forward]
  LowerLeg_L: [down, left, forward]
  Foot_L: [forward, left, up]
  Toes_L: [forward, left, up]
  UpperLeg_R: [up, left, back]
  LowerLeg_R: [up, left, back]
  Foot_R: [back, left, down]
  Toes_R: [back, left, down]
