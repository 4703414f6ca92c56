# CMU "3dsMax-friendly" BVH conversion -> the protocol's 22 joints.
name: max
joints:
  pelvis: Hips
  l_hip: LeftHip
  r_hip: RightHip
  spine1: lowerback
  l_knee: LeftKnee
  r_knee: RightKnee
  spine2: Chest
  l_ankle: LeftAnkle
  r_ankle: RightAnkle
  spine3: Chest2
  l_foot: LeftToe
  r_foot: RightToe
  neck: lowerneck
  l_collar: LeftCollar
  r_collar: RightCollar
  head: Head
  l_shoulder: LeftShoulder
  r_shoulder: RightShoulder
  l_elbow: LeftElbow
  r_elbow: RightElbow
  l_wrist: LeftWrist
  r_wrist: RightWrist
