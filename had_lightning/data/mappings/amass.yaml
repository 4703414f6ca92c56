# AMASS / SMPL-H: already the protocol's tree, joint for joint.
name: amass
joints:
  pelvis: pelvis
  l_hip: l_hip
  r_hip: r_hip
  spine1: spine1
  l_knee: l_knee
  r_knee: r_knee
  spine2: spine2
  l_ankle: l_ankle
  r_ankle: r_ankle
  spine3: spine3
  l_foot: l_foot
  r_foot: r_foot
  neck: neck
  l_collar: l_collar
  r_collar: r_collar
  head: head
  l_shoulder: l_shoulder
  r_shoulder: r_shoulder
  l_elbow: l_elbow
  r_elbow: r_elbow
  l_wrist: l_wrist
  r_wrist: r_wrist
