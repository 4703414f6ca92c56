# CMU "MotionBuilder-friendly" BVH conversion -> the protocol's 22 joints.
# Its spine has no thorax bone (Neck and the shoulders sit on Spine1 with zero offset).
name: mb
joints:
  pelvis: Hips
  l_hip: LeftUpLeg
  r_hip: RightUpLeg
  spine1: LowerBack
  l_knee: LeftLeg
  r_knee: RightLeg
  spine2: Spine
  l_ankle: LeftFoot
  r_ankle: RightFoot
  spine3: Spine1
  l_foot: LeftToeBase
  r_foot: RightToeBase
  neck: Neck
  l_collar: LeftShoulder
  r_collar: RightShoulder
  head: Head
  l_shoulder: LeftArm
  r_shoulder: RightArm
  l_elbow: LeftForeArm
  r_elbow: RightForeArm
  l_wrist: LeftHand
  r_wrist: RightHand
